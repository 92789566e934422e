#include "interact2ar/io/npy.h"

#include <zip.h>

#include <ATen/ATen.h>

#include <algorithm>
#include <cstring>
#include <memory>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"

namespace interact2ar::io {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[] = "\x93NUMPY";
// Deflate cannot expand more than about 1032:1 (a 258-byte match in at most two bits).
constexpr uint64_t kMaxDeflateRatio = 1032;

[[noreturn]] void bad(const std::string& where, const std::string& what) {
  DataError e(what);
  e.set_file(where);
  throw e;
}

int64_t item_size(NpyType t, int64_t max_chars) {
  switch (t) {
    case NpyType::kFloat32: case NpyType::kInt32: return 4;
    case NpyType::kFloat64: case NpyType::kInt64: return 8;
    case NpyType::kBool: return 1;
    case NpyType::kUnicode: return 4 * max_chars;
  }
  return 0;
}

at::ScalarType scalar_type(NpyType t) {
  switch (t) {
    case NpyType::kFloat32: return at::kFloat;
    case NpyType::kFloat64: return at::kDouble;
    case NpyType::kInt32: return at::kInt;
    case NpyType::kInt64: return at::kLong;
    case NpyType::kBool: return at::kBool;
    case NpyType::kUnicode: break;
  }
  throw DataError("unicode arrays have no tensor type");
}

// The value text after 'key': in a numpy header dict.
std::string header_value(const std::string& header, const std::string& key, const std::string& where) {
  for (const char quote : {'\'', '"'}) {
    const std::string k = std::string(1, quote) + key + std::string(1, quote);
    const size_t at = header.find(k);
    if (at == std::string::npos) continue;
    size_t p = header.find(':', at + k.size());
    if (p == std::string::npos) break;
    ++p;
    while (p < header.size() && header[p] == ' ') ++p;
    if (p >= header.size()) break;
    if (header[p] == '\'' || header[p] == '"') {
      const size_t end = header.find(header[p], p + 1);
      if (end == std::string::npos) break;
      return header.substr(p, end - p + 1);
    }
    if (header[p] == '(') {
      const size_t end = header.find(')', p);
      if (end == std::string::npos) break;
      return header.substr(p, end - p + 1);
    }
    size_t end = p;
    while (end < header.size() && header[end] != ',' && header[end] != '}') ++end;
    return header.substr(p, end - p);
  }
  bad(where, "malformed .npy header: no '" + key + "' in " + header);
}

// numpy writes `True` or `False`.
bool parse_fortran_order(const std::string& value, const std::string& where) {
  const size_t end = value.find_last_not_of(' ');
  const std::string v = end == std::string::npos ? "" : value.substr(0, end + 1);
  if (v == "True") return true;
  if (v == "False") return false;
  bad(where, "malformed .npy header: fortran_order is '" + value + "', not True or False");
}

// A Python tuple of extents: "()", "(3,)", "(2, 3)", Python 2's "(3L,)"; at most 18 digits each (below 10^18).
std::vector<int64_t> parse_shape(const std::string& value, const std::string& where) {
  auto malformed = [&] { bad(where, "malformed .npy header: shape " + value + " is not a tuple of sizes"); };
  if (value.size() < 2 || value.front() != '(' || value.back() != ')') malformed();
  std::vector<int64_t> shape;
  std::string number;
  bool expect_number = true;  // after '(' or ','
  for (size_t i = 1; i + 1 < value.size(); ++i) {
    const char c = value[i];
    if (std::isdigit(static_cast<unsigned char>(c))) {
      if (!expect_number) malformed();
      number += c;
      if (number.size() > 18) bad(where, "shape " + value + " has an extent beyond 10^18");
    } else if (c == ',') {
      if (number.empty()) malformed();
      shape.push_back(std::stoll(number));
      number.clear();
      expect_number = true;
    } else if (c == ' ' || (c == 'L' && !number.empty() && expect_number)) {  // Python 2 wrote "3L"
      if (!number.empty()) expect_number = false;
    } else {
      malformed();
    }
  }
  if (!number.empty()) shape.push_back(std::stoll(number));
  return shape;
}

void append_utf8(std::string& out, uint32_t c) {
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xC0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
}

std::vector<uint32_t> utf8_to_utf32(const std::string& s) {
  std::vector<uint32_t> out;
  for (size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    int n = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    if (n == 0 || i + static_cast<size_t>(n) > s.size()) throw DataError("invalid UTF-8 in string '" + s + "'");
    uint32_t cp = n == 1 ? c : n == 2 ? (c & 0x1F) : n == 3 ? (c & 0x0F) : (c & 0x07);
    for (int k = 1; k < n; ++k) cp = (cp << 6) | (static_cast<unsigned char>(s[i + static_cast<size_t>(k)]) & 0x3F);
    out.push_back(cp);
    i += static_cast<size_t>(n);
  }
  return out;
}

struct ZipCloser {
  void operator()(zip_t* z) const { if (z) zip_discard(z); }
};

}  // namespace

