// The one binary container of deepbin's files (checkpoints, replay files, the grasp database
// cache): a 40-byte little-endian header, then the payload.
//   offset  0  8 bytes  magic "DEEPBINC"
//           8  uint32   version of the payload's layout (per kind)
//          12  uint32   header size (40)
//          16  8 bytes  kind: what the payload is (e.g. "DBDQNCK\0")
//          24  uint64   payload size [bytes]
//          32  uint64   FNV-1a/64 of bytes 0..31, then of the payload
//          40  payload
// Files of the learner's first container (the kind as magic, version, size, payload, checksum
// after it) are still read. Written with writeFileAtomically.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace deepbin {

inline constexpr char kContainerMagic[8] = {'D', 'E', 'E', 'P', 'B', 'I', 'N', 'C'};
inline constexpr std::size_t kContainerHeaderBytes = 40;

/// The container's bytes for a payload of `kind` (8 bytes) at `version`.
std::string containerBytes(const char kind[8], std::uint32_t version, const std::string& payload);
/// True when `bytes` start with the container's magic.
bool isContainer(const std::string& bytes);

struct ContainerContents {
  std::uint32_t version = 0;
  std::string payload;
};
/// Validates `bytes` (read from `what`, the file's name) as a container of `kind` with a version in
/// [oldest_version, version]; throws FileError naming `what` and the problem (truncated, bad
/// magic, another kind, another version, size, checksum).
ContainerContents parseContainer(const std::string& bytes, const std::string& what, const char kind[8],
                                 std::uint32_t oldest_version, std::uint32_t version);

/// writeFileAtomically(path, containerBytes(kind, version, payload)).
void writeContainerFile(const std::filesystem::path& path, const char kind[8], std::uint32_t version,
                        const std::string& payload);
/// Reads and validates the file; returns the payload. Throws FileError whose message names the
/// file and the problem (cannot open, truncated, bad magic, other version, checksum mismatch).
std::string readContainerFile(const std::filesystem::path& path, const char kind[8], std::uint32_t version);
/// The same for a reader of versions [oldest_version, version]; the file's version goes to
/// `*file_version`.
std::string readContainerFile(const std::filesystem::path& path, const char kind[8], std::uint32_t oldest_version,
                              std::uint32_t version, std::uint32_t* file_version);

}  // namespace deepbin
