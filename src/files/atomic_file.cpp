// The atomic file writer (see atomic_file.hpp): POSIX open/write/fsync/rename.
#include "files/atomic_file.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <unistd.h>

namespace deepbin {
namespace {

[[noreturn]] void throwErrno(const std::string& what, const std::filesystem::path& path, int error) {
  throw FileError(fmt::format("{} '{}': {}", what, path.string(), std::strerror(error)));
}

std::filesystem::path temporaryFor(const std::filesystem::path& path) {
  std::filesystem::path tmp = path;
  tmp += fmt::format(".tmp-{}", ::getpid());
  return tmp;
}

}  // namespace

AtomicFileWriter::AtomicFileWriter(std::filesystem::path path) : path_(std::move(path)), tmp_(temporaryFor(path_)) {
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const int error = errno;
    throwErrno(fmt::format("cannot write '{}': cannot create the temporary", path_.string()), tmp_, error);
  }
}

AtomicFileWriter::~AtomicFileWriter() { abandon(); }

void AtomicFileWriter::abandon() {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  ::unlink(tmp_.c_str());
}

void AtomicFileWriter::append(const char* data, std::size_t size) {
  if (fd_ < 0) throw FileError(fmt::format("cannot write '{}': the writer is closed", path_.string()));
  std::size_t written = 0;
  while (written < size) {
    const ssize_t n = ::write(fd_, data + written, size - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error = errno;
      abandon();
      throwErrno(fmt::format("cannot write '{}': writing", path_.string()), tmp_, error);
    }
    written += static_cast<std::size_t>(n);
  }
}

void AtomicFileWriter::commit() {
  if (fd_ < 0) throw FileError(fmt::format("cannot write '{}': the writer is closed", path_.string()));
  if (::fsync(fd_) != 0) {
    const int error = errno;
    abandon();
    throwErrno(fmt::format("cannot write '{}': fsync of", path_.string()), tmp_, error);
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(tmp_.c_str());
    throwErrno(fmt::format("cannot write '{}': closing", path_.string()), tmp_, error);
  }
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const int error = errno;
    ::unlink(tmp_.c_str());
    throwErrno(fmt::format("cannot rename '{}' to", tmp_.string()), path_, error);
  }
  std::filesystem::path folder = path_.parent_path();
  if (folder.empty()) folder = ".";
  const int dir_fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {  // the rename is done; failing to sync the folder only weakens durability
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

void writeFileAtomically(const std::filesystem::path& path, const std::string& contents) {
  AtomicFileWriter writer(path);
  writer.append(contents);
  writer.commit();
}

}  // namespace deepbin
