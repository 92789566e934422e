// `interact2ar view <input>... --out viewer.html`: the browser viewer (render/viewer.h) of one or
// more motions side by side. An input is a motion file (.npz), an Inter-X sequence folder, a
// sample folder (sample-<k>/ with motion.npz), or a `generate` or `stream --out-dir` output folder
// (every sample, with the prompt schedule and the window seams from generate.json / stream.json).
#include <iostream>

#include "cli_util.h"
#include "interact2ar/files.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/render/viewer.h"
#include "view_panels.h"

namespace interact2ar::cli {

namespace fs = std::filesystem;

namespace {

// The schedule's segments (frames 0 = to the end) and the window seams of a generate.json.
void add_generation_timeline(render::ViewerPanel& panel, const nlohmann::json& summary) {
  const int64_t total = panel.motion.size(0);
  int64_t start = 0;
  for (const nlohmann::json& s : summary.value("schedule", nlohmann::json::array())) {
    const int64_t frames = s.value("frames", int64_t{0}) > 0 ? s.value("frames", int64_t{0}) : total - start;
    panel.segments.push_back({s.value("text", std::string()), start, frames});
    start += frames;
  }
  if (summary.contains("autoregressive")) panel.seams = seams_of_windows(summary["autoregressive"].value("windows", nlohmann::json::array()));
}

}  // namespace

std::vector<render::ViewerPanel> viewer_panels_of(const fs::path& input, size_t limit) {
  const fs::path generate_json = input / "generate.json";
  if (fs::is_directory(input) && fs::is_regular_file(generate_json)) {
    const nlohmann::json summary = read_json_file(generate_json);
    std::vector<render::ViewerPanel> panels;
    for (const nlohmann::json& sample : summary.value("samples", nlohmann::json::array())) {
      if (panels.size() == limit) break;
      const std::string folder = sample.value("folder", std::string());
      if (folder.empty() || !fs::is_regular_file(input / folder / "motion.npz")) continue;
      render::ViewerPanel panel = render::viewer_panel(motion::read_motion(input / folder / "motion.npz"), folder);
      add_generation_timeline(panel, summary);
      panels.push_back(std::move(panel));
    }
    if (panels.empty()) throw DataError("view: " + generate_json.string() + " lists no sample folder with a motion.npz");
    return panels;
  }
  if (fs::is_directory(input) && fs::is_regular_file(input / "motion.npz")) {
    render::ViewerPanel panel = render::viewer_panel(motion::read_motion(input / "motion.npz"), input.filename().string());
    const fs::path parent_summary = input.parent_path() / "generate.json";
    if (fs::is_regular_file(parent_summary)) add_generation_timeline(panel, read_json_file(parent_summary));
    const fs::path stream_summary = input / "stream.json";
    if (fs::is_regular_file(stream_summary)) add_stream_timeline(panel, read_json_file(stream_summary));
    return {panel};
  }
  return {render::viewer_panel(motion::read_motion(input), input.filename().string())};
}

int view_command(const GlobalOptions&, const Args& args) {
  std::vector<std::string> inputs;
  std::string out, title;
  po::options_description options("view options");
  options.add_options()
      ("out", po::value<std::string>(&out)->required(), "the HTML file to write")
      ("title", po::value<std::string>(&title), "the page's heading (default: the inputs)");
  po::options_description hidden;
  hidden.add_options()("input", po::value<std::vector<std::string>>(&inputs)->composing());
  po::positional_options_description positional;
  positional.add("input", -1);
  po::options_description all;
  all.add(options).add(hidden);
  po::variables_map vm;
  const std::string usage = "view <motion.npz | sample folder | generate output folder>... --out viewer.html [--title T]";
  if (!parse_args("view", usage, args, all, positional, vm)) return 0;
  if (inputs.empty()) throw UsageError("view: which motion? a motion .npz, a sample folder or a generate output folder");
  std::vector<render::ViewerPanel> panels;
  for (const std::string& input : inputs) {
    for (render::ViewerPanel& p : viewer_panels_of(input)) panels.push_back(std::move(p));
  }
  render::keep_first_panels(panels, out);
  if (title.empty()) {
    for (const std::string& input : inputs) title += (title.empty() ? "" : ", ") + fs::path(input).lexically_normal().string();
  }
  render::write_viewer(out, panels, title);
  std::cout << out << "\n";
  return 0;
}

}  // namespace interact2ar::cli
