// Torch archives (checkpoints) on disk, written as safely as every other file (files.h).
#pragma once

#include <exception>
#include <filesystem>
#include <string>

#include "interact2ar/export.h"

namespace torch::serialize {
class OutputArchive;
}

namespace interact2ar {

// Writes `archive` atomically to `file` (write_file_atomic_with). torch's own file writer, when a
// write fails (a full disk, a file-size limit), throws again from its destructor and terminates
// the process; this one writes the bytes itself and reports the first failure afterwards as an
// IoError naming `file` ("cannot write the <what> ...; the previous one is kept").
INTERACT2AR_API void write_archive_atomic(const std::filesystem::path& file, torch::serialize::OutputArchive& archive,
                                          const std::string& what);

// Reads every entry of the torch archive `file` (a zip) and checks it against the CRC-32 its
// writer recorded; IoError naming `file` and the entry ("damaged <what>: ...") when the file is
// not a zip or an entry fails. libtorch's loader trusts the archive's contents: bytes damaged on
// disk or in transfer can crash it (its type parser, its unpickler), so loaders call this first.
INTERACT2AR_API void check_archive_integrity(const std::filesystem::path& file, const std::string& what);

// What libtorch threw while reading an archive (c10::Error, torch::jit's errors), without the
// backtrace torch appends after the first line.
INTERACT2AR_API std::string archive_error_text(const std::exception& error);

}  // namespace interact2ar
