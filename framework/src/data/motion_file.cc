#include "interact2ar/motion/motion_file.h"

#include <ATen/ATen.h>

#include <cmath>

#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/io/npy.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"

namespace interact2ar::motion {

namespace fs = std::filesystem;

MotionClip read_motion(const fs::path& path) {
  std::error_code ec;
  MotionClip clip;
  clip.source = path.string();
  if (fs::is_directory(path, ec)) {
    const fs::path dir = fs::weakly_canonical(path, ec);
    if (dir.parent_path().filename() != "motions") {
      DataError e("a motion folder must be an Inter-X sequence folder <root>/motions/<id>");
      e.set_file(path.string());
      throw e;
    }
    data::InterXOptions o;
    o.root = dir.parent_path().parent_path().string();
    o.min_frames = 1;
    o.max_frames = std::numeric_limits<int64_t>::max() / 2;
    data::MotionSequence s = data::load_interx_sequence(o.root, dir.filename().string(), o, data::interx_actions().size());
    clip.motion = s.motion;
    clip.fps = static_cast<double>(o.target_fps);
    clip.texts = s.texts;
    clip.world_offset = s.world_offset;
    return clip;
  }
  const io::NpzArchive a = io::read_npz(path);
  clip.motion = io::npz_tensor(a, "motion", path, {-1, -1, kFeatures}).to(at::kFloat);
  if (a.count("fps")) clip.fps = io::npz_tensor(a, "fps", path).to(at::kDouble).item<double>();
  if (!(clip.fps > 0) || !std::isfinite(clip.fps)) {
    DataError e("fps must be positive");
    e.set_file(path.string() + ":fps");
    throw e;
  }
  if (a.count("text")) clip.texts = io::npz_get(a, "text", path).strings;
  clip.world_offset = a.count("world_offset") ? io::npz_tensor(a, "world_offset", path, {3}).to(at::kFloat)
                                              : at::zeros({3}, at::kFloat);
  if (!at::isfinite(clip.motion).all().item<bool>()) {
    DataError e("motion has NaN or infinite values");
    e.set_file(path.string() + ":motion");
    throw e;
  }
  return clip;
}

void write_motion(const fs::path& path, const MotionClip& clip) {
  io::NpzArchive a;
  a["motion"] = io::NpyArray::from_tensor(clip.motion.to(at::kFloat).contiguous());
  a["fps"] = io::NpyArray::from_tensor(at::full({}, clip.fps, at::kDouble));
  a["text"] = io::NpyArray::from_strings(clip.texts);
  a["world_offset"] = io::NpyArray::from_tensor(
      clip.world_offset.defined() ? clip.world_offset.to(at::kFloat).contiguous() : at::zeros({3}, at::kFloat));
  io::write_npz(path, a, true);
}

at::Tensor resample(const at::Tensor& x, double from_fps, double to_fps) {
  if (std::abs(from_fps - to_fps) < 1e-9) return x;
  const int64_t T = x.size(0);
  const int64_t out_frames = static_cast<int64_t>(std::floor(static_cast<double>(T - 1) * to_fps / from_fps + 1e-9)) + 1;
  const at::Tensor t = at::arange(out_frames, x.options().dtype(at::kDouble)) * (from_fps / to_fps);
  const at::Tensor i0 = t.floor().to(at::kLong).clamp(0, T - 1);
  const at::Tensor i1 = (i0 + 1).clamp_max(T - 1);
  const at::Tensor w = (t - i0.to(at::kDouble)).to(x.scalar_type());
  const at::Tensor a = x.index_select(0, i0), b = x.index_select(0, i1);
  auto wv = [&](int64_t extra_dims) {
    std::vector<int64_t> shape = {out_frames};
    for (int64_t k = 0; k < extra_dims; ++k) shape.push_back(1);
    return w.view(shape);
  };
  const at::Tensor trans = translation(a) + wv(2) * (translation(b) - translation(a));
  auto rot6 = [](const at::Tensor& m) {  // [T, P, 52, 6]
    return at::cat({root_6d(m).unsqueeze(-2), body_6d(m), hands_6d(m)}, -2);
  };
  const at::Tensor qa = matrix_to_quaternion(rot6d_to_matrix(rot6(a)));
  at::Tensor qb = matrix_to_quaternion(rot6d_to_matrix(rot6(b)));
  qb = at::where((qa * qb).sum(-1, true) < 0, -qb, qb);  // shorter arc
  const at::Tensor q = qa + wv(3) * (qb - qa);
  const at::Tensor r6 = matrix_to_rot6d(quaternion_to_matrix(q));
  return assemble(trans, r6.select(-2, 0), r6.narrow(-2, 1, kBodyJoints), r6.narrow(-2, 1 + kBodyJoints, kHandJoints));
}

}  // namespace interact2ar::motion
