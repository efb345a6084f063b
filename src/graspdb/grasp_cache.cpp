// The grasp database cache file: a files/container_file.hpp container (kind "DEEPBNGD",
// version 2) whose little-endian payload starts with the key, the counts, FC90 and the doubles
// per grasp, then the items; validated field by field on load, written atomically. Files of
// the first format (version 1: the same fields in a 64-byte header of its own) still load.
#include "graspdb/grasp_database.hpp"

#include "common/hashing.hpp"
#include "files/atomic_file.hpp"
#include "files/container_file.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace deepbin {
namespace {

// The container's kind, and the first format's magic.
constexpr char kMagic[8] = {'D', 'E', 'E', 'P', 'B', 'N', 'G', 'D'};
// The file layout's version (the container's); kGraspDatabaseFormatVersion, in the key, is
// what the grasps mean and stays 1.
constexpr std::uint32_t kCacheFileVersion = 2;
// The payload's leading fields: key, item count, grasp count, FC90, doubles per grasp.
constexpr std::size_t kPayloadHeaderBytes = 40;
// The first format: its own 64-byte header, the checksum at byte 56.
constexpr std::size_t kHeaderBytes = 64;
constexpr std::size_t kChecksumOffset = 56;
constexpr std::size_t kDoublesPerGrasp = 21;
constexpr std::uint64_t kMaxFileBytes = 1ULL << 30;  // refuse to read anything larger

void putU64(std::string& out, std::uint64_t value) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>(value >> (8 * i)));
}
void putF64(std::string& out, double value) {
  std::uint64_t bits;
  std::memcpy(&bits, &value, sizeof(bits));
  putU64(out, bits);
}
void putVector(std::string& out, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) putF64(out, v[i]);
}

std::uint64_t getU64(const std::string& in, std::size_t at) {
  std::uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value |= static_cast<std::uint64_t>(static_cast<unsigned char>(in[at + i])) << (8 * i);
  return value;
}
std::uint32_t getU32(const std::string& in, std::size_t at) {
  std::uint32_t value = 0;
  for (int i = 0; i < 4; ++i) value |= static_cast<std::uint32_t>(static_cast<unsigned char>(in[at + i])) << (8 * i);
  return value;
}
double getF64(const std::string& in, std::size_t at) {
  const std::uint64_t bits = getU64(in, at);
  double value;
  std::memcpy(&value, &bits, sizeof(value));
  return value;
}

/// The first format's checksum: FNV-1a/64 of the whole file except the 8 checksum bytes.
std::uint64_t fileChecksum(const std::string& bytes) {
  Fnv1a64 h;
  h.bytes(bytes.data(), kChecksumOffset);
  h.bytes(bytes.data() + kHeaderBytes, bytes.size() - kHeaderBytes);
  return h.value();
}

std::string hex(std::uint64_t value) {
  std::ostringstream out;
  out << "0x" << std::hex << value;
  return out.str();
}

}  // namespace

void saveGraspDatabase(const GraspDatabase& database, const std::filesystem::path& path) {
  std::string items;
  std::uint64_t grasp_count = 0;
  for (const ItemGrasps& item : database.items) {
    putU64(items, item.grasps.size());
    for (const Grasp& g : item.grasps) {
      putVector(items, g.center_m);
      putVector(items, g.axis);
      putF64(items, g.width_m);
      putVector(items, g.contact1_m);
      putVector(items, g.contact2_m);
      putVector(items, g.normal1);
      putVector(items, g.normal2);
      putF64(items, g.ferrari_canny);
      putF64(items, g.p_grasp);
      ++grasp_count;
    }
    putU64(items, item.candidate_ferrari_canny.size());
    for (const double fc : item.candidate_ferrari_canny) putF64(items, fc);
  }
  std::string payload;
  putU64(payload, database.key);
  putU64(payload, database.items.size());
  putU64(payload, grasp_count);
  putF64(payload, database.fc90);
  putU64(payload, kDoublesPerGrasp);
  payload += items;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  writeContainerFile(path, kMagic, kCacheFileVersion, payload);
}

namespace {

// Stage 1 of a load: the whole file in memory.
bool readCacheFile(const std::filesystem::path& path, std::string& bytes, std::string& why) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    why = "no cache file at " + path.string();
    return false;
  }
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (error || size > kMaxFileBytes) {
    why = path.string() + ": unreadable or larger than 1 GiB";
    return false;
  }
  bytes.assign(static_cast<std::size_t>(size), '\0');
  std::ifstream in(path, std::ios::binary);
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!in) {
    why = path.string() + ": read failed";
    return false;
  }
  return true;
}

