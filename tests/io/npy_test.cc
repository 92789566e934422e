// .npy / .npz: round trips, numpy interop in both directions, and every bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <ATen/ATen.h>

#include <cstdlib>
#include <fstream>

#include "../framework/test_util.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/io/npy.h"

namespace interact2ar::io {
namespace {

using testing::TempDir;

// Runs a Python 3 (Debian's, with numpy) script; returns its exit code.
int python(const std::string& script, const TempDir& dir) {
  const auto file = dir.write("script.py", script);
  const std::string cmd = std::string(PYTHON3) + " " + file.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string data_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

NpzArchive sample() {
  NpzArchive a;
  a["trans"] = NpyArray::from_tensor(at::arange(12, at::kFloat).view({4, 3}) * 0.5);
  a["pose_body"] = NpyArray::from_tensor(at::arange(24, at::kDouble).view({2, 4, 3}));
  a["ids"] = NpyArray::from_tensor(at::tensor({7, -3}, at::kInt));
  a["frames"] = NpyArray::from_tensor(at::tensor({int64_t{1} << 40}, at::kLong));
  a["mask"] = NpyArray::from_tensor(at::tensor({1, 0, 1}, at::kLong).to(at::kBool));
  a["gender"] = NpyArray::from_strings({"neutral"}, {});
  a["names"] = NpyArray::from_strings({"a", "b\xc3\xa9", "ccc"});
  a["empty"] = NpyArray::from_tensor(at::zeros({0, 3}, at::kFloat));  // no data bytes at all
  return a;
}

void expect_same(const NpzArchive& a, const NpzArchive& b) {
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [k, v] : a) {
    const NpyArray& w = b.at(k);
    EXPECT_EQ(v.type, w.type) << k;
    EXPECT_EQ(v.shape, w.shape) << k;
    if (v.type == NpyType::kUnicode) EXPECT_EQ(v.strings, w.strings) << k;
    else EXPECT_TRUE(at::equal(v.tensor, w.tensor)) << k;
  }
}

TEST(Npy, RoundTripsEveryTypeStoredAndDeflated) {
  TempDir dir;
  for (bool compress : {false, true}) {
    const auto path = dir.path() / (compress ? "c.npz" : "s.npz");
    write_npz(path, sample(), compress);
    expect_same(sample(), read_npz(path));
  }
  write_npy(dir.path() / "x.npy", sample().at("pose_body"));
  EXPECT_TRUE(at::equal(read_npy(dir.path() / "x.npy").tensor, sample().at("pose_body").tensor));
}

TEST(Npy, NumpyLoadsWhatWeWrite) {
  TempDir dir;
  write_npz(dir.path() / "ours.npz", sample(), true);
  write_npz(dir.path() / "stored.npz", sample(), false);
  EXPECT_EQ(python(R"(
import numpy as np, sys
for name in ["ours.npz", "stored.npz"]:
    d = np.load(")" + dir.path().string() + R"(/" + name, allow_pickle=False)
    assert d["trans"].dtype == np.float32 and d["trans"].shape == (4, 3), d["trans"]
    assert np.array_equal(d["trans"], np.arange(12, dtype=np.float32).reshape(4, 3) * 0.5)
    assert d["pose_body"].dtype == np.float64 and d["pose_body"][1, 3, 2] == 23
    assert d["ids"].dtype == np.int32 and list(d["ids"]) == [7, -3]
    assert d["frames"].dtype == np.int64 and d["frames"][0] == 1 << 40
    assert d["mask"].dtype == np.bool_ and list(d["mask"]) == [True, False, True]
    assert d["gender"].shape == () and str(d["gender"]) == "neutral", repr(d["gender"])
    assert list(d["names"]) == ["a", "b\u00e9", "ccc"]
    assert d["empty"].dtype == np.float32 and d["empty"].shape == (0, 3)
)", dir), 0);
}

TEST(Npy, WeReadWhatNumpyWritesWithSavezAndSavezCompressed) {
  TempDir dir;
  ASSERT_EQ(python(R"(
import numpy as np
kw = dict(root_orient=np.linspace(0, 1, 12, dtype=np.float32).reshape(4, 3),
          pose_body=np.arange(4 * 63, dtype=np.float64).reshape(4, 63),
          betas=np.zeros(10, dtype=np.float32), gender=np.array("neutral"),
          flags=np.array([True, False]), big=np.arange(5, dtype=np.int64))
np.savez(")" + dir.path().string() + R"(/plain.npz", **kw)
np.savez_compressed(")" + dir.path().string() + R"(/packed.npz", **kw)
np.save(")" + dir.path().string() + R"(/fortran.npy", np.asfortranarray(np.ones((3, 2))))
np.save(")" + dir.path().string() + R"(/object.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
np.save(")" + dir.path().string() + R"(/empty.npy", np.zeros((0, 3), dtype=np.float32))
np.save(")" + dir.path().string() + R"(/half.npy", np.ones(3, dtype=np.float16))
np.save(")" + dir.path().string() + R"(/bigendian.npy", np.arange(3, dtype=">f4") - 1.5)
np.save(")" + dir.path().string() + R"(/bigendian_i8.npy", np.arange(4, dtype=">i8").reshape(2, 2) * 10**12)
np.save(")" + dir.path().string() + R"(/bigendian_u.npy", np.array(["ab", "ü"], dtype=">U2"))
np.save(")" + dir.path().string() + R"(/transposed.npy", np.arange(24, dtype=np.int32).reshape(2, 3, 4).T)
np.save(")" + dir.path().string() + R"(/fortran_big.npy", np.asfortranarray(np.arange(6, dtype=">f8").reshape(2, 3)))
np.save(")" + dir.path().string() + R"(/fortran_u.npy", np.array([["a", "b", "c"], ["d", "e", "f"]]).T)
with open(")" + dir.path().string() + R"(/v2.npy", "wb") as f:
    np.lib.format.write_array(f, np.arange(6, dtype=np.int32).reshape(2, 3), version=(2, 0))
with open(")" + dir.path().string() + R"(/v3.npy", "wb") as f:
    np.lib.format.write_array(f, np.array(["gr\u00fc\u00df"]), version=(3, 0))
)", dir), 0);
  for (const char* name : {"plain.npz", "packed.npz"}) {
    const NpzArchive a = read_npz(dir.path() / name);
    EXPECT_TRUE(at::allclose(npz_tensor(a, "root_orient", name, {4, 3}), at::linspace(0, 1, 12).view({4, 3})));
    EXPECT_EQ(npz_tensor(a, "pose_body", name, {-1, 63})[3][62].item<double>(), 4 * 63 - 1);
    EXPECT_EQ(a.at("gender").strings, std::vector<std::string>{"neutral"});
    EXPECT_TRUE(a.at("gender").shape.empty());
    EXPECT_EQ(a.at("flags").tensor[0].item<bool>(), true);
    EXPECT_EQ(a.at("big").tensor.scalar_type(), at::kLong);
  }
  EXPECT_EQ(read_npy(dir.path() / "empty.npy").tensor.sizes(), (std::vector<int64_t>{0, 3}));
  EXPECT_TRUE(at::equal(read_npy(dir.path() / "v2.npy").tensor, at::arange(6, at::kInt).view({2, 3})));
  EXPECT_EQ(read_npy(dir.path() / "v3.npy").strings, std::vector<std::string>{"gr\xc3\xbc\xc3\x9f"});
  // Fortran order and big-endian data, as np.save writes them for a transpose or another
  // machine's array: the values numpy holds, at the same indices.
  EXPECT_TRUE(at::equal(read_npy(dir.path() / "fortran.npy").tensor, at::ones({3, 2}, at::kDouble)));
  EXPECT_TRUE(at::equal(read_npy(dir.path() / "bigendian.npy").tensor, at::arange(3, at::kFloat) - 1.5));
  EXPECT_TRUE(at::equal(read_npy(dir.path() / "bigendian_i8.npy").tensor, at::arange(4, at::kLong).view({2, 2}) * int64_t{1000000000000}));
  EXPECT_EQ(read_npy(dir.path() / "bigendian_u.npy").strings, (std::vector<std::string>{"ab", "\xc3\xbc"}));
  const NpyArray transposed = read_npy(dir.path() / "transposed.npy");
  EXPECT_EQ(transposed.shape, (std::vector<int64_t>{4, 3, 2}));
  EXPECT_TRUE(at::equal(transposed.tensor, at::arange(24, at::kInt).view({2, 3, 4}).permute({2, 1, 0})));
  EXPECT_TRUE(transposed.tensor.is_contiguous());
  EXPECT_TRUE(at::equal(read_npy(dir.path() / "fortran_big.npy").tensor, at::arange(6, at::kDouble).view({2, 3})));
  EXPECT_EQ(read_npy(dir.path() / "fortran_u.npy").strings, (std::vector<std::string>{"a", "d", "b", "e", "c", "f"}));
  EXPECT_NE(data_error([&] { read_npy(dir.path() / "object.npy"); }).find("object arrays"), std::string::npos);
  EXPECT_NE(data_error([&] { read_npy(dir.path() / "half.npy"); }).find("unsupported dtype <f2"), std::string::npos);
}

TEST(Npy, BadInputNamesTheFileAndKey) {
  TempDir dir;
  const auto junk = dir.write("junk.npy", "definitely not numpy");
  EXPECT_NE(data_error([&] { read_npy(junk); }).find("junk.npy: not a .npy array (wrong magic)"), std::string::npos);
  const std::string good = serialize_npy(NpyArray::from_tensor(at::ones({100}, at::kDouble)));
  const auto truncated = dir.write("trunc.npy", good.substr(0, good.size() - 8));
  EXPECT_NE(data_error([&] { read_npy(truncated); }).find("truncated .npy data"), std::string::npos);
  // A forged shape whose byte count overflows 64 bits (2^32 x 2^32 x 16 doubles wraps to 0):
  // refused before anything is allocated, not read as an empty array.
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296, 16), }";
  header.resize(117, ' ');
  header += '\n';
  const auto forged = dir.write("forged.npy", std::string("\x93NUMPY\x01\x00", 8) + std::string(1, static_cast<char>(header.size())) +
                                                 std::string(1, '\0') + header + std::string(8, '\0'));
  EXPECT_NE(data_error([&] { read_npy(forged); }).find("truncated .npy data"), std::string::npos);
  const auto bad_zip = dir.write("bad.npz", "PK this is not a zip");
  EXPECT_NE(data_error([&] { read_npz(bad_zip); }).find("not a readable .npz"), std::string::npos);
  EXPECT_THROW(read_npz(dir.path() / "absent.npz"), IoError);
  write_npz(dir.path() / "a.npz", sample());
  const NpzArchive a = read_npz(dir.path() / "a.npz");
  const std::string missing = data_error([&] { npz_get(a, "betas", dir.path() / "a.npz"); });
  EXPECT_NE(missing.find("a.npz: missing key 'betas'"), std::string::npos) << missing;
  const std::string shape = data_error([&] { npz_tensor(a, "trans", dir.path() / "a.npz", {-1, 4}); });
  EXPECT_NE(shape.find("a.npz:trans: wrong shape (4, 3), expected (*, 4)"), std::string::npos) << shape;
  EXPECT_NE(data_error([&] { npz_tensor(a, "gender", "a.npz"); }).find("expected a numeric array"), std::string::npos);
}

// A version 1.0 .npy of `header` (padded as numpy pads it) and `data`.
std::string npy_with_header(std::string header, const std::string& data) {
  header.resize(117, ' ');
  header += '\n';
  return std::string("\x93NUMPY\x01\x00", 8) + std::string(1, static_cast<char>(header.size())) + std::string(1, '\0') + header + data;
}

TEST(Npy, HeaderValuesAreReadAsNumpyWritesThemAndAnythingElseIsRefused) {
  const std::string four(16, '\0');
  EXPECT_EQ(parse_npy(npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }", four), "ok.npy").shape,
            (std::vector<int64_t>{2, 2}));
  EXPECT_EQ(parse_npy(npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (4L,), }", four), "py2.npy").shape,
            (std::vector<int64_t>{4}));
  EXPECT_TRUE(parse_npy(npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (), }", four), "scalar.npy").shape.empty());
  // Found by the npy fuzz target: a shape with no value at all.
  for (const char* header : {"{'descr': '<f4', 'fortran_order': False, 'shape':", "{'descr': '<f4', 'fortran_order': False, 'shape': , }",
                             "{'descr': '<f4', 'fortran_order': False, 'shape': (2 2), }",
                             "{'descr': '<f4', 'fortran_order': False, 'shape': (2,,2), }",
                             "{'descr': '<f4', 'fortran_order': False, 'shape': (-4,), }",
                             "{'descr': '<f4', 'fortran_order': Maybe, 'shape': (4,), }"}) {
    const std::string message = data_error([&] { (void)parse_npy(npy_with_header(header, four), "bad.npy"); });
    EXPECT_NE(message.find("bad.npy: malformed .npy header"), std::string::npos) << header << " -> " << message;
  }
}

// Little-endian field of `width` bytes at `at`.
void patch_le(std::string& bytes, size_t at, uint64_t value, int width) {
  for (int i = 0; i < width; ++i) bytes[at + static_cast<size_t>(i)] = static_cast<char>((value >> (8 * i)) & 0xff);
}

TEST(Npy, ZipEntryDeclaringMoreThanTheArchiveHoldsIsRefusedBeforeAllocating) {
  TempDir dir;
  write_npz(dir.path() / "stored.npz", sample(), /*compress=*/false);
  std::string bytes = read_text_file(dir.path() / "stored.npz");
  ASSERT_TRUE(parse_npz(bytes, "stored.npz").count("trans"));
  // Every entry now claims 2 GB uncompressed in its local and central headers (the sizes
  // libzip reports): a stored entry cannot hold more than the archive's few hundred bytes.
  for (size_t at = 0; (at = bytes.find("PK\x01\x02", at)) != std::string::npos; at += 4) patch_le(bytes, at + 24, 0x7fffffff, 4);
  for (size_t at = 0; (at = bytes.find("PK\x03\x04", at)) != std::string::npos; at += 4) patch_le(bytes, at + 22, 0x7fffffff, 4);
  const std::string message = data_error([&] { (void)parse_npz(bytes, "forged.npz"); });
  EXPECT_NE(message.find("declares 2147483647 bytes, more than the archive can hold"), std::string::npos) << message;
  EXPECT_NE(message.find("forged.npz:"), std::string::npos) << message;
}

TEST(Npy, UnicodeArrayOfZeroWidthCannotClaimMoreItemsThanTheFileHolds) {
  // '<U0' items take no bytes, so no byte count bounds the shape: a forged 10^15 items would
  // otherwise be an endless loop of empty strings.
  std::string header = "{'descr': '<U0', 'fortran_order': False, 'shape': (1000000000000000,), }";
  header.resize(117, ' ');
  header += '\n';
  const std::string bytes = std::string("\x93NUMPY\x01\x00", 8) + std::string(1, static_cast<char>(header.size())) + std::string(1, '\0') + header;
  const std::string message = data_error([&] { (void)parse_npy(bytes, "zero.npy"); });
  EXPECT_NE(message.find("zero.npy"), std::string::npos) << message;
}

}  // namespace
}  // namespace interact2ar::io