const char* to_string(NpyType type) {
  switch (type) {
    case NpyType::kFloat32: return "float32";
    case NpyType::kFloat64: return "float64";
    case NpyType::kInt32: return "int32";
    case NpyType::kInt64: return "int64";
    case NpyType::kBool: return "bool";
    case NpyType::kUnicode: return "unicode";
  }
  return "?";
}

int64_t NpyArray::numel() const {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return n;
}

NpyArray NpyArray::from_tensor(const at::Tensor& t) {
  NpyArray a;
  switch (t.scalar_type()) {
    case at::kFloat: a.type = NpyType::kFloat32; break;
    case at::kDouble: a.type = NpyType::kFloat64; break;
    case at::kInt: a.type = NpyType::kInt32; break;
    case at::kLong: a.type = NpyType::kInt64; break;
    case at::kBool: a.type = NpyType::kBool; break;
    default: throw DataError(std::string("cannot store a ") + c10::toString(t.scalar_type()) + " tensor in .npy");
  }
  a.shape = t.sizes().vec();
  a.tensor = t.detach().cpu().contiguous();
  return a;
}

NpyArray NpyArray::from_strings(std::vector<std::string> strings, std::vector<int64_t> shape) {
  NpyArray a;
  a.type = NpyType::kUnicode;
  a.shape = shape.empty() && strings.size() != 1 ? std::vector<int64_t>{static_cast<int64_t>(strings.size())} : shape;
  a.strings = std::move(strings);
  if (a.numel() != static_cast<int64_t>(a.strings.size())) throw DataError("string array shape does not match its size");
  return a;
}

namespace {

// Reverses the bytes of each of `count` items of `size` bytes (4 or 8; 1 needs nothing).
void swap_bytes(void* data, int64_t count, int64_t size) {
  auto* p = static_cast<unsigned char*>(data);
  for (int64_t i = 0; i < count; ++i, p += size) std::reverse(p, p + size);
}

// A Fortran-order array read as if it were C-order holds the transpose: its data is the
// C-order array of the reversed shape. Permuting that back gives the array numpy meant.
void to_c_order(NpyArray& a) {
  std::vector<int64_t> reversed(a.shape.rbegin(), a.shape.rend()), axes;
  for (int64_t k = static_cast<int64_t>(a.shape.size()) - 1; k >= 0; --k) axes.push_back(k);
  if (a.type == NpyType::kUnicode) {
    // Strings: the same permutation applied to their positions.
    const at::Tensor order = at::arange(a.numel(), at::kLong).view(reversed).permute(axes).contiguous().view({-1});
    std::vector<std::string> strings;
    const auto o = order.accessor<int64_t, 1>();
    for (int64_t i = 0; i < order.size(0); ++i) strings.push_back(a.strings[static_cast<size_t>(o[i])]);
    a.strings = std::move(strings);
  } else {
    a.tensor = a.tensor.view(reversed).permute(axes).contiguous();
  }
}

}  // namespace

