#include <iostream>

#include "cli_util.h"
#include "interact2ar/motion/exporters.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/postprocess.h"

namespace interact2ar::cli {

int export_command(const GlobalOptions& global, const Args& args) {
  std::string input, out, postprocess;
  motion::ExportOptions o;
  std::vector<std::string> formats;
  po::options_description options("export options");
  options.add_options()
      ("format", po::value<std::vector<std::string>>(&formats)->composing(), "npz, bvh, glb or joints (repeatable; default npz)")
      ("out", po::value<std::string>(&out)->required(), "output folder")
      ("fps", po::value<double>(&o.fps)->default_value(0.0), "frame rate of the files (0 = the motion's own)")
      ("world", po::value<std::string>(&o.world)->default_value("normalised"),
       "normalised (floor at y=0, P1 starts at the origin) or original (the dataset's frame)")
      ("postprocess", po::value<std::string>(&postprocess), "postprocess steps run before exporting: a JSON file or inline JSON array");
  po::variables_map vm;
  if (!parse_command("export", "export <motion.npz | <inter-x root>/motions/<id>> --format F --out DIR", args, options,
                     {{"motion", &input}}, vm)) {
    return 0;
  }
  if (input.empty()) throw UsageError("export: which motion? a motion .npz or an Inter-X folder <root>/motions/<id>");
  if (!formats.empty()) o.formats = formats;
  motion::MotionClip clip = motion::read_motion(input);
  if (!postprocess.empty()) {
    PluginRegistry registry;
    load_plugins(registry, global.plugin_dirs);
    const PostprocessChain chain = PostprocessChain::build(registry, read_postprocess_argument(postprocess), "--postprocess");
    clip.motion = chain.apply(clip.motion, clip.fps).motion;
  }
  for (const auto& f : motion::export_clip(clip, o, out)) std::cout << f.string() << "\n";
  return 0;
}

}  // namespace interact2ar::cli
