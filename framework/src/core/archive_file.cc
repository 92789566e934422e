#include "interact2ar/archive_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <torch/serialize/output-archive.h>

#include <cerrno>
#include <cstring>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"

namespace interact2ar {

namespace fs = std::filesystem;

void write_archive_atomic(const fs::path& file, torch::serialize::OutputArchive& archive, const std::string& what) {
  write_file_atomic_with(file, [&](const fs::path& tmp) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw IoError(std::string("cannot write: ") + std::strerror(errno), tmp.string());
    int failure = 0;
    // Every chunk is reported written, so torch finishes its archive without throwing.
    archive.save_to([&](const void* data, size_t size) -> size_t {
      for (size_t done = 0; failure == 0 && done < size;) {
        const ssize_t n = ::write(fd, static_cast<const char*>(data) + done, size - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) failure = n < 0 ? errno : ENOSPC;
        else done += static_cast<size_t>(n);
      }
      return size;
    });
    if (::close(fd) != 0 && failure == 0) failure = errno;
    if (failure != 0) {
      throw IoError("cannot write the " + what + " (" + std::strerror(failure) + "; disk full or a file-size limit?); the previous one is kept",
                    file.string());
    }
  });
}

}  // namespace interact2ar
