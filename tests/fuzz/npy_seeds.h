// Seed arrays for the npy and npz targets: one of every dtype the reader takes, the shapes numpy
// writes (scalar, empty, 3-D), and headers numpy writes that our writer never does (Fortran
// order, big-endian, format 2.0).
#pragma once

#include <string>
#include <vector>

#include <ATen/ATen.h>

#include "interact2ar/io/npy.h"

namespace interact2ar::fuzz {

inline io::NpzArchive seed_archive() {
  io::NpzArchive a;
  a["trans"] = io::NpyArray::from_tensor(at::arange(12, at::kFloat).view({4, 3}) * 0.5);
  a["pose"] = io::NpyArray::from_tensor(at::arange(24, at::kDouble).view({2, 4, 3}));
  a["ids"] = io::NpyArray::from_tensor(at::tensor({7, -3}, at::kInt));
  a["frames"] = io::NpyArray::from_tensor(at::tensor({int64_t{1} << 40}, at::kLong));
  a["mask"] = io::NpyArray::from_tensor(at::tensor({1, 0, 1}, at::kLong).to(at::kBool));
  a["gender"] = io::NpyArray::from_strings({"neutral"}, {});
  a["names"] = io::NpyArray::from_strings({"a", "b\xc3\xa9", "ccc"});
  a["empty"] = io::NpyArray::from_tensor(at::zeros({0, 3}, at::kFloat));
  return a;
}

// A .npy of `header` (a Python dict literal) and `data`, in format 1.0 or 2.0.
inline std::string npy_bytes(std::string header, const std::string& data, int major = 1) {
  const size_t prefix = major == 1 ? 10 : 12;
  header.resize(((prefix + header.size() + 1 + 63) / 64) * 64 - prefix - 1, ' ');
  header += '\n';
  std::string out = std::string("\x93NUMPY", 6) + static_cast<char>(major) + '\0';
  for (size_t i = 0; i < (major == 1 ? 2u : 4u); ++i) out += static_cast<char>((header.size() >> (8 * i)) & 0xff);
  return out + header + data;
}

inline std::vector<std::string> seed_npy_files() {
  std::vector<std::string> files;
  for (const auto& entry : seed_archive()) files.push_back(io::serialize_npy(entry.second));
  const std::string six(48, '\x01');
  files.push_back(npy_bytes("{'descr': '>f8', 'fortran_order': True, 'shape': (2, 3), }", six));
  files.push_back(npy_bytes("{'descr': '<i4', 'fortran_order': False, 'shape': (2, 3), }", six.substr(0, 24), 2));
  files.push_back(npy_bytes("{'descr': '>U2', 'fortran_order': True, 'shape': (3, 1), }", std::string(24, '\0')));
  return files;
}

}  // namespace interact2ar::fuzz
