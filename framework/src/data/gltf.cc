#include "interact2ar/motion/gltf.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <sstream>

#include <nlohmann/json.hpp>

#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/render/palette.h"

namespace interact2ar::motion {

namespace {

using Vec3 = std::array<double, 3>;

// glTF's numeric codes (glTF 2.0 specification, 3.6 and 5.x).
constexpr int kFloat = 5126, kUnsignedShort = 5123, kUnsignedByte = 5121;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
constexpr uint32_t kGlbMagic = 0x46546C67, kJsonChunk = 0x4E4F534A, kBinChunk = 0x004E4942;

// The binary chunk and the JSON that describes it, built together.
class GlbBuilder {
 public:
  // Appends `bytes` as a new buffer view (4-byte aligned, as accessors of floats need); its index.
  int view(const void* bytes, size_t size, int target = 0) {
    while (bin_.size() % 4 != 0) bin_.push_back('\0');
    nlohmann::json v = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", size}};
    if (target != 0) v["target"] = target;
    bin_.append(static_cast<const char*>(bytes), size);
    views_.push_back(std::move(v));
    return static_cast<int>(views_.size()) - 1;
  }

  // A tightly packed accessor over a whole new view; min/max per component when `bounds`.
  template <typename T>
  int accessor(const std::vector<T>& values, int component, const char* type, int64_t count, int target = 0, bool bounds = false) {
    nlohmann::json a = {{"bufferView", view(values.data(), values.size() * sizeof(T), target)},
                        {"componentType", component}, {"count", count}, {"type", type}};
    if (bounds) {
      const size_t width = values.size() / static_cast<size_t>(count);
      std::vector<double> lo(width, INFINITY), hi(width, -INFINITY);
      for (size_t i = 0; i < values.size(); ++i) {
        lo[i % width] = std::min(lo[i % width], static_cast<double>(values[i]));
        hi[i % width] = std::max(hi[i % width], static_cast<double>(values[i]));
      }
      a["min"] = lo;
      a["max"] = hi;
    }
    accessors_.push_back(std::move(a));
    return static_cast<int>(accessors_.size()) - 1;
  }

  std::string finish(nlohmann::json doc) {
    while (bin_.size() % 4 != 0) bin_.push_back('\0');
    doc["buffers"] = {{{"byteLength", bin_.size()}}};
    doc["bufferViews"] = views_;
    doc["accessors"] = accessors_;
    std::string json = doc.dump();
    while (json.size() % 4 != 0) json.push_back(' ');  // the JSON chunk pads with spaces
    std::string out;
    auto u32 = [&out](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };  // little-endian host
    u32(kGlbMagic);
    u32(2);
    u32(static_cast<uint32_t>(12 + 8 + json.size() + 8 + bin_.size()));
    u32(static_cast<uint32_t>(json.size()));
    u32(kJsonChunk);
    out += json;
    u32(static_cast<uint32_t>(bin_.size()));
    u32(kBinChunk);
    out += bin_;
    return out;
  }

