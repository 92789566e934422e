#include "interact2ar/errors.h"

namespace interact2ar {

int exit_code(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kUsage: return 2;
    case ErrorKind::kConfig: return 3;
    case ErrorKind::kPlugin: return 4;
    case ErrorKind::kData: return 5;
    case ErrorKind::kIo: return 6;
  }
  return kExitInternal;
}

const char* to_string(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kUsage: return "usage error";
    case ErrorKind::kConfig: return "config error";
    case ErrorKind::kPlugin: return "plugin error";
    case ErrorKind::kData: return "data error";
    case ErrorKind::kIo: return "i/o error";
  }
  return "error";
}

Error::Error(ErrorKind kind, std::string message) : kind_(kind), message_(std::move(message)) {
  rebuild();
}
Error::~Error() = default;

Error& Error::set_file(const std::string& file) {
  if (file_.empty()) file_ = file;
  rebuild();
  return *this;
}
Error& Error::set_pointer(const std::string& pointer) {
  if (pointer_.empty()) pointer_ = pointer;
  rebuild();
  return *this;
}
Error& Error::set_plugin_id(const std::string& plugin_id) {
  if (plugin_id_.empty()) plugin_id_ = plugin_id;
  rebuild();
  return *this;
}

const char* Error::what() const noexcept { return what_.c_str(); }

void Error::rebuild() {
  std::string text;
  if (!file_.empty()) text += file_ + ": ";
  if (!pointer_.empty()) text += pointer_ + ": ";
  text += message_;
  if (!plugin_id_.empty()) text += " [plugin " + plugin_id_ + "]";
  // One line, always: messages may quote user text containing newlines.
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  what_ = std::move(text);
}

UsageError::~UsageError() = default;
ConfigError::ConfigError(std::string message, std::string pointer)
    : Error(ErrorKind::kConfig, std::move(message)) {
  if (!pointer.empty()) set_pointer(pointer);
}
ConfigError::~ConfigError() = default;
PluginError::~PluginError() = default;
DataError::~DataError() = default;
IoError::IoError(std::string message, std::string file) : Error(ErrorKind::kIo, std::move(message)) {
  set_file(file);
}
IoError::~IoError() = default;

}  // namespace interact2ar
