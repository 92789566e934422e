// Torch archives (checkpoints) on disk, written as safely as every other file (files.h).
#pragma once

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

}  // namespace interact2ar
