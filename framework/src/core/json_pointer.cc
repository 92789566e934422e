#include "interact2ar/json_pointer.h"

#include "interact2ar/errors.h"

namespace interact2ar {

std::string pointer_append(const std::string& pointer, const std::string& key) {
  std::string escaped;
  for (char c : key) {
    if (c == '~') escaped += "~0";
    else if (c == '/') escaped += "~1";
    else escaped += c;
  }
  return pointer + "/" + escaped;
}

std::string pointer_append(const std::string& pointer, size_t index) {
  return pointer + "/" + std::to_string(index);
}

std::vector<std::string> split_dotted(const std::string& dotted) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t dot = dotted.find('.', start);
    parts.push_back(dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (parts.back().empty()) throw ConfigError("empty component in path '" + dotted + "'");
    if (dot == std::string::npos) return parts;
    start = dot + 1;
  }
}

std::string dotted_to_pointer(const std::string& dotted) {
  std::string pointer;
  if (dotted.empty()) return pointer;
  for (const std::string& part : split_dotted(dotted)) pointer = pointer_append(pointer, part);
  return pointer;
}

std::string pointer_or_root(const std::string& pointer) { return pointer.empty() ? "/" : pointer; }

}  // namespace interact2ar
