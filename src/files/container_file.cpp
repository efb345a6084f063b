// The binary container (see container_file.hpp): header, validation, the first format's reader.
#include "files/container_file.hpp"

#include "common/hashing.hpp"
#include "files/atomic_file.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>

namespace deepbin {
namespace {

void putU32(std::string& out, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>(value >> (8 * i)));
}
void putU64(std::string& out, std::uint64_t value) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>(value >> (8 * i)));
}
std::uint64_t getLittleEndian(const std::string& in, std::size_t at, int bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value |= static_cast<std::uint64_t>(static_cast<unsigned char>(in[at + i])) << (8 * i);
  return value;
}

std::uint64_t checksumOf(const char* data, std::size_t size) {
  Fnv1a64 h;
  h.bytes(data, size);
  return h.value();
}

// A printable kind: up to its first NUL.
std::string kindName(const char kind[8]) { return std::string(kind, strnlen(kind, 8)); }

void checkVersion(const std::string& what, std::uint32_t file_version, std::uint32_t oldest_version,
                  std::uint32_t version) {
  if (file_version >= oldest_version && file_version <= version) return;
  if (oldest_version == version) {
    throw FileError(fmt::format("'{}': version {}, this program reads version {}", what, file_version, version));
  }
  throw FileError(fmt::format("'{}': version {}, this program reads versions {} to {}", what, file_version,
                              oldest_version, version));
}

// The learner's first container: kind as magic (8), version (uint32), payload size (uint64),
// payload, FNV-1a/64 of the payload (uint64), native (little-endian) byte order.
ContainerContents parseFirstContainer(const std::string& data, const std::string& what, std::uint32_t oldest_version,
                                      std::uint32_t version) {
  const std::size_t header = 8 + 4 + 8;
  const std::uint32_t file_version = static_cast<std::uint32_t>(getLittleEndian(data, 8, 4));
  const std::uint64_t payload_size = getLittleEndian(data, 12, 8);
  checkVersion(what, file_version, oldest_version, version);
  if (payload_size > data.size() || data.size() != header + payload_size + 8) {
    throw FileError(fmt::format("'{}': truncated or padded ({} bytes, header says {})", what, data.size(),
                                header + payload_size + 8));
  }
  ContainerContents contents{file_version, data.substr(header, payload_size)};
  if (getLittleEndian(data, header + payload_size, 8) != checksumOf(contents.payload.data(), contents.payload.size())) {
    throw FileError(fmt::format("'{}': checksum mismatch (file corrupted)", what));
  }
  return contents;
}

}  // namespace

std::string containerBytes(const char kind[8], std::uint32_t version, const std::string& payload) {
  std::string out(kContainerMagic, sizeof(kContainerMagic));
  putU32(out, version);
  putU32(out, static_cast<std::uint32_t>(kContainerHeaderBytes));
  out.append(kind, 8);
  putU64(out, payload.size());
  Fnv1a64 h;
  h.bytes(out.data(), out.size());
  h.bytes(payload.data(), payload.size());
  putU64(out, h.value());
  out += payload;
  return out;
}

bool isContainer(const std::string& bytes) {
  return bytes.size() >= sizeof(kContainerMagic) && bytes.compare(0, 8, std::string(kContainerMagic, 8)) == 0;
}

ContainerContents parseContainer(const std::string& data, const std::string& what, const char kind[8],
                                 std::uint32_t oldest_version, std::uint32_t version) {
  if (data.size() >= 20 && data.compare(0, 8, std::string(kind, 8)) == 0) {
    return parseFirstContainer(data, what, oldest_version, version);
  }
  if (data.size() < kContainerHeaderBytes) {
    throw FileError(fmt::format("'{}': truncated header ({} bytes, the header needs {})", what, data.size(),
                                kContainerHeaderBytes));
  }
  if (!isContainer(data)) throw FileError(fmt::format("'{}': bad magic (not a {} file)", what, kindName(kind)));
  const std::uint32_t file_version = static_cast<std::uint32_t>(getLittleEndian(data, 8, 4));
  const std::uint64_t header_bytes = getLittleEndian(data, 12, 4);
  if (header_bytes != kContainerHeaderBytes) {
    throw FileError(fmt::format("'{}': header of {} bytes, expected {} (corrupt)", what, header_bytes,
                                kContainerHeaderBytes));
  }
  if (data.compare(16, 8, std::string(kind, 8)) != 0) {
    throw FileError(fmt::format("'{}': a '{}' file, expected '{}'", what, kindName(data.data() + 16), kindName(kind)));
  }
  checkVersion(what, file_version, oldest_version, version);
  const std::uint64_t payload_size = getLittleEndian(data, 24, 8);
  if (payload_size != data.size() - kContainerHeaderBytes) {
    throw FileError(fmt::format("'{}': {} (payload of {} bytes, header says {})", what,
                                payload_size > data.size() - kContainerHeaderBytes ? "truncated" : "trailing data",
                                data.size() - kContainerHeaderBytes, payload_size));
  }
  ContainerContents contents{file_version, data.substr(kContainerHeaderBytes)};
  const std::uint64_t stored = getLittleEndian(data, 32, 8);
  Fnv1a64 h;
  h.bytes(data.data(), 32);
  h.bytes(contents.payload.data(), contents.payload.size());
  const std::uint64_t computed = h.value();
  if (stored != computed) {
    throw FileError(fmt::format("'{}': checksum mismatch (stored {:#x}, computed {:#x}: file corrupted)", what, stored,
                                computed));
  }
  return contents;
}

void writeContainerFile(const std::filesystem::path& path, const char kind[8], std::uint32_t version,
                        const std::string& payload) {
  writeFileAtomically(path, containerBytes(kind, version, payload));
}

std::string readContainerFile(const std::filesystem::path& path, const char kind[8], std::uint32_t version) {
  std::uint32_t file_version = 0;
  return readContainerFile(path, kind, version, version, &file_version);
}

std::string readContainerFile(const std::filesystem::path& path, const char kind[8], std::uint32_t oldest_version,
                              std::uint32_t version, std::uint32_t* file_version) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(fmt::format("'{}': cannot open ({})", path.string(), std::strerror(errno)));
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ContainerContents contents = parseContainer(data, path.string(), kind, oldest_version, version);
  *file_version = contents.version;
  return std::move(contents.payload);
}

}  // namespace deepbin
