#include "interact2ar/npm_packages.h"

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "interact2ar/errors.h"
#include "interact2ar/motion/skeleton.h"

namespace interact2ar {

namespace fs = std::filesystem;

fs::path npm_cache_dir() {
  if (const char* env = std::getenv("INTERACT2AR_NPM_CACHE"); env != nullptr && *env != '\0') return env;
  const char* home = std::getenv("HOME");
  return fs::path(home != nullptr ? home : "/tmp") / ".cache" / "interact2ar" / "npm";
}

std::optional<fs::path> npm_package_dir(const std::string& name, std::string* why) {
  const fs::path list = motion::data_dir() / "npm_packages.txt";
  std::ifstream in(list);
  if (!in) throw IoError("cannot open", list.string());
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string package, version;
    fields >> package >> version;
    if (package != name) continue;
    const fs::path dir = npm_cache_dir() / (package + "-" + version) / "package";
    if (fs::is_directory(dir)) return dir;
    if (why != nullptr) *why = "npm package " + package + "@" + version + " is not in " + dir.parent_path().string() + " (scripts/setup.sh fetches it)";
    return std::nullopt;
  }
  DataError e("no npm package '" + name + "' in the list");
  e.set_file(list.string());
  throw e;
}

}  // namespace interact2ar
