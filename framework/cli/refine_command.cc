// `interact2ar refine`: runs postprocess steps on a motion file and reports before / after.
//
//   refine <motion.npz | <inter-x root>/motions/<id>> --out OUT.npz [--postprocess P]
//          [--contacts C.npy]
//
// The default step is postprocess.foot_contact_ceres with its defaults. --contacts gives foot
// contacts as a [T, P, 4] bool/uint8 .npy (left ankle, right ankle, left toes, right toes)
// instead of detecting them. Writes OUT.npz (atomically) and OUT.report.json next to it with the
// resolved steps and each step's report; prints the before / after table.
#include <cstdio>
#include <iostream>

#include <ATen/ATen.h>

#include "cli_util.h"
#include "interact2ar/files.h"
#include "interact2ar/io/npy.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/postprocess.h"

namespace interact2ar::cli {

namespace fs = std::filesystem;

int refine_command(const GlobalOptions& global, const Args& args) {
  std::string input, out, postprocess = "[{\"type\": \"postprocess.foot_contact_ceres\"}]", contacts_file;
  po::options_description options("refine options");
  options.add_options()
      ("out", po::value<std::string>(&out)->required(), "refined motion file (.npz); its report goes to <out without .npz>.report.json")
      ("postprocess", po::value<std::string>(&postprocess)->default_value(postprocess), "steps: a JSON file or inline JSON array")
      ("contacts", po::value<std::string>(&contacts_file), "foot contacts [T, P, 4] as .npy instead of detecting them");
  po::variables_map vm;
  if (!parse_command("refine", "refine <motion.npz | <inter-x root>/motions/<id>> --out OUT.npz [--postprocess P --contacts C.npy]", args,
                     options, {{"motion", &input}}, vm)) {
    return 0;
  }
  if (input.empty()) throw UsageError("refine: which motion? a motion .npz or an Inter-X folder <root>/motions/<id>");
  if (fs::path(out).extension() != ".npz") throw UsageError("refine: --out must end in .npz, got " + out);
  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  const PostprocessChain chain = PostprocessChain::build(registry, read_postprocess_argument(postprocess), "--postprocess");
  motion::MotionClip clip = motion::read_motion(input);
  at::Tensor contacts;
  if (!contacts_file.empty()) {
    const io::NpyArray array = io::read_npy(contacts_file);
    if (array.type == io::NpyType::kUnicode) throw DataError(contacts_file + ": contacts must be a numeric or bool array, not text");
    contacts = array.tensor;
    if (contacts.dim() != 3 || contacts.size(0) != clip.motion.size(0) || contacts.size(1) != clip.motion.size(1) || contacts.size(2) != 4) {
      throw DataError(contacts_file + ": contacts must be [" + std::to_string(clip.motion.size(0)) + ", " + std::to_string(clip.motion.size(1)) +
                      ", 4] (frames, people, left ankle / right ankle / left toes / right toes) for " + input);
    }
    contacts = contacts.ne(0);
  }
  const PostprocessResult result = chain.apply(clip.motion, clip.fps, contacts);
  clip.motion = result.motion;
  fs::create_directories(fs::absolute(out).parent_path());
  motion::write_motion(out, clip);
  const fs::path report_file = fs::path(out).replace_extension(".report.json");
  write_json_atomic(report_file, {{"input", input}, {"output", out}, {"fps", clip.fps}, {"steps", chain.config()}, {"reports", result.report}});
  for (const auto& step : result.report) {
    if (!step.contains("before") || !step.contains("after")) continue;
    std::printf("%s\n  %-28s %12s %12s\n", step.at("type").get<std::string>().c_str(), "", "before", "after");
    for (const auto& [key, value] : step.at("before").items()) {
      std::printf("  %-28s %12.5f %12.5f\n", key.c_str(), value.get<double>(), step.at("after").at(key).get<double>());
    }
    if (step.contains("mean_joint_displacement_m")) std::printf("  %-28s %12.5f\n", "mean_joint_displacement_m", step.at("mean_joint_displacement_m").get<double>());
    if (step.contains("seconds")) std::printf("  %-28s %12.3f\n", "seconds", step.at("seconds").get<double>());
  }
  std::cout << "wrote " << out << " and " << report_file.string() << "\n";
  return 0;
}

}  // namespace interact2ar::cli
