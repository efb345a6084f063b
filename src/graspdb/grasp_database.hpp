// The grasp database API: sampling parameters, the parallel build over a catalog, the p_g
// mapping, and the versioned cache file (loadOrBuild reuses a valid file, rebuilds others).
#pragma once

#include "graspdb/grasp.hpp"
#include "graspdb/ferrari_canny.hpp"
#include "catalog/catalog.hpp"
#include "gripper/gripper.hpp"

#include <filesystem>
#include <string>

namespace deepbin {

/// Everything that shapes the database besides the catalog and the gripper (all hashed
/// into GraspDatabase::key).
struct GraspSamplingParams {
  FerrariCannyParams quality;              // mu 0.5, 8 cone facets, soft pads r = 5 mm
  int max_grasps_per_item = 100;           // stop sampling an item once this many are kept
  int max_contact_draws_per_item = 4000;   // draws of contact 1 (each: one jaw axis)
  double min_width_m = 0.002;              // thinner contact pairs are not graspable
  double duplicate_distance_m = 0.004;     // grasps closer than this (graspDistance) are one
  double duplicate_axis_weight_m_per_rad = 0.01;  // axis-angle weight in graspDistance
  double min_ferrari_canny = 0.001;        // grasps with a lower FC are pruned
  std::uint64_t seed = 1;                  // item i draws from mt19937_64(mix(seed, i))

  /// Throws std::invalid_argument naming the field and value when out of range.
  void validate() const;
};

/// p_g = 0.9 * min(FC, FC90) / FC90 (seed §3.3.1); 0 when fc90 <= 0.
double graspSuccessProbability(double ferrari_canny, double fc90);

/// The 90th percentile (nearest rank: the ceil(0.9 n)-th smallest) of `values`; 0 if empty.
double percentile90(std::vector<double> values);

/// The seed of item `item_index`'s generator: splitmix64 of (seed, index).
std::uint64_t itemSeed(std::uint64_t seed, std::size_t item_index);

/// Hash of catalog.hash(), every gripper dimension, every sampling parameter and the file
/// format version: the cache key.
std::uint64_t graspDatabaseKey(const Catalog& catalog, const ParallelJawGripper& gripper,
                               const GraspSamplingParams& params);

/// Samples every item (std::thread workers over items, `threads` <= 0: hardware
/// concurrency), computes FC90 over all kept grasps, sets p_grasp and sorts each item's
/// grasps by decreasing p_grasp (ties: decreasing FC, then draw order). The result does not
/// depend on `threads`. Throws std::invalid_argument for bad params or gripper.
GraspDatabase buildGraspDatabase(const Catalog& catalog, const ParallelJawGripper& gripper,
                                 const GraspSamplingParams& params, int threads = 0);

/// The cache file: a files/container_file.hpp container of kind "DEEPBNGD", file version 2,
/// whose payload holds the key, item and grasp counts, FC90 and the doubles per grasp, then per
/// item its grasp count, its grasps (21 little-endian doubles each), its candidate count and
/// candidate FC values. Files of the first layout (file version 1: the same fields in a 64-byte
/// header of its own) still load. This version is what the grasps mean and is hashed into the
/// key: bump it when the sampling / metric code changes its results, so that old cache files
/// are rebuilt.
inline constexpr std::uint32_t kGraspDatabaseFormatVersion = 1;

/// Writes `database` to `path` atomically (files/atomic_file.hpp); creates the parent folder.
/// Throws std::runtime_error (FileError) naming the path on I/O failure.
void saveGraspDatabase(const GraspDatabase& database, const std::filesystem::path& path);

/// Reads a cache file. Returns false with `why` set (missing, truncated, bad magic, other
/// version, other key, checksum mismatch, inconsistent counts, non-finite values) instead
/// of throwing; `expected_key` and `expected_items` must match the file's.
bool tryLoadGraspDatabase(const std::filesystem::path& path, std::uint64_t expected_key,
                          std::size_t expected_items, GraspDatabase& database, std::string& why);

/// How loadOrBuildGraspDatabase obtained its result.
struct GraspDatabaseOrigin {
  bool rebuilt = false;   // false: the cache file was valid and reused
  std::string reason;     // why it was rebuilt ("" when reused)
};

/// Reuses the cache at `path` when valid for (catalog, gripper, params); otherwise builds
/// (logging why) and writes it atomically. A failed write is logged, not thrown.
GraspDatabase loadOrBuildGraspDatabase(const std::filesystem::path& path, const Catalog& catalog,
                                       const ParallelJawGripper& gripper, const GraspSamplingParams& params,
                                       int threads = 0, GraspDatabaseOrigin* origin = nullptr);

}  // namespace deepbin