NpyArray parse_npy(const std::string& bytes, const std::string& where) {
  if (bytes.size() < 10 || bytes.compare(0, 6, kMagic, 6) != 0) bad(where, "not a .npy array (wrong magic)");
  const auto major = static_cast<unsigned char>(bytes[6]);
  size_t header_len = 0, header_start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) bad(where, "truncated .npy header");
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + static_cast<size_t>(i)])) << (8 * i);
    header_start = 12;
  } else {
    bad(where, ".npy format version " + std::to_string(major) + " is not supported (1, 2 or 3)");
  }
  if (bytes.size() < header_start + header_len) bad(where, "truncated .npy header");
  const std::string header = bytes.substr(header_start, header_len);

  NpyArray a;
  const std::string descr = header_value(header, "descr", where);
  if (descr.size() < 4 || (descr.front() != '\'' && descr.front() != '"')) bad(where, "unsupported dtype " + descr);
  const std::string d = descr.substr(1, descr.size() - 2);
  if (d.find('O') != std::string::npos) bad(where, "object arrays are not supported (they need pickle)");
  // Byte order: '<' little, '>' big (data from another machine: swapped on reading), '=' native
  // (little here), '|' not applicable (one-byte types).
  const char order = d[0];
  if (order != '<' && order != '>' && order != '=' && order != '|') bad(where, "unsupported dtype " + d);
  const bool swap = order == '>';
  const std::string code = d.substr(1);
  if (code == "f4" && order != '|') a.type = NpyType::kFloat32;
  else if (code == "f8" && order != '|') a.type = NpyType::kFloat64;
  else if (code == "i4" && order != '|') a.type = NpyType::kInt32;
  else if (code == "i8" && order != '|') a.type = NpyType::kInt64;
  else if (code == "b1" && order == '|') a.type = NpyType::kBool;
  else if (code.size() > 1 && code[0] == 'U') {
    a.type = NpyType::kUnicode;
    const std::string width = code.substr(1);
    // 1 .. 2^24 characters: a zero width would let a shape claim items no byte count bounds.
    if (width.size() > 8 || width.find_first_not_of("0123456789") != std::string::npos) bad(where, "unsupported dtype " + d);
    a.max_chars = std::stoll(width);
    if (a.max_chars < 1 || a.max_chars > (int64_t{1} << 24)) bad(where, "unsupported dtype " + d + " (unicode of 1 to 2^24 characters)");
  } else {
    bad(where, "unsupported dtype " + d + " (float32, float64, int32, int64, bool and unicode are)");
  }
  const bool fortran = parse_fortran_order(header_value(header, "fortran_order", where), where);
  const std::string shape = header_value(header, "shape", where);
  a.shape = parse_shape(shape, where);
  if (a.shape.size() > 64) bad(where, "shape of " + std::to_string(a.shape.size()) + " dimensions (numpy allows 64)");
  const size_t data_start = header_start + header_len;
  // A forged shape must not overflow into a small size: every step of the product is checked
  // against what the file holds, before anything is allocated.
  const auto available = static_cast<uint64_t>(bytes.size() - data_start);
  uint64_t needed = static_cast<uint64_t>(item_size(a.type, a.max_chars));
  for (int64_t extent : a.shape) {
    if (extent != 0 && needed > available / static_cast<uint64_t>(extent)) {
      bad(where, "truncated .npy data: " + std::to_string(available) + " bytes, shape " + shape + " needs more");
    }
    needed *= static_cast<uint64_t>(extent);
  }
  if (available < needed) {
    bad(where, "truncated .npy data: " + std::to_string(available) + " bytes, shape needs " + std::to_string(needed));
  }
  const int64_t count = a.numel();
  const char* data = bytes.data() + data_start;
  if (a.type == NpyType::kUnicode) {
    for (int64_t i = 0; i < count; ++i) {
      std::string s;
      for (int64_t c = 0; c < a.max_chars; ++c) {
        uint32_t cp;
        std::memcpy(&cp, data + 4 * (i * a.max_chars + c), 4);
        if (swap) cp = __builtin_bswap32(cp);
        if (cp == 0) break;
        append_utf8(s, cp);
      }
      a.strings.push_back(std::move(s));
    }
  } else {
    a.tensor = at::empty(a.shape, at::TensorOptions().dtype(scalar_type(a.type)));
    if (needed > 0) std::memcpy(a.tensor.data_ptr(), data, needed);  // an empty tensor has no data pointer
    if (swap) swap_bytes(a.tensor.data_ptr(), count, item_size(a.type, a.max_chars));
  }
  if (fortran && a.shape.size() > 1) to_c_order(a);
  return a;
}

