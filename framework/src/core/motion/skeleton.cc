#include "interact2ar/motion/skeleton.h"

#include <ATen/ATen.h>

#include <cmath>
#include <cstdlib>
#include <mutex>

#include <boost/dll/runtime_symbol_info.hpp>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"

namespace interact2ar::motion {

namespace fs = std::filesystem;

int64_t Skeleton::index(const std::string& name) const {
  for (size_t i = 0; i < joint_names.size(); ++i) {
    if (joint_names[i] == name) return static_cast<int64_t>(i);
  }
  throw DataError("unknown joint '" + name + "'");
}

std::vector<int64_t> Skeleton::group(const std::string& name) const {
  if (name == "all") {
    std::vector<int64_t> all(kJoints);
    for (int64_t i = 0; i < kJoints; ++i) all[static_cast<size_t>(i)] = i;
    return all;
  }
  if (name == "body22") {
    std::vector<int64_t> g = groups.at("root");
    const auto& body = groups.at("body");
    g.insert(g.end(), body.begin(), body.end());
    return g;
  }
  if (name == "hands") {
    std::vector<int64_t> g = groups.at("left_hand");
    const auto& right = groups.at("right_hand");
    g.insert(g.end(), right.begin(), right.end());
    return g;
  }
  auto it = groups.find(name);
  if (it == groups.end()) throw DataError("unknown joint group '" + name + "'");
  return it->second;
}

at::Tensor Skeleton::offsets() const {
  at::Tensor out = rest.clone();
  for (int64_t j = 1; j < kJoints; ++j) out[j] = rest[j] - rest[parents[static_cast<size_t>(j)]];
  return out;
}

Skeleton load_skeleton(const fs::path& path) {
  const nlohmann::json doc = read_json_file(path);
  auto fail = [&](const std::string& what) -> DataError {
    DataError e("invalid skeleton: " + what);
    e.set_file(path.string());
    return e;
  };
  Skeleton s;
  try {
    s.joint_names = doc.at("joint_names").get<std::vector<std::string>>();
    s.parents = doc.at("parents").get<std::vector<int64_t>>();
    const auto rest = doc.at("rest_positions_m").get<std::vector<std::vector<double>>>();
    for (auto it = doc.at("groups").begin(); it != doc.at("groups").end(); ++it) {
      s.groups[it.key()] = it.value().get<std::vector<int64_t>>();
    }
    if (s.joint_names.size() != kJoints || s.parents.size() != kJoints || rest.size() != kJoints) {
      throw fail("expected 55 joint names, parents and rest positions");
    }
    std::vector<double> flat;
    for (const auto& p : rest) {
      if (p.size() != 3) throw fail("rest positions must have 3 coordinates");
      for (double v : p) {
        if (!std::isfinite(v)) throw fail("non-finite rest position");
        flat.push_back(v);
      }
    }
    s.rest = at::tensor(flat, at::kDouble).view({kJoints, 3});
  } catch (const nlohmann::json::exception& e) {
    throw fail(e.what());
  }
  if (s.parents[0] != -1) throw fail("joint 0 must be the root (parent -1)");
  for (int64_t j = 1; j < kJoints; ++j) {
    const int64_t p = s.parents[static_cast<size_t>(j)];
    if (p < 0 || p >= j) throw fail("parent of joint " + std::to_string(j) + " must precede it");
  }
  for (const char* g : {"root", "body", "left_hand", "right_hand", "feet"}) {
    if (!s.groups.count(g)) throw fail(std::string("missing group '") + g + "'");
  }
  return s;
}

fs::path data_dir() {
  if (const char* env = std::getenv("INTERACT2AR_DATA_DIR")) return env;
  std::error_code ec;
  const fs::path exe = boost::dll::program_location().string();
  const fs::path installed = exe.parent_path().parent_path() / "share" / "interact2ar";
  if (fs::exists(installed / "smplx_neutral_skeleton.json", ec)) return installed;
#ifdef INTERACT2AR_SOURCE_DATA_DIR
  return INTERACT2AR_SOURCE_DATA_DIR;
#else
  return installed;
#endif
}

const Skeleton& smplx_skeleton() {
  static const Skeleton skeleton = load_skeleton(data_dir() / "smplx_neutral_skeleton.json");
  return skeleton;
}

}  // namespace interact2ar::motion