 private:
  std::string bin_;
  nlohmann::json views_ = nlohmann::json::array(), accessors_ = nlohmann::json::array();
};

Vec3 rest_position(const Skeleton& sk, int64_t j) {
  return {sk.rest[j][0].item<double>(), sk.rest[j][1].item<double>(), sk.rest[j][2].item<double>()};
}

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 add_scaled(const Vec3& a, const Vec3& d, double s) { return {a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 unit(const Vec3& a) {
  const double n = std::sqrt(dot(a, a));
  return {a[0] / n, a[1] / n, a[2] / n};
}

// The rest-pose mesh of one person: an octahedral bone from every joint's parent to the joint
// (its widest ring a fifth of the way along, as Blender draws bones), skinned to the parent.
struct BoneMesh {
  std::vector<float> positions;    // xyz per vertex
  std::vector<uint8_t> joints;     // 4 per vertex (skin joint indices)
  std::vector<float> weights;      // 4 per vertex
  std::vector<uint16_t> indices;   // triangles, wound outwards
};

BoneMesh bone_mesh(const Skeleton& sk) {
  BoneMesh m;
  for (int64_t j = 1; j < kJoints; ++j) {
    const int64_t parent = sk.parents[static_cast<size_t>(j)];
    const Vec3 a = rest_position(sk, parent), b = rest_position(sk, j), d = sub(b, a);
    const double length = std::sqrt(dot(d, d));
    if (length < 1e-6) continue;
    const Vec3 axis = unit(d);
    const Vec3 u = unit(cross(axis, std::abs(axis[1]) < 0.9 ? Vec3{0, 1, 0} : Vec3{1, 0, 0})), v = cross(axis, u);
    const double radius = std::clamp(0.1 * length, 0.003, 0.04);
    const Vec3 ring = add_scaled(a, d, 0.2), middle = add_scaled(a, d, 0.5);
    const std::array<Vec3, 6> corners = {a, b, add_scaled(ring, u, radius), add_scaled(ring, v, radius),
                                         add_scaled(ring, u, -radius), add_scaled(ring, v, -radius)};
    const auto base = static_cast<uint16_t>(m.positions.size() / 3);
    for (const Vec3& c : corners) {
      for (double x : c) m.positions.push_back(static_cast<float>(x));
      m.joints.insert(m.joints.end(), {static_cast<uint8_t>(parent), 0, 0, 0});
      m.weights.insert(m.weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
    }
    for (int k = 0; k < 4; ++k) {
      const int r0 = 2 + k, r1 = 2 + (k + 1) % 4;
      for (std::array<int, 3> t : {std::array<int, 3>{0, r0, r1}, std::array<int, 3>{1, r1, r0}}) {
        const Vec3 n = cross(sub(corners[static_cast<size_t>(t[1])], corners[static_cast<size_t>(t[0])]),
                             sub(corners[static_cast<size_t>(t[2])], corners[static_cast<size_t>(t[0])]));
        if (dot(n, sub(corners[static_cast<size_t>(t[0])], middle)) < 0) std::swap(t[1], t[2]);
        for (int i : t) m.indices.push_back(static_cast<uint16_t>(base + i));
      }
    }
  }
  return m;
}

// Local joint rotations as glTF quaternions (x, y, z, w), [T, P, 55, 4], each joint's sign chosen
// to stay on the previous frame's hemisphere.
at::Tensor continuous_quaternions(const at::Tensor& x) {
  const at::Tensor wxyz = matrix_to_quaternion(local_rotations(x)).contiguous();  // [T, P, 55, 4]
  at::Tensor q = at::cat({wxyz.narrow(-1, 1, 3), wxyz.narrow(-1, 0, 1)}, -1).contiguous();
  for (int64_t t = 1; t < q.size(0); ++t) {
    const at::Tensor flip = (q[t] * q[t - 1]).sum(-1, true).lt(0);
    q[t].copy_(at::where(flip, -q[t], q[t]));
  }
  return q;
}

std::vector<float> floats(const at::Tensor& t) {
  const at::Tensor c = t.to(at::kFloat).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

}  // namespace

std::string glb_bytes(const at::Tensor& motion, double fps) {
  if (motion.dim() != 3 || motion.size(2) != kFeatures || motion.size(0) < 1) {
    std::ostringstream shape;
    shape << motion.sizes();
    throw DataError("glTF export: expected a motion [T, P, " + std::to_string(kFeatures) + "], got " + shape.str());
  }
  if (!(fps > 0) || !std::isfinite(fps)) throw DataError("glTF export: fps must be positive, got " + std::to_string(fps));
  const Skeleton& sk = smplx_skeleton();
  const at::Tensor x = motion.to(at::kDouble);
  const int64_t T = x.size(0), P = x.size(1);
  const at::Tensor quaternions = continuous_quaternions(x);              // [T, P, 55, 4]
  const at::Tensor pelvis = translation(x) + sk.rest[0];                 // [T, P, 3]
  const at::Tensor offsets = sk.offsets();
  const BoneMesh mesh = bone_mesh(sk);

  GlbBuilder glb;
  std::vector<float> times(static_cast<size_t>(T));
  for (int64_t t = 0; t < T; ++t) times[static_cast<size_t>(t)] = static_cast<float>(static_cast<double>(t) / fps);
  const int time_accessor = glb.accessor(times, kFloat, "SCALAR", T, 0, /*bounds=*/true);  // sampler inputs need min/max
  std::vector<float> inverse_bind;  // column-major 4x4: translation by -rest_j
  for (int64_t j = 0; j < kJoints; ++j) {
    const Vec3 r = rest_position(sk, j);
    inverse_bind.insert(inverse_bind.end(), {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, static_cast<float>(-r[0]),
                                             static_cast<float>(-r[1]), static_cast<float>(-r[2]), 1});
  }
  const int bind_accessor = glb.accessor(inverse_bind, kFloat, "MAT4", kJoints);
  const int64_t vertices = static_cast<int64_t>(mesh.positions.size() / 3);
  const nlohmann::json attributes = {
      {"POSITION", glb.accessor(mesh.positions, kFloat, "VEC3", vertices, kArrayBuffer, /*bounds=*/true)},
      {"JOINTS_0", glb.accessor(mesh.joints, kUnsignedByte, "VEC4", vertices, kArrayBuffer)},
      {"WEIGHTS_0", glb.accessor(mesh.weights, kFloat, "VEC4", vertices, kArrayBuffer)}};
  const int index_accessor = glb.accessor(mesh.indices, kUnsignedShort, "SCALAR", static_cast<int64_t>(mesh.indices.size()), kElementArrayBuffer);

  nlohmann::json nodes = nlohmann::json::array(), meshes = nlohmann::json::array(), skins = nlohmann::json::array(),
                 materials = nlohmann::json::array(), samplers = nlohmann::json::array(), channels = nlohmann::json::array(),
                 scene_nodes = nlohmann::json::array();
  auto animate = [&](int node, const char* path, const at::Tensor& values, const char* type) {
    const int output = glb.accessor(floats(values), kFloat, type, T);
    samplers.push_back({{"input", time_accessor}, {"output", output}, {"interpolation", "LINEAR"}});
    channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", node}, {"path", path}}}});
  };
  for (int64_t p = 0; p < P; ++p) {
    const std::string person = "P" + std::to_string(p + 1);
    const int first = static_cast<int>(nodes.size());
    nlohmann::json joints = nlohmann::json::array();
    for (int64_t j = 0; j < kJoints; ++j) {
      const at::Tensor rest_q = quaternions[0][p][j];
      nlohmann::json node = {{"name", person + "_" + sk.joint_names[static_cast<size_t>(j)]},
                             {"translation", j == 0 ? floats(pelvis[0][p]) : floats(offsets[j])},
                             {"rotation", floats(rest_q)}};
      nlohmann::json children = nlohmann::json::array();
      for (int64_t c = j + 1; c < kJoints; ++c) {
        if (sk.parents[static_cast<size_t>(c)] == j) children.push_back(first + c);
      }
      if (!children.empty()) node["children"] = children;
      nodes.push_back(std::move(node));
      joints.push_back(first + j);
    }
    const std::array<double, 3> color = render::person_color(p);
    materials.push_back({{"name", person}, {"pbrMetallicRoughness", {{"baseColorFactor", {color[0], color[1], color[2], 1.0}},
                                                                      {"metallicFactor", 0.0}, {"roughnessFactor", 0.8}}}});
    meshes.push_back({{"name", person}, {"primitives", {{{"attributes", attributes}, {"indices", index_accessor}, {"material", p}}}}});
    skins.push_back({{"name", person}, {"joints", joints}, {"skeleton", first}, {"inverseBindMatrices", bind_accessor}});
    nodes.push_back({{"name", person}, {"mesh", p}, {"skin", p}});
    scene_nodes.push_back(first);
    scene_nodes.push_back(static_cast<int>(nodes.size()) - 1);
    animate(first, "translation", pelvis.select(1, p), "VEC3");
    for (int64_t j = 0; j < kJoints; ++j) animate(first + static_cast<int>(j), "rotation", quaternions.select(1, p).select(1, j), "VEC4");
  }
  nlohmann::json doc = {{"asset", {{"version", "2.0"}, {"generator", "interact2ar"}}},
                        {"scene", 0},
                        {"scenes", {{{"name", "interaction"}, {"nodes", scene_nodes}}}},
                        {"nodes", nodes},
                        {"meshes", meshes},
                        {"materials", materials},
                        {"skins", skins},
                        {"animations", {{{"name", "motion"}, {"samplers", samplers}, {"channels", channels}}}}};
  return glb.finish(std::move(doc));
}

}  // namespace interact2ar::motion
