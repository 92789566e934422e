// Typed errors with context.
//
// Library code throws these; only the CLI turns them into a one-line message and an exit code.
// Every error carries, where known, the file it concerns, a JSON pointer into that file
// (RFC 6901, e.g. "/generation/memory/short_frames") and the id of the plugin involved, so a
// user can find the offending value without a stack trace. Context can be added while the
// exception travels up: a loader that knows the file catches, calls set_file(), rethrows.
#pragma once

#include <stdexcept>
#include <string>

#include "interact2ar/export.h"

namespace interact2ar {

enum class ErrorKind {
  kUsage,   // bad command line
  kConfig,  // bad experiment / option value
  kPlugin,  // plugin library or plugin id problem
  kData,    // bad dataset / array content
  kIo,      // file system failure
};

// Process exit codes, one per error kind. 1 is reserved for unexpected internal errors.
constexpr int kExitInternal = 1;
int INTERACT2AR_API exit_code(ErrorKind kind);
const char INTERACT2AR_API* to_string(ErrorKind kind);

class INTERACT2AR_API Error : public std::exception {
 public:
  Error(ErrorKind kind, std::string message);
  ~Error() override;

  ErrorKind kind() const { return kind_; }
  const std::string& message() const { return message_; }
  const std::string& file() const { return file_; }
  const std::string& pointer() const { return pointer_; }
  const std::string& plugin_id() const { return plugin_id_; }

  // Each setter keeps an existing value: the innermost context is the most precise one.
  Error& set_file(const std::string& file);
  Error& set_pointer(const std::string& pointer);
  Error& set_plugin_id(const std::string& plugin_id);

  // "<file>: <pointer>: <message> [plugin <id>]" with absent parts left out.
  const char* what() const noexcept override;

 private:
  void rebuild();

  ErrorKind kind_;
  std::string message_;
  std::string file_;
  std::string pointer_;
  std::string plugin_id_;
  std::string what_;
};

class INTERACT2AR_API UsageError : public Error {
 public:
  explicit UsageError(std::string message) : Error(ErrorKind::kUsage, std::move(message)) {}
  ~UsageError() override;
};

class INTERACT2AR_API ConfigError : public Error {
 public:
  explicit ConfigError(std::string message, std::string pointer = "");
  ~ConfigError() override;
};

class INTERACT2AR_API PluginError : public Error {
 public:
  explicit PluginError(std::string message) : Error(ErrorKind::kPlugin, std::move(message)) {}
  ~PluginError() override;
};

class INTERACT2AR_API DataError : public Error {
 public:
  explicit DataError(std::string message) : Error(ErrorKind::kData, std::move(message)) {}
  ~DataError() override;
};

class INTERACT2AR_API IoError : public Error {
 public:
  IoError(std::string message, std::string file);
  ~IoError() override;
};

}  // namespace interact2ar
