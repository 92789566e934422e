#include "interact2ar/files.h"

#include <cctype>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "interact2ar/errors.h"

namespace interact2ar {

namespace fs = std::filesystem;

namespace {

std::string errno_text() { return std::strerror(errno); }

// Flushes a file (or a folder's entries) to the disk; IoError when the disk reports a failure.
void sync_path(const fs::path& path, bool directory) {
  const int fd = ::open(path.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) {
    if (directory) return;  // some file systems do not open folders: the rename still stands
    throw IoError("cannot reopen to flush: " + errno_text(), path.string());
  }
  const int rc = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (rc != 0 && !(directory && (error == EINVAL || error == EROFS))) {
    throw IoError(std::string("cannot flush to the disk (disk full?): ") + std::strerror(error), path.string());
  }
}

// "<name>.tmp.<pid>", optionally with an extension after the pid (images keep theirs).
bool is_temporary_name(const std::string& name) {
  const size_t at = name.rfind(".tmp.");
  if (at == std::string::npos || at == 0 || at + 5 == name.size()) return false;
  const size_t digits_end = name.find_first_not_of("0123456789", at + 5);
  if (digits_end == at + 5) return false;
  return digits_end == std::string::npos || name.find('.', digits_end + 1) == std::string::npos;
}

}  // namespace

std::string read_text_file(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw IoError("is a directory, expected a file", path.string());
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(std::string("cannot open: ") + std::strerror(errno), path.string());
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw IoError("read failed", path.string());
  return buffer.str();
}

void write_file_atomic_with(const fs::path& path, const std::function<void(const fs::path& temporary)>& write) {
  std::error_code ec;
  if (path.has_parent_path()) {
    fs::create_directories(path.parent_path(), ec);
    if (ec) throw IoError("cannot create folder: " + ec.message(), path.parent_path().string());
  }
  const fs::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  try {
    write(tmp);
    sync_path(tmp, false);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw IoError("cannot rename temporary file into place: " + ec.message(), path.string());
  }
  sync_path(path.has_parent_path() ? path.parent_path() : fs::path("."), true);
}

int remove_stale_temporaries(const fs::path& dir) {
  int removed = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file(ec) && is_temporary_name(it->path().filename().string()) && fs::remove(it->path(), ec)) ++removed;
  }
  return removed;
}

LineLog::LineLog(const fs::path& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError("cannot open the log: " + errno_text(), path.string());
}

LineLog::~LineLog() {
  if (fd_ >= 0) ::close(fd_);
}

void LineLog::write_line(const std::string& line) {
  const std::string bytes = line + "\n";
  const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
  if (n == static_cast<ssize_t>(bytes.size())) return;
  const std::string why = n < 0 ? errno_text() : "only " + std::to_string(n) + " of " + std::to_string(bytes.size()) + " bytes written";
  // The part that got in is the last n bytes of the file (appends only): cut it off again.
  if (n > 0 && ::ftruncate(fd_, ::lseek(fd_, 0, SEEK_END) - n) != 0) {
    throw IoError("log line torn (" + why + ") and cannot be cut off: " + errno_text(), path_.string());
  }
  throw IoError("cannot append to the log (disk full or a file-size limit?): " + why, path_.string());
}

void trim_log_after_step(const fs::path& path, int64_t step) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  const std::string text = read_text_file(path);
  std::string kept;
  bool dropped = false;
  size_t from = 0;
  while (from < text.size()) {
    const size_t end = text.find('\n', from);
    if (end == std::string::npos) {  // a torn last line
      dropped = true;
      break;
    }
    const std::string line = text.substr(from, end - from);
    from = end + 1;
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || (j.is_object() && j.contains("step") && j["step"].is_number() && j["step"].get<double>() > static_cast<double>(step))) {
      dropped = true;
      continue;
    }
    kept += line + "\n";
  }
  if (dropped) write_file_atomic(path, kept);
}

FolderLock::FolderLock(const fs::path& dir) {
  const fs::path file = dir / ".lock";
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError("cannot create the folder's lock file: " + errno_text(), file.string());
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    char holder[32] = {0};
    const ssize_t n = ::pread(fd_, holder, sizeof holder - 1, 0);
    ::close(fd_);
    fd_ = -1;
    const std::string pid = n > 0 ? std::string(holder, static_cast<size_t>(n)) : std::string("unknown");
    throw IoError("another interact2ar job (pid " + pid.substr(0, pid.find('\n')) +
                      ") is writing to this folder; wait for it to finish or choose another output folder",
                  dir.string());
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
    // The lock holds without the pid; only the message of a refused job loses it.
  }
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) ::close(fd_);
}

void write_file_atomic(const fs::path& path, const std::string& content) {
  write_file_atomic_with(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(std::string("cannot write: ") + std::strerror(errno), tmp.string());
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) throw IoError("write failed (disk full?)", tmp.string());
  });
}

nlohmann::json read_json_file(const fs::path& path) {
  const std::string text = read_text_file(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ..." or, for
    // a number beyond a double, "[json.exception.out_of_range.406] number overflow parsing '1e999'".
    std::string what = e.what();
    size_t start = what.find("parse error");
    if (start == std::string::npos) start = what.find("] ") == std::string::npos ? std::string::npos : what.find("] ") + 2;
    ConfigError error("invalid JSON: " + (start == std::string::npos ? what : what.substr(start)));
    error.set_file(path.string());
    throw error;
  }
}

void write_json_atomic(const fs::path& path, const nlohmann::json& value) {
  write_file_atomic(path, value.dump(2) + "\n");
}

std::string file_name_slug(const std::string& text) {
  std::string s;
  for (char c : text) {
    if (std::isalnum(static_cast<unsigned char>(c))) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    else if (!s.empty() && s.back() != '_') s += '_';
  }
  while (!s.empty() && s.back() == '_') s.pop_back();
  s = s.substr(0, 60);
  return s.empty() ? "prompt" : s;
}

}  // namespace interact2ar