// What the header says about the payload.
struct CacheHeader {
  std::uint64_t key = 0, item_count = 0, grasp_count = 0;
  double fc90 = 0.0;
  std::size_t items_at = 0;  // where the items start in the bytes read
};

// Key, item count, grasp count and FC90, in this order from `at` (both layouts).
void readHeaderFields(const std::string& bytes, std::size_t at, CacheHeader& header) {
  header.key = getU64(bytes, at);
  header.item_count = getU64(bytes, at + 8);
  header.grasp_count = getU64(bytes, at + 16);
  header.fc90 = getF64(bytes, at + 24);
}

// Stage 2, the first format (version 1): magic, version, sizes and checksum of its header.
bool readFirstFormatHeader(const std::filesystem::path& path, const std::string& bytes, CacheHeader& header,
                           std::string& why) {
  if (bytes.size() < kHeaderBytes) {
    why = path.string() + ": truncated header (" + std::to_string(bytes.size()) + " bytes)";
    return false;
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    why = path.string() + ": not a grasp database (bad magic)";
    return false;
  }
  const std::uint32_t version = getU32(bytes, 8);
  if (version != kGraspDatabaseFormatVersion || getU32(bytes, 12) != kDoublesPerGrasp) {
    why = path.string() + ": format version " + std::to_string(version) + ", expected " +
          std::to_string(kCacheFileVersion) + " (or " + std::to_string(kGraspDatabaseFormatVersion) + ")";
    return false;
  }
  const std::uint64_t payload_size = getU64(bytes, 48);
  if (payload_size != bytes.size() - kHeaderBytes) {
    why = path.string() + ": payload of " + std::to_string(bytes.size() - kHeaderBytes) + " bytes, header says " +
          std::to_string(payload_size) + " (truncated or trailing data)";
    return false;
  }
  const std::uint64_t stored_checksum = getU64(bytes, kChecksumOffset);
  const std::uint64_t checksum = fileChecksum(bytes);
  if (stored_checksum != checksum) {
    why = path.string() + ": checksum " + hex(checksum) + " does not match the stored " + hex(stored_checksum) +
          " (corrupt)";
    return false;
  }
  readHeaderFields(bytes, 16, header);
  header.items_at = kHeaderBytes;
  return true;
}

// Stage 2, the container (version 2): `bytes` becomes its payload, whose leading fields are
// the header's.
bool readContainerHeader(const std::filesystem::path& path, std::string& bytes, CacheHeader& header,
                         std::string& why) {
  try {
    bytes = parseContainer(bytes, path.string(), kMagic, kCacheFileVersion, kCacheFileVersion).payload;
  } catch (const FileError& error) {
    why = error.what();
    return false;
  }
  if (bytes.size() < kPayloadHeaderBytes) {
    why = path.string() + ": payload of " + std::to_string(bytes.size()) + " bytes, shorter than its header";
    return false;
  }
  if (getU64(bytes, 32) != kDoublesPerGrasp) {
    why = path.string() + ": " + std::to_string(getU64(bytes, 32)) + " doubles per grasp, expected " +
          std::to_string(kDoublesPerGrasp);
    return false;
  }
  readHeaderFields(bytes, 0, header);
  header.items_at = kPayloadHeaderBytes;
  return true;
}

// Stage 3: the header against what the caller expects (key, catalog size, FC90).
bool checkCacheHeader(const std::filesystem::path& path, const CacheHeader& header, std::uint64_t expected_key,
                      std::size_t expected_items, std::string& why) {
  if (header.key != expected_key) {
    why = path.string() + ": stale (key " + hex(header.key) + ", the catalog, gripper and parameters give " +
          hex(expected_key) + ")";
    return false;
  }
  if (header.item_count != expected_items) {
    why = path.string() + ": " + std::to_string(header.item_count) + " items, the catalog has " +
          std::to_string(expected_items);
    return false;
  }
  if (!std::isfinite(header.fc90) || header.fc90 < 0.0) {
    why = path.string() + ": FC90 is not a finite non-negative number";
    return false;
  }
  return true;
}

// Reads one grasp at `at` (kDoublesPerGrasp doubles, known to be there); false if a value is
// not finite.
bool readGrasp(const std::string& bytes, std::size_t& at, Grasp& g) {
  auto vector = [&](std::size_t& offset) {
    Eigen::Vector3d v(getF64(bytes, offset), getF64(bytes, offset + 8), getF64(bytes, offset + 16));
    offset += 24;
    return v;
  };
  g.center_m = vector(at);
  g.axis = vector(at);
  g.width_m = getF64(bytes, at); at += 8;
  g.contact1_m = vector(at);
  g.contact2_m = vector(at);
  g.normal1 = vector(at);
  g.normal2 = vector(at);
  g.ferrari_canny = getF64(bytes, at); at += 8;
  g.p_grasp = getF64(bytes, at); at += 8;
  return g.center_m.allFinite() && g.axis.allFinite() && std::isfinite(g.width_m) && g.contact1_m.allFinite() &&
         g.contact2_m.allFinite() && g.normal1.allFinite() && g.normal2.allFinite() &&
         std::isfinite(g.ferrari_canny) && std::isfinite(g.p_grasp);
}

