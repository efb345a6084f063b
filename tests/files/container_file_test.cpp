// Tests of the binary container: round trips, a truncated, bit-flipped, other-kind or
// other-version file refused with a message naming the file, and files of the learner's first
// container format still read.
#include "files/container_file.hpp"

#include "common/hashing.hpp"
#include "files/atomic_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <unistd.h>

namespace deepbin {
namespace {

namespace fs = std::filesystem;

constexpr char kKind[8] = {'T', 'E', 'S', 'T', 'K', 'I', 'N', 'D'};

fs::path scratch(const std::string& name) {
  return fs::temp_directory_path() / ("deepbin_container_" + std::to_string(::getpid()) + "_" + name);
}

std::string bytesOf(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A damaged file as a crash or a disk might leave it (written plainly, not atomically).
void writeRaw(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

std::string refusal(const fs::path& path, std::uint32_t oldest = 1, std::uint32_t newest = 3) {
  std::uint32_t version = 0;
  try {
    readContainerFile(path, kKind, oldest, newest, &version);
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    return e.what();
  }
  return "";
}

TEST(ContainerFile, RoundTripsAnyPayloadWithItsVersion) {
  const fs::path path = scratch("round_trip.bin");
  for (const std::string payload : {std::string(), std::string("x"), std::string("\0\1\2\xff", 4),
                                    std::string(70000, '\x5a')}) {
    writeContainerFile(path, kKind, 2, payload);
    std::uint32_t version = 0;
    EXPECT_EQ(readContainerFile(path, kKind, 1, 3, &version), payload);
    EXPECT_EQ(version, 2u);
    const std::string bytes = bytesOf(path);
    ASSERT_EQ(bytes.size(), kContainerHeaderBytes + payload.size());
    EXPECT_EQ(bytes.compare(0, 8, "DEEPBINC"), 0);
    EXPECT_EQ(bytes.compare(16, 8, std::string(kKind, 8)), 0);
  }
  fs::remove(path);
}

TEST(ContainerFile, TruncatedOrFlippedFilesAreRefusedNamingTheFile) {
  const fs::path path = scratch("damaged.bin"), bad = scratch("damaged_bad.bin");
  writeContainerFile(path, kKind, 3, "a payload of some length");
  const std::string good = bytesOf(path);
  for (std::size_t length = 0; length < good.size(); ++length) {
    writeRaw(bad, good.substr(0, length));
    EXPECT_FALSE(refusal(bad).empty()) << "length " << length;
  }
  EXPECT_NE(refusal(bad).find("truncated"), std::string::npos) << refusal(bad);
  for (std::size_t at = 0; at < good.size(); ++at) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string flipped = good;
      flipped[at] = static_cast<char>(flipped[at] ^ (1 << bit));
      writeRaw(bad, flipped);
      EXPECT_FALSE(refusal(bad).empty()) << "flip at byte " << at << " bit " << bit;
    }
  }
  std::string payload_flip = good;
  payload_flip[good.size() - 3] ^= 0x04;
  writeRaw(bad, payload_flip);
  EXPECT_NE(refusal(bad).find("checksum"), std::string::npos) << refusal(bad);
  EXPECT_NE(refusal(scratch("missing.bin")).find("cannot open"), std::string::npos);
  EXPECT_EQ(bytesOf(path), good);
  fs::remove(path);
  fs::remove(bad);
}

TEST(ContainerFile, AnotherKindOrVersionIsRefusedSayingWhich) {
  const fs::path path = scratch("kind.bin");
  const char other[8] = {'O', 'T', 'H', 'E', 'R', '\0', '\0', '\0'};
  writeContainerFile(path, other, 1, "p");
  EXPECT_NE(refusal(path).find("'OTHER' file, expected 'TESTKIND'"), std::string::npos) << refusal(path);
  writeContainerFile(path, kKind, 4, "p");
  EXPECT_NE(refusal(path).find("version 4, this program reads versions 1 to 3"), std::string::npos) << refusal(path);
  EXPECT_NE(refusal(path, 2, 2).find("version 4, this program reads version 2"), std::string::npos) << refusal(path, 2, 2);
  fs::remove(path);
}

// The learner's first container: the kind as magic, version, payload size, payload, checksum.
std::string firstContainer(std::uint32_t version, const std::string& payload) {
  std::string out(kKind, 8);
  out.append(reinterpret_cast<const char*>(&version), 4);
  const std::uint64_t size = payload.size();
  out.append(reinterpret_cast<const char*>(&size), 8);
  out += payload;
  Fnv1a64 h;
  h.bytes(payload.data(), payload.size());
  const std::uint64_t checksum = h.value();  // (of the payload only)
  out.append(reinterpret_cast<const char*>(&checksum), 8);
  return out;
}

TEST(ContainerFile, FilesOfTheFirstContainerFormatStillLoad) {
  const fs::path path = scratch("first.bin");
  writeFileAtomically(path, firstContainer(2, "old payload"));
  std::uint32_t version = 0;
  EXPECT_EQ(readContainerFile(path, kKind, 1, 3, &version), "old payload");
  EXPECT_EQ(version, 2u);
  std::string flipped = firstContainer(2, "old payload");
  flipped[25] ^= 0x01;
  writeFileAtomically(path, flipped);
  EXPECT_NE(refusal(path).find("checksum"), std::string::npos) << refusal(path);
  writeFileAtomically(path, firstContainer(2, "old payload").substr(0, 30));
  EXPECT_NE(refusal(path).find("truncated"), std::string::npos) << refusal(path);
  writeFileAtomically(path, firstContainer(9, "old payload"));
  EXPECT_NE(refusal(path).find("version 9"), std::string::npos) << refusal(path);
  fs::remove(path);
}

}  // namespace
}  // namespace deepbin