std::string serialize_npy(const NpyArray& a) {
  std::string descr;
  int64_t max_chars = a.max_chars;
  std::vector<std::vector<uint32_t>> utf32;
  switch (a.type) {
    case NpyType::kFloat32: descr = "<f4"; break;
    case NpyType::kFloat64: descr = "<f8"; break;
    case NpyType::kInt32: descr = "<i4"; break;
    case NpyType::kInt64: descr = "<i8"; break;
    case NpyType::kBool: descr = "|b1"; break;
    case NpyType::kUnicode:
      for (const std::string& s : a.strings) {
        utf32.push_back(utf8_to_utf32(s));
        max_chars = std::max<int64_t>(max_chars, static_cast<int64_t>(utf32.back().size()));
      }
      max_chars = std::max<int64_t>(max_chars, 1);
      descr = "<U" + std::to_string(max_chars);
      break;
  }
  std::string shape = "(";
  for (size_t i = 0; i < a.shape.size(); ++i) shape += std::to_string(a.shape[i]) + ", ";
  if (a.shape.size() > 1) shape.resize(shape.size() - 2);
  else if (a.shape.size() == 1) shape.resize(shape.size() - 1);
  shape += ")";
  std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  // Pad with spaces so the data starts at a multiple of 64 bytes, ending in '\n'.
  const bool v2 = header.size() + 11 > 65535;
  const size_t prefix = v2 ? 12 : 10;
  const size_t total = ((prefix + header.size() + 1 + 63) / 64) * 64;
  header.append(total - prefix - header.size() - 1, ' ');
  header += '\n';
  std::string out(kMagic, 6);
  out += static_cast<char>(v2 ? 2 : 1);
  out += '\0';
  const size_t len = header.size();
  out += static_cast<char>(len & 0xFF);
  out += static_cast<char>((len >> 8) & 0xFF);
  if (v2) {
    out += static_cast<char>((len >> 16) & 0xFF);
    out += static_cast<char>((len >> 24) & 0xFF);
  }
  out += header;
  if (a.type == NpyType::kUnicode) {
    for (const auto& s : utf32) {
      for (int64_t c = 0; c < max_chars; ++c) {
        const uint32_t cp = c < static_cast<int64_t>(s.size()) ? s[static_cast<size_t>(c)] : 0;
        out.append(reinterpret_cast<const char*>(&cp), 4);
      }
    }
  } else {
    const at::Tensor t = a.tensor.contiguous();
    if (t.scalar_type() != scalar_type(a.type) || t.sizes().vec() != a.shape) {
      throw DataError("NpyArray tensor does not match its type or shape");
    }
    out.append(static_cast<const char*>(t.data_ptr()), static_cast<size_t>(t.numel() * t.element_size()));
  }
  return out;
}

NpyArray read_npy(const fs::path& path) { return parse_npy(read_text_file(path), path.string()); }

void write_npy(const fs::path& path, const NpyArray& array) { write_file_atomic(path, serialize_npy(array)); }

NpzArchive parse_npz(const std::string& bytes, const std::string& where) {
  zip_error_t error;
  zip_error_init(&error);
  zip_source_t* source = zip_source_buffer_create(bytes.data(), bytes.size(), 0, &error);
  if (source == nullptr) bad(where, std::string("cannot read the archive: ") + zip_error_strerror(&error));
  std::unique_ptr<zip_t, ZipCloser> archive(zip_open_from_source(source, ZIP_RDONLY, &error));
  if (!archive) {
    zip_source_free(source);
    const std::string text = zip_error_strerror(&error);
    zip_error_fini(&error);
    bad(where, "not a readable .npz (zip) archive: " + text);
  }
  zip_error_fini(&error);
  NpzArchive out;
  const zip_int64_t n = zip_get_num_entries(archive.get(), 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    if (zip_stat_index(archive.get(), static_cast<zip_uint64_t>(i), 0, &st) != 0) {
      bad(where, std::string("cannot read zip entry: ") + zip_strerror(archive.get()));
    }
    std::string name = st.name;
    // The sizes a zip entry declares are checked against the archive before anything is
    // allocated: a stored entry holds at most the archive's bytes, a deflated one at most
    // kMaxDeflateRatio times its compressed bytes (deflate's limit).
    const bool stored = (st.valid & ZIP_STAT_COMP_METHOD) && st.comp_method == ZIP_CM_STORE;
    const uint64_t bound = stored ? bytes.size() : std::min<uint64_t>(st.comp_size, bytes.size()) * kMaxDeflateRatio;
    if (!(st.valid & ZIP_STAT_SIZE) || !(st.valid & ZIP_STAT_COMP_SIZE) || st.size > bound) {
      bad(where + ":" + name, "zip entry declares " + std::to_string(st.size) + " bytes, more than the archive can hold");
    }
    zip_file_t* f = zip_fopen_index(archive.get(), static_cast<zip_uint64_t>(i), 0);
    if (f == nullptr) bad(where + ":" + name, std::string("cannot open zip entry: ") + zip_strerror(archive.get()));
    std::string entry(static_cast<size_t>(st.size), '\0');
    const zip_int64_t got = zip_fread(f, entry.data(), st.size);
    zip_fclose(f);
    if (got < 0 || static_cast<zip_uint64_t>(got) != st.size) bad(where + ":" + name, "truncated or corrupt zip entry");
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    if (out.count(name) > 0) bad(where + ":" + name, "the archive holds two arrays of this name");
    out[name] = parse_npy(entry, where + ":" + name);
  }
  return out;
}

