#include "interact2ar/motion/bvh.h"

#include <ATen/ATen.h>

#include <cmath>
#include <cstdio>
#include <sstream>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/skeleton.h"

namespace interact2ar::motion {

namespace {

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

void append_number(std::string& out, double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, " %.6f", std::abs(v) < 5e-7 ? 0.0 : v);
  out += buf;
}

}  // namespace

std::string bvh_text(const at::Tensor& motion_tp, int64_t person, double fps) {
  const Skeleton& sk = smplx_skeleton();
  const at::Tensor x = motion_tp.select(1, person).to(at::kDouble);              // [T, 315]
  const at::Tensor local = local_rotations(x);                                   // [T, 55, 3, 3]
  const at::Tensor euler = matrix_to_euler(local, "ZYX") * kDegrees;             // [T, 55, 3]
  const at::Tensor root = translation(x) + sk.rest[0];                           // [T, 3] pelvis, world
  std::vector<std::vector<int64_t>> children(kJoints);
  for (int64_t j = 1; j < kJoints; ++j) children[static_cast<size_t>(sk.parents[static_cast<size_t>(j)])].push_back(j);
  const at::Tensor offsets = sk.offsets();

  std::string out = "HIERARCHY\n";
  std::vector<int64_t> order;  // joints in the order their channels appear
  std::function<void(int64_t, int)> write = [&](int64_t j, int depth) {
    const std::string pad(static_cast<size_t>(depth) * 2, ' ');
    order.push_back(j);
    out += pad + (j == 0 ? "ROOT " : "JOINT ") + sk.joint_names[static_cast<size_t>(j)] + "\n" + pad + "{\n";
    out += pad + "  OFFSET";
    for (int k = 0; k < 3; ++k) append_number(out, j == 0 ? 0.0 : offsets[j][k].item<double>());
    out += "\n" + pad + (j == 0 ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
                                : "  CHANNELS 3 Zrotation Yrotation Xrotation\n");
    if (children[static_cast<size_t>(j)].empty()) {
      at::Tensor dir = offsets[j];
      const double n = dir.norm().item<double>();
      dir = n > 1e-9 ? dir / n * 0.02 : at::tensor({0.0, 0.02, 0.0}, at::kDouble);
      out += pad + "  End Site\n" + pad + "  {\n" + pad + "    OFFSET";
      for (int k = 0; k < 3; ++k) append_number(out, dir[k].item<double>());
      out += "\n" + pad + "  }\n";
    }
    for (int64_t c : children[static_cast<size_t>(j)]) write(c, depth + 1);
    out += pad + "}\n";
  };
  write(0, 0);
  const int64_t T = x.size(0);
  char header[96];
  std::snprintf(header, sizeof header, "MOTION\nFrames: %lld\nFrame Time: %.8f\n", static_cast<long long>(T), 1.0 / fps);
  out += header;
  const at::Tensor e = euler.contiguous(), r = root.contiguous();
  const double* ep = e.data_ptr<double>();
  const double* rp = r.data_ptr<double>();
  for (int64_t t = 0; t < T; ++t) {
    std::string line;
    for (int k = 0; k < 3; ++k) append_number(line, rp[t * 3 + k]);
    for (int64_t j : order) {
      for (int k = 0; k < 3; ++k) append_number(line, ep[(t * kJoints + j) * 3 + k]);
    }
    out += line.substr(1) + "\n";
  }
  return out;
}

