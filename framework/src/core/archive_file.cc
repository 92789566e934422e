#include "interact2ar/archive_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <torch/serialize/output-archive.h>
#include <zip.h>

#include <cerrno>
#include <cstring>
#include <vector>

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

std::string archive_error_text(const std::exception& error) {
  const std::string what = error.what();
  return what.substr(0, what.find('\n'));
}

void check_archive_integrity(const fs::path& file, const std::string& what) {
  int code = 0;
  zip_t* archive = zip_open(file.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
  if (archive == nullptr) {
    zip_error_t error;
    zip_error_init_with_code(&error, code);
    const std::string text = zip_error_strerror(&error);
    zip_error_fini(&error);
    throw IoError("damaged " + what + " (not a readable archive: " + text + ")", file.string());
  }
  std::string problem;
  std::vector<char> buffer(1 << 16);
  const zip_int64_t n = zip_get_num_entries(archive, 0);
  for (zip_int64_t i = 0; problem.empty() && i < n; ++i) {
    const char* name = zip_get_name(archive, static_cast<zip_uint64_t>(i), 0);
    zip_file_t* entry = zip_fopen_index(archive, static_cast<zip_uint64_t>(i), 0);
    if (entry == nullptr) {
      problem = std::string("cannot open entry ") + (name ? name : "?") + ": " + zip_strerror(archive);
      break;
    }
    // libzip compares the CRC-32 when a read reaches the entry's end: read until it reports that.
    zip_int64_t got = 0;
    while ((got = zip_fread(entry, buffer.data(), buffer.size())) > 0) {
    }
    if (got < 0) problem = std::string("entry ") + (name ? name : "?") + ": " + zip_file_strerror(entry);
    zip_fclose(entry);
  }
  zip_discard(archive);
  if (!problem.empty()) throw IoError("damaged " + what + " (" + problem + ")", file.string());
}

}  // namespace interact2ar
