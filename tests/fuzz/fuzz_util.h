// Helpers shared by the fuzz targets: a scratch folder per process, and the rule every target
// checks — a reader either returns or throws the toolkit's Error (a clear one-line message);
// any other exception, a crash, a leak or a sanitizer report is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "interact2ar/errors.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar::fuzz {

// A folder of this process's own under $TMPDIR, made once, removed at exit.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = std::filesystem::temp_directory_path() / ("interact2ar-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(std::filesystem::temp_directory_path() / ("interact2ar-fuzz-" + std::to_string(::getpid())), ec);
    });
    return d;
  }();
  return dir;
}

inline void write_bytes(const std::filesystem::path& file, const std::string& bytes) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Splits the input at every occurrence of `separator` (a structured input from one byte string:
// the corpus files use the same separator, so a fuzzer mutates each part).
inline std::vector<std::string> split_parts(const uint8_t* data, size_t size, const std::string& separator) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> parts;
  size_t from = 0;
  for (size_t at; (at = all.find(separator, from)) != std::string::npos; from = at + separator.size()) parts.push_back(all.substr(from, at - from));
  parts.push_back(all.substr(from));
  return parts;
}

// Runs `body`; the toolkit's own errors are the expected answer to bad input, anything else
// escapes and libFuzzer reports it (an uncaught exception aborts).
template <typename Body>
void expect_clean_outcome(Body&& body) {
  try {
    body();
  } catch (const Error&) {
  }
}

// Where a target writes its seed inputs: $INTERACT2AR_FUZZ_SEEDS (scripts/fuzz.sh sets it for a
// first run that only writes them), or empty.
inline std::filesystem::path seed_dir() {
  const char* dir = std::getenv("INTERACT2AR_FUZZ_SEEDS");
  return dir && *dir ? std::filesystem::path(dir) : std::filesystem::path();
}

inline void write_seed(const std::string& name, const std::string& bytes) {
  const std::filesystem::path dir = seed_dir();
  if (!dir.empty()) write_bytes(dir / name, bytes);
}

inline std::string read_bytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The toolkit's plugins, found as the CLI finds them (../plugins beside the executable), loaded
// once and kept for the process's life (no object a plugin made may outlive its library).
inline const PluginRegistry& registry() {
  static PluginRegistry* r = [] {
    auto* made = new PluginRegistry;
    load_plugins(*made, {});
    return made;
  }();
  return *r;
}

}  // namespace interact2ar::fuzz