// One pass over the tokens, as the format is written (HIERARCHY, then MOTION): kept whole because
// its states (the joint stack, the channel order) are shared by every branch.
BvhMotion parse_bvh(const std::string& text, const std::string& where) {
  std::istringstream in(text);
  auto fail = [&](const std::string& what) -> DataError {
    DataError e("invalid BVH: " + what);
    e.set_file(where);
    return e;
  };
  std::string tok;
  auto next = [&]() -> std::string {
    if (!(in >> tok)) throw fail("unexpected end of file");
    return tok;
  };
  auto number = [&]() {
    const std::string s = next();
    try {
      size_t used = 0;
      const double v = std::stod(s, &used);
      if (used != s.size() || !std::isfinite(v)) throw std::invalid_argument(s);
      return v;
    } catch (const std::exception&) {
      throw fail("expected a finite number, got '" + s + "'");
    }
  };
  // A count (channels of a joint, frames): a whole number in [low, high].
  auto count = [&](const std::string& what, int64_t low, int64_t high) {
    const double v = number();
    if (v != std::floor(v) || v < static_cast<double>(low) || v > static_cast<double>(high)) {
      throw fail(what + " must be a whole number from " + std::to_string(low) + " to " + std::to_string(high) + ", got " + tok);
    }
    return static_cast<int64_t>(v);
  };
  BvhMotion bvh;
  if (next() != "HIERARCHY") throw fail("missing HIERARCHY");
  std::vector<int64_t> stack;  // open joints; -2 marks an End Site
  int64_t channels = 0;
  bool seen_root = false;
  while (true) {
    const std::string t = next();
    if (t == "ROOT" || t == "JOINT") {
      if ((t == "ROOT") == seen_root) throw fail(t == "ROOT" ? "second ROOT" : "JOINT before ROOT");
      seen_root = true;
      BvhJoint j;
      j.name = next();
      j.parent = stack.empty() ? -1 : stack.back();
      if (next() != "{") throw fail("expected '{' after " + j.name);
      bvh.joints.push_back(j);
      stack.push_back(static_cast<int64_t>(bvh.joints.size()) - 1);
    } else if (t == "End") {
      next();  // "Site"
      if (next() != "{") throw fail("expected '{' after End Site");
      stack.push_back(-2);
    } else if (t == "OFFSET") {
      if (stack.empty()) throw fail("OFFSET outside a joint");
      double o[3] = {number(), number(), number()};
      if (stack.back() >= 0) std::copy(o, o + 3, bvh.joints[static_cast<size_t>(stack.back())].offset);
    } else if (t == "CHANNELS") {
      if (stack.empty() || stack.back() < 0) throw fail("CHANNELS outside a joint");
      BvhJoint& j = bvh.joints[static_cast<size_t>(stack.back())];
      const int64_t n = count("CHANNELS", 0, 6);
      j.channel_start = channels;
      for (int64_t c = 0; c < n; ++c) {
        const std::string name = next();
        if (name.size() != 9 || (name[0] < 'X' || name[0] > 'Z') ||
            (name.substr(1) != "rotation" && name.substr(1) != "position")) {
          throw fail("unknown channel '" + name + "'");
        }
        j.channels.push_back(name);
      }
      channels += n;
    } else if (t == "}") {
      if (stack.empty()) throw fail("unbalanced '}'");
      stack.pop_back();
    } else if (t == "MOTION") {
      if (!stack.empty()) throw fail("MOTION inside an open joint");
      break;
    } else {
      throw fail("unexpected '" + t + "'");
    }
  }
  if (bvh.joints.empty()) throw fail("no joints");
  if (next() != "Frames:") throw fail("expected 'Frames:'");
  // Each value takes at least two characters (a digit and a separator): a count the text cannot
  // hold is refused before anything is allocated.
  const auto most_values = static_cast<int64_t>(text.size() / 2 + 1);
  const int64_t frames = count("Frames", 1, most_values);
  if (channels > 0 && frames > most_values / channels) {
    throw fail("Frames: " + std::to_string(frames) + " of " + std::to_string(channels) + " channels is more values than the file holds");
  }
  if (next() != "Frame" || next() != "Time:") throw fail("expected 'Frame Time:'");
  bvh.frame_time = number();
  if (bvh.frame_time <= 0) throw fail("Frame Time must be positive, got " + tok);
  std::vector<double> values(static_cast<size_t>(frames * channels));
  for (double& v : values) v = number();
  bvh.frames = at::tensor(values, at::kDouble).view({frames, channels});
  return bvh;
}

BvhMotion read_bvh(const std::filesystem::path& path) { return parse_bvh(read_text_file(path), path.string()); }

at::Tensor bvh_positions(const BvhMotion& bvh) {
  const int64_t F = bvh.frames.size(0);
  const auto J = static_cast<int64_t>(bvh.joints.size());
  std::vector<at::Tensor> global(static_cast<size_t>(J)), position(static_cast<size_t>(J));
  for (int64_t j = 0; j < J; ++j) {
    const BvhJoint& joint = bvh.joints[static_cast<size_t>(j)];
    at::Tensor R = at::eye(3, at::kDouble).expand({F, 3, 3});
    at::Tensor local = at::tensor({joint.offset[0], joint.offset[1], joint.offset[2]}, at::kDouble).expand({F, 3});
    bool has_position = false;
    std::vector<at::Tensor> pos(3, at::zeros({F}, at::kDouble));
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const at::Tensor v = bvh.frames.select(1, joint.channel_start + static_cast<int64_t>(c));
      const int axis = joint.channels[c][0] - 'X';
      if (joint.channels[c].substr(1) == "rotation") {
        R = at::matmul(R, axis_rotation(axis, v / kDegrees));  // channels compose left to right
      } else {
        pos[static_cast<size_t>(axis)] = v;
        has_position = true;
      }
    }
    if (has_position) local = local + at::stack(pos, 1);
    if (joint.parent < 0) {
      global[static_cast<size_t>(j)] = R;
      position[static_cast<size_t>(j)] = local;
    } else {
      const auto p = static_cast<size_t>(joint.parent);
      global[static_cast<size_t>(j)] = at::matmul(global[p], R);
      position[static_cast<size_t>(j)] = position[p] + at::matmul(global[p], local.unsqueeze(-1)).squeeze(-1);
    }
  }
  return at::stack(position, 1);
}

}  // namespace interact2ar::motion
