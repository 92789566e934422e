// File helpers that never leave a half-written result behind.
#pragma once

#include <filesystem>
#include <cstdint>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"

namespace interact2ar {

// Reads a whole file; IoError naming the file when it cannot be read.
INTERACT2AR_API std::string read_text_file(const std::filesystem::path& path);

// Writes `content` to a temporary file beside `path`, flushes it to the disk and renames it over
// `path`, so readers — and a restart after a crash or power loss — see either the old file or the
// complete new one, never a partial write. Creates parent folders. The temporary is named
// "<path>.tmp.<pid>" (remove_stale_temporaries() clears those a killed process left).
INTERACT2AR_API void write_file_atomic(const std::filesystem::path& path, const std::string& content);

// The same for a writer that makes the file itself (a torch archive): `write` is handed the
// temporary path beside `path`; whatever it throws, the temporary file is removed.
INTERACT2AR_API void write_file_atomic_with(const std::filesystem::path& path,
                                            const std::function<void(const std::filesystem::path& temporary)>& write);

// Removes the "<name>.tmp.<pid>" files a killed writer left in `dir` and its sub-folders (only
// while no other process writes there: see FolderLock). Returns how many.
INTERACT2AR_API int remove_stale_temporaries(const std::filesystem::path& dir);

// A log of one JSON object per line that a crash cannot tear: each line goes to the file in one
// append, and a line the disk could not take whole (full disk, file-size limit) is cut off again
// and reported as an IoError, so the file always ends in a complete line.
class INTERACT2AR_API LineLog {
 public:
  explicit LineLog(const std::filesystem::path& path);  // appends; creates the file
  ~LineLog();
  LineLog(const LineLog&) = delete;
  LineLog& operator=(const LineLog&) = delete;
  void write_line(const std::string& line);

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

// Keeps the lines of a LineLog up to a resumed checkpoint: lines whose "step" is above `step`
// (written after the checkpoint a killed run resumes from) and an incomplete last line go; other
// lines (no "step") stay. Rewritten atomically; nothing happens when there is nothing to drop.
INTERACT2AR_API void trim_log_after_step(const std::filesystem::path& path, int64_t step);

// Holds an exclusive lock on a folder (its file ".lock") for the object's life, so two jobs never
// write one output folder at once: the second gets an IoError naming the folder and the holder's
// pid. The operating system releases the lock when the holder ends, however it ends.
class INTERACT2AR_API FolderLock {
 public:
  explicit FolderLock(const std::filesystem::path& dir);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

// Parses JSON; a syntax error is a ConfigError naming the file, line and column.
INTERACT2AR_API nlohmann::json read_json_file(const std::filesystem::path& path);
INTERACT2AR_API void write_json_atomic(const std::filesystem::path& path, const nlohmann::json& value);

// A file-system-friendly name for free text: lower-case letters and digits, other runs as one
// "_", at most 60 characters ("two people shake hands" -> "two_people_shake_hands"; "" -> "prompt").
INTERACT2AR_API std::string file_name_slug(const std::string& text);

}  // namespace interact2ar
