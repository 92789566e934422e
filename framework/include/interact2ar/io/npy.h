// NumPy .npy and .npz files.
//
// .npy: format versions 1.0, 2.0 and 3.0 are read; 1.0 is written (2.0 when the header needs
// it). Read: float32, float64, int32, int64, bool and unicode strings ('U n', UTF-32 in the file,
// UTF-8 here) in either byte order (big-endian data is swapped) and in C or Fortran order (a
// Fortran array, e.g. a transpose np.save wrote, comes back in C order with the same values at
// the same indices): everything np.save writes for these dtypes. Written: little-endian, C order.
// Anything else — object (pickled) arrays, other dtypes, a shape the data cannot hold (checked
// before anything is allocated) — is a DataError naming the file and key.
//
// .npz: a zip archive of "<key>.npy" members, stored or deflated, zip64 or not (numpy always
// writes zip64 members), read and written with libzip. Writes go to a temporary file that is
// renamed into place.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::io {

enum class NpyType { kFloat32, kFloat64, kInt32, kInt64, kBool, kUnicode };

INTERACT2AR_API const char* to_string(NpyType type);

struct INTERACT2AR_API NpyArray {
  NpyType type = NpyType::kFloat32;
  std::vector<int64_t> shape;
  at::Tensor tensor;                 // numeric and bool arrays: contiguous CPU tensor of `shape`
  std::vector<std::string> strings;  // unicode arrays: UTF-8, flattened in C order
  int64_t max_chars = 0;             // unicode: the n of '<U n' (0 = computed when writing)

  static NpyArray from_tensor(const at::Tensor& tensor);  // float32/64, int32/64, bool
  static NpyArray from_strings(std::vector<std::string> strings, std::vector<int64_t> shape = {});
  int64_t numel() const;
};

// Parses the bytes of one .npy file. `where` names it in errors ("P1.npz:trans").
INTERACT2AR_API NpyArray parse_npy(const std::string& bytes, const std::string& where);
INTERACT2AR_API std::string serialize_npy(const NpyArray& array);

INTERACT2AR_API NpyArray read_npy(const std::filesystem::path& path);
INTERACT2AR_API void write_npy(const std::filesystem::path& path, const NpyArray& array);

using NpzArchive = std::map<std::string, NpyArray>;

// Parses the bytes of one .npz archive; `where` names it in errors. An entry whose declared size
// the archive cannot hold (more than its bytes stored, or deflate's 1032:1 ratio compressed) is
// refused before anything is allocated, as are two arrays of one name.
INTERACT2AR_API NpzArchive parse_npz(const std::string& bytes, const std::string& where);
INTERACT2AR_API NpzArchive read_npz(const std::filesystem::path& path);
// `compress`: deflate (numpy.savez_compressed) instead of stored (numpy.savez).
// `level`: deflate level 1 (fastest) .. 9 (smallest); 0 is zlib's default (6).
INTERACT2AR_API void write_npz(const std::filesystem::path& path, const NpzArchive& arrays, bool compress = true, int level = 0);

// Typed access with errors naming file and key.
//   shape: expected sizes, -1 for any; empty = any shape.
INTERACT2AR_API const NpyArray& npz_get(const NpzArchive& archive, const std::string& key,
                                        const std::filesystem::path& file);
INTERACT2AR_API at::Tensor npz_tensor(const NpzArchive& archive, const std::string& key,
                                      const std::filesystem::path& file, const std::vector<int64_t>& shape = {});

}  // namespace interact2ar::io
