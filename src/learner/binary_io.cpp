// Checksummed container files written durably (POSIX fsync + rename).
#include "learner/binary_io.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <fstream>
#include <iterator>

#include <fcntl.h>
#include <unistd.h>

namespace deepbin {

std::uint64_t fnv1a64(const char* data, std::size_t size) {
  std::uint64_t h = 14695981039346656037ull;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

namespace {
[[noreturn]] void throwErrno(const std::string& what, const std::filesystem::path& path) {
  throw std::runtime_error(fmt::format("{} '{}': {}", what, path.string(), std::strerror(errno)));
}
}  // namespace

void writeFileDurably(const std::filesystem::path& path, const std::string& contents) {
  const std::filesystem::path tmp = path.string() + fmt::format(".tmp.{}", ::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throwErrno("cannot create", tmp);
  std::size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      ::unlink(tmp.c_str());
      throwErrno("cannot write", tmp);
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throwErrno("cannot fsync", tmp);
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    throwErrno(fmt::format("cannot rename '{}' to", tmp.string()), path);
  }
  std::filesystem::path folder = path.parent_path();
  if (folder.empty()) folder = ".";
  const int dir_fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {  // the rename is done; failing to sync the folder only weakens durability
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

void writeContainerFile(const std::filesystem::path& path, const char magic[8], std::uint32_t version,
                        const std::string& payload) {
  BlobWriter w;
  std::string out(magic, 8);
  w.put<std::uint32_t>(version);
  w.put<std::uint64_t>(payload.size());
  out += w.blob();
  out += payload;
  const std::uint64_t checksum = fnv1a64(payload.data(), payload.size());
  out.append(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
  writeFileDurably(path, out);
}

std::string readContainerFile(const std::filesystem::path& path, const char magic[8], std::uint32_t version) {
  std::uint32_t file_version = 0;
  return readContainerFile(path, magic, version, version, &file_version);
}

std::string readContainerFile(const std::filesystem::path& path, const char magic[8], std::uint32_t oldest_version,
                              std::uint32_t version, std::uint32_t* file_version_out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("'{}': cannot open ({})", path.string(), std::strerror(errno)));
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t header = 8 + sizeof(std::uint32_t) + sizeof(std::uint64_t);
  if (data.size() < header) {
    throw std::runtime_error(fmt::format("'{}': truncated ({} bytes, header needs {})", path.string(), data.size(), header));
  }
  if (data.compare(0, 8, std::string(magic, 8)) != 0) {
    throw std::runtime_error(fmt::format("'{}': bad magic (not a {} file)", path.string(), std::string(magic, 7)));
  }
  std::uint32_t file_version;
  std::uint64_t payload_size;
  std::memcpy(&file_version, data.data() + 8, sizeof(file_version));
  std::memcpy(&payload_size, data.data() + 12, sizeof(payload_size));
  if (file_version < oldest_version || file_version > version) {
    if (oldest_version == version) {
      throw std::runtime_error(
          fmt::format("'{}': version {}, this program reads version {}", path.string(), file_version, version));
    }
    throw std::runtime_error(fmt::format("'{}': version {}, this program reads versions {} to {}", path.string(),
                                         file_version, oldest_version, version));
  }
  if (data.size() != header + payload_size + sizeof(std::uint64_t)) {
    throw std::runtime_error(fmt::format("'{}': truncated or padded ({} bytes, header says {})", path.string(), data.size(),
                                         header + payload_size + sizeof(std::uint64_t)));
  }
  std::string payload = data.substr(header, payload_size);
  std::uint64_t stored;
  std::memcpy(&stored, data.data() + header + payload_size, sizeof(stored));
  if (stored != fnv1a64(payload.data(), payload.size())) {
    throw std::runtime_error(fmt::format("'{}': checksum mismatch (file corrupted)", path.string()));
  }
  *file_version_out = file_version;
  return payload;
}

}  // namespace deepbin