NpzArchive read_npz(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("no such file", path.string());
  return parse_npz(read_text_file(path), path.string());
}

namespace {

// Reads a whole (closed) libzip source into memory.
std::string read_zip_source(zip_source_t* source, const fs::path& path) {
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_source_stat(source, &st) != 0 || (st.valid & ZIP_STAT_SIZE) == 0 || zip_source_open(source) != 0) {
    throw IoError(std::string("cannot read the zip written in memory: ") + zip_error_strerror(zip_source_error(source)), path.string());
  }
  std::string bytes(st.size, '\0');
  const zip_int64_t got = zip_source_read(source, bytes.data(), st.size);
  zip_source_close(source);
  if (got < 0 || static_cast<zip_uint64_t>(got) != st.size) throw IoError("cannot read the zip written in memory", path.string());
  return bytes;
}

}  // namespace

// The archive is made in memory and written by write_file_atomic, as every other file: libzip's
// own file writer (a temporary of its own, renamed over the path) is not used.
void write_npz(const fs::path& path, const NpzArchive& arrays, bool compress, int level) {
  if (level < 0 || level > 9) throw IoError("deflate level must be 0 (default) .. 9, got " + std::to_string(level), path.string());
  zip_error_t error;
  zip_error_init(&error);
  zip_source_t* memory = zip_source_buffer_create(nullptr, 0, 0, &error);
  if (memory == nullptr) throw IoError(std::string("cannot create zip: ") + zip_error_strerror(&error), path.string());
  zip_source_keep(memory);  // read back after zip_close
  std::unique_ptr<zip_source_t, void (*)(zip_source_t*)> keep(memory, zip_source_free);
  zip_t* archive = zip_open_from_source(memory, ZIP_TRUNCATE, &error);
  if (archive == nullptr) {
    const std::string why = zip_error_strerror(&error);
    zip_error_fini(&error);
    throw IoError("cannot create zip: " + why, path.string());
  }
  zip_error_fini(&error);
  std::vector<std::string> buffers;  // must outlive zip_close
  buffers.reserve(arrays.size());
  for (const auto& [key, array] : arrays) {
    buffers.push_back(serialize_npy(array));
    zip_source_t* src = zip_source_buffer(archive, buffers.back().data(), buffers.back().size(), 0);
    const zip_int64_t index = src ? zip_file_add(archive, (key + ".npy").c_str(), src, ZIP_FL_ENC_UTF_8 | ZIP_FL_OVERWRITE) : -1;
    if (index < 0) {
      if (src) zip_source_free(src);
      const std::string why = zip_strerror(archive);
      zip_discard(archive);
      throw IoError("cannot add '" + key + "' to zip: " + why, path.string());
    }
    zip_set_file_compression(archive, static_cast<zip_uint64_t>(index), compress ? ZIP_CM_DEFLATE : ZIP_CM_STORE, compress ? static_cast<zip_uint32_t>(level) : 0);
  }
  if (zip_close(archive) != 0) {
    const std::string why = zip_strerror(archive);
    zip_discard(archive);
    throw IoError("cannot write zip: " + why, path.string());
  }
  write_file_atomic(path, read_zip_source(memory, path));
}

const NpyArray& npz_get(const NpzArchive& archive, const std::string& key, const fs::path& file) {
  auto it = archive.find(key);
  if (it == archive.end()) {
    std::string keys;
    for (const auto& [k, v] : archive) keys += (keys.empty() ? "" : ", ") + k;
    bad(file.string(), "missing key '" + key + "' (has: " + keys + ")");
  }
  return it->second;
}

at::Tensor npz_tensor(const NpzArchive& archive, const std::string& key, const fs::path& file,
                      const std::vector<int64_t>& shape) {
  const NpyArray& a = npz_get(archive, key, file);
  const std::string where = file.string() + ":" + key;
  if (a.type == NpyType::kUnicode) bad(where, "expected a numeric array, got strings");
  auto text = [](const std::vector<int64_t>& s) {
    std::string t = "(";
    for (size_t i = 0; i < s.size(); ++i) t += (i ? ", " : "") + (s[i] < 0 ? std::string("*") : std::to_string(s[i]));
    return t + ")";
  };
  if (!shape.empty()) {
    bool ok = shape.size() == a.shape.size();
    for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || shape[i] == a.shape[i];
    if (!ok) bad(where, "wrong shape " + text(a.shape) + ", expected " + text(shape));
  }
  return a.tensor;
}

}  // namespace interact2ar::io
