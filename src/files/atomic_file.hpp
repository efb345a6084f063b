// Writing a file so that it is either the old or the whole new file, never half of one: the
// bytes go to `<path>.tmp-<pid>` in the same folder, are flushed and fsynced, and the
// temporary is renamed over `path` (then the folder is fsynced). A failure throws FileError
// naming the path and the system's reason, removes the temporary and leaves `path` as it was.
// One writer of a path per process at a time (a second one would share its temporary).
#pragma once

#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace deepbin {

/// A file could not be written or read; the message names the file and the cause.
class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Writes `contents` to `path` atomically (see the file comment). The folder must exist.
void writeFileAtomically(const std::filesystem::path& path, const std::string& contents);

/// The same, streamed: append() as often as needed, then commit(). Destroyed without commit()
/// (or after a failure), the temporary is removed and `path` is untouched.
class AtomicFileWriter {
 public:
  /// Creates the temporary; throws FileError naming it when that fails.
  explicit AtomicFileWriter(std::filesystem::path path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  /// Throws FileError naming the temporary when a write fails (the writer is then spent).
  void append(const char* data, std::size_t size);
  void append(const std::string& bytes) { append(bytes.data(), bytes.size()); }
  /// fsync, close, rename over path(), fsync the folder; throws FileError on failure.
  void commit();

  const std::filesystem::path& path() const { return path_; }
  const std::filesystem::path& temporaryPath() const { return tmp_; }

 private:
  void abandon();
  std::filesystem::path path_, tmp_;
  int fd_ = -1;
};

}  // namespace deepbin
