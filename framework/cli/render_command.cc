#include <iostream>

#include "cli_util.h"
#include "interact2ar/render/stick_figure.h"

namespace interact2ar::cli {

int render_command(const GlobalOptions&, const Args& args) {
  std::string input, out;
  render::RenderOptions o;
  po::options_description options("render options");
  options.add_options()
      ("out", po::value<std::string>(&out)->required(), "file.mp4, file.gif or file.png (contact sheet)")
      ("width", po::value<int>(&o.width)->default_value(640), "pixels")
      ("height", po::value<int>(&o.height)->default_value(480), "pixels")
      ("frames", po::value<int>(&o.sheet_frames)->default_value(8), "contact sheet: frames shown")
      ("columns", po::value<int>(&o.sheet_columns)->default_value(4), "contact sheet: frames per row")
      ("caption", po::value<std::string>(&o.caption), "caption (default: the motion's first text)");
  po::variables_map vm;
  if (!parse_command("render", "render <motion.npz | <inter-x root>/motions/<id>> --out file.mp4|file.gif|file.png", args, options,
                     {{"motion", &input}}, vm)) {
    return 0;
  }
  if (input.empty()) throw UsageError("render: which motion?");
  if (o.sheet_frames < 1 || o.sheet_columns < 1) throw UsageError("render: --frames and --columns must be >= 1");
  render::render_clip(motion::read_motion(input), out, o);
  std::cout << out << "\n";
  return 0;
}

}  // namespace interact2ar::cli
