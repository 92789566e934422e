#include "interact2ar/motion/exporters.h"

#include <ATen/ATen.h>

#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/io/npy.h"
#include "interact2ar/motion/bvh.h"
#include "interact2ar/motion/gltf.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/suggest.h"

namespace interact2ar::motion {

namespace fs = std::filesystem;

std::vector<fs::path> export_clip(const MotionClip& clip, const ExportOptions& options, const fs::path& out_dir) {
  const std::vector<std::string> known = {"npz", "bvh", "glb", "joints"};
  for (const std::string& f : options.formats) {
    if (std::find(known.begin(), known.end(), f) == known.end()) {
      throw UsageError("export: unknown format '" + f + "'" + did_you_mean(f, known) + " (npz, bvh, glb, joints)");
    }
  }
  if (options.world != "normalised" && options.world != "original") {
    throw UsageError("export: --world must be 'normalised' or 'original', got '" + options.world + "'");
  }
  if (options.fps < 0) throw UsageError("export: --fps must be positive");
  const double fps = options.fps > 0 ? options.fps : clip.fps;
  at::Tensor x = resample(clip.motion.to(at::kFloat), clip.fps, fps).clone();
  if (options.world == "original" && clip.world_offset.defined()) {
    x.narrow(-1, kTranslationOffset, kTranslationSize).add_(clip.world_offset.to(at::kFloat));
  }
  const int64_t persons = x.size(1);
  std::vector<fs::path> written;
  for (const std::string& format : options.formats) {
    if (format == "npz") {
      for (int64_t p = 0; p < persons; ++p) {
        const fs::path file = out_dir / ("P" + std::to_string(p + 1) + ".npz");
        data::write_person_npz(file, data::person_parameters(x, p), fps, /*amass_extras=*/true);
        written.push_back(file);
      }
    } else if (format == "bvh") {
      for (int64_t p = 0; p < persons; ++p) {
        const fs::path file = out_dir / ("P" + std::to_string(p + 1) + ".bvh");
        write_file_atomic(file, bvh_text(x, p, fps));
        written.push_back(file);
      }
    } else if (format == "glb") {
      const fs::path file = out_dir / "motion.glb";
      write_file_atomic(file, glb_bytes(x, fps));
      written.push_back(file);
    } else {
      const fs::path file = out_dir / "joints.npy";
      io::write_npy(file, io::NpyArray::from_tensor(forward_kinematics(x).positions.contiguous()));
      written.push_back(file);
    }
  }
  nlohmann::json files = nlohmann::json::array();
  for (const fs::path& f : written) files.push_back(f.filename().string());
  write_json_atomic(out_dir / "export.json",
                    {{"source", clip.source}, {"formats", options.formats}, {"fps", fps}, {"source_fps", clip.fps},
                     {"world", options.world}, {"persons", persons}, {"frames", x.size(0)}, {"texts", clip.texts},
                     {"files", files}});
  return written;
}

}  // namespace interact2ar::motion