// Stage 4: one item's grasps and candidate FC values at `at`; `why` names the item.
bool readItem(const std::filesystem::path& path, const std::string& bytes, std::uint64_t i, std::size_t& at,
              ItemGrasps& item, std::string& why) {
  if (bytes.size() - at < 8) {
    why = path.string() + ": payload ends before item " + std::to_string(i);
    return false;
  }
  const std::uint64_t count = getU64(bytes, at);
  at += 8;
  if (count > (bytes.size() - at) / (kDoublesPerGrasp * 8)) {
    why = path.string() + ": item " + std::to_string(i) + " claims " + std::to_string(count) +
          " grasps, more than the payload holds";
    return false;
  }
  item.grasps.resize(static_cast<std::size_t>(count));
  for (Grasp& g : item.grasps) {
    if (!readGrasp(bytes, at, g)) {
      why = path.string() + ": non-finite value in a grasp of item " + std::to_string(i);
      return false;
    }
  }
  if (bytes.size() - at < 8) {
    why = path.string() + ": payload ends inside item " + std::to_string(i);
    return false;
  }
  const std::uint64_t candidates = getU64(bytes, at);
  at += 8;
  if (candidates > (bytes.size() - at) / 8) {
    why = path.string() + ": item " + std::to_string(i) + " claims " + std::to_string(candidates) +
          " candidate values, more than the payload holds";
    return false;
  }
  item.candidate_ferrari_canny.resize(static_cast<std::size_t>(candidates));
  for (double& fc : item.candidate_ferrari_canny) {
    fc = getF64(bytes, at);
    at += 8;
    if (!std::isfinite(fc)) {
      why = path.string() + ": non-finite candidate FC in item " + std::to_string(i);
      return false;
    }
  }
  return true;
}

}  // namespace

// Pipeline: read the file -> header (the container's, or the first format's: magic, version,
// sizes, checksum) -> header against the expected key and catalog -> items -> every byte and
// grasp accounted for.
bool tryLoadGraspDatabase(const std::filesystem::path& path, std::uint64_t expected_key,
                          std::size_t expected_items, GraspDatabase& database, std::string& why) {
  std::string bytes;
  CacheHeader header;
  if (!readCacheFile(path, bytes, why)) return false;
  const bool header_read = isContainer(bytes) ? readContainerHeader(path, bytes, header, why)
                                              : readFirstFormatHeader(path, bytes, header, why);
  if (!header_read || !checkCacheHeader(path, header, expected_key, expected_items, why)) return false;
  GraspDatabase loaded;
  loaded.key = header.key;
  loaded.fc90 = header.fc90;
  loaded.items.resize(static_cast<std::size_t>(header.item_count));
  std::size_t at = header.items_at;
  std::uint64_t grasps_read = 0;
  for (std::uint64_t i = 0; i < header.item_count; ++i) {
    if (!readItem(path, bytes, i, at, loaded.items[i], why)) return false;
    grasps_read += loaded.items[i].grasps.size();
  }
  if (at != bytes.size() || grasps_read != header.grasp_count) {
    why = path.string() + ": " + std::to_string(grasps_read) + " grasps read, header says " +
          std::to_string(header.grasp_count);
    return false;
  }
  database = std::move(loaded);
  why.clear();
  return true;
}

GraspDatabase loadOrBuildGraspDatabase(const std::filesystem::path& path, const Catalog& catalog,
                                       const ParallelJawGripper& gripper, const GraspSamplingParams& params,
                                       int threads, GraspDatabaseOrigin* origin) {
  params.validate();
  const std::uint64_t key = graspDatabaseKey(catalog, gripper, params);
  GraspDatabase database;
  std::string why;
  if (tryLoadGraspDatabase(path, key, catalog.items.size(), database, why)) {
    spdlog::info("grasp database: reusing {} ({} items)", path.string(), database.items.size());
    if (origin) *origin = {false, ""};
    return database;
  }
  spdlog::info("grasp database: building, because {}", why);
  database = buildGraspDatabase(catalog, gripper, params, threads);
  try {
    saveGraspDatabase(database, path);
  } catch (const std::exception& error) {
    spdlog::warn("grasp database: built but not cached: {}", error.what());
  }
  if (origin) *origin = {true, why};
  return database;
}

}  // namespace deepbin
