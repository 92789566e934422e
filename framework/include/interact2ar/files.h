// File helpers that never leave a half-written result behind.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"

namespace interact2ar {

// Reads a whole file; IoError naming the file when it cannot be read.
INTERACT2AR_API std::string read_text_file(const std::filesystem::path& path);

// Writes `content` to a temporary file beside `path` and renames it over `path`, so readers see
// either the old file or the complete new one, never a partial write. Creates parent folders.
INTERACT2AR_API void write_file_atomic(const std::filesystem::path& path, const std::string& content);

// The same for a writer that makes the file itself (a torch archive): `write` is handed the
// temporary path beside `path`; whatever it throws, the temporary file is removed.
INTERACT2AR_API void write_file_atomic_with(const std::filesystem::path& path,
                                            const std::function<void(const std::filesystem::path& temporary)>& write);

// Parses JSON; a syntax error is a ConfigError naming the file, line and column.
INTERACT2AR_API nlohmann::json read_json_file(const std::filesystem::path& path);
INTERACT2AR_API void write_json_atomic(const std::filesystem::path& path, const nlohmann::json& value);

// A file-system-friendly name for free text: lower-case letters and digits, other runs as one
// "_", at most 60 characters ("two people shake hands" -> "two_people_shake_hands"; "" -> "prompt").
INTERACT2AR_API std::string file_name_slug(const std::string& text);

}  // namespace interact2ar
