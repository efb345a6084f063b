// The grasp database: the p_g mapping, FC90, order and thread-independence of the build,
// and the cache file (reused when valid; rebuilt when stale, truncated, corrupt, missing).
#include "graspdb/grasp_database.hpp"
#include "graspdb/grasp_statistics.hpp"
#include "catalog/primitive_parts.hpp"
#include "common/hashing.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace deepbin {
namespace {

Catalog smallCatalog(double box_depth_m = 0.03) {
  Catalog catalog;
  catalog.items.push_back(assembleItem("box", "test", {makeBoxPart({0.04, box_depth_m, 0.06})}, 300.0, {1, 0, 0}));
  catalog.items.push_back(assembleItem("can", "test", {makeCylinderPart(0.018, 0.07)}, 900.0, {0, 1, 0}));
  catalog.items.push_back(assembleItem(
      "mallet", "test",
      {makeCylinderPart(0.008, 0.10), makeBoxPart({0.03, 0.03, 0.05}, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.06)))},
      600.0, {0, 0, 1}));
  catalog.items.push_back(assembleItem("wide", "test", {makeBoxPart({0.08, 0.08, 0.08})}, 300.0, {1, 1, 0}));
  return catalog;
}

GraspSamplingParams fastParams() {
  GraspSamplingParams params;
  params.max_grasps_per_item = 25;
  params.max_contact_draws_per_item = 800;
  return params;
}

std::filesystem::path scratchFile(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(DEEPBIN_BUILD_DIR) / "test_scratch" / "graspdb";
  std::filesystem::create_directories(dir);
  const std::filesystem::path path = dir / name;
  std::filesystem::remove(path);
  return path;
}

std::string readBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
void writeBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

void expectSameDatabase(const GraspDatabase& a, const GraspDatabase& b) {
  EXPECT_EQ(a.key, b.key);
  EXPECT_EQ(a.fc90, b.fc90);
  ASSERT_EQ(a.items.size(), b.items.size());
  for (std::size_t i = 0; i < a.items.size(); ++i) {
    ASSERT_EQ(a.items[i].grasps.size(), b.items[i].grasps.size()) << "item " << i;
    EXPECT_EQ(a.items[i].candidate_ferrari_canny, b.items[i].candidate_ferrari_canny);
    for (std::size_t j = 0; j < a.items[i].grasps.size(); ++j) {
      const Grasp &x = a.items[i].grasps[j], &y = b.items[i].grasps[j];
      EXPECT_EQ(x.contact1_m, y.contact1_m);
      EXPECT_EQ(x.contact2_m, y.contact2_m);
      EXPECT_EQ(x.normal2, y.normal2);
      EXPECT_EQ(x.axis, y.axis);
      EXPECT_EQ(x.ferrari_canny, y.ferrari_canny);
      EXPECT_EQ(x.p_grasp, y.p_grasp);
    }
  }
}

TEST(GraspSuccessProbability, MapsFc90ToNinetyPercentAndClamps) {
  EXPECT_DOUBLE_EQ(graspSuccessProbability(0.02, 0.02), 0.9);
  EXPECT_DOUBLE_EQ(graspSuccessProbability(0.05, 0.02), 0.9);
  EXPECT_DOUBLE_EQ(graspSuccessProbability(0.01, 0.02), 0.45);
  EXPECT_DOUBLE_EQ(graspSuccessProbability(0.0, 0.02), 0.0);
  EXPECT_DOUBLE_EQ(graspSuccessProbability(0.001, 0.0108), 0.9 * 0.001 / 0.0108);  // the seed's "< 8 %"
  EXPECT_DOUBLE_EQ(graspSuccessProbability(0.01, 0.0), 0.0);
}

TEST(Percentile90, IsTheNearestRank) {
  std::vector<double> values;
  for (int i = 100; i >= 1; --i) values.push_back(i);
  EXPECT_DOUBLE_EQ(percentile90(values), 90.0);
  EXPECT_DOUBLE_EQ(percentile90({3.0, 1.0, 2.0}), 3.0);
  EXPECT_DOUBLE_EQ(percentile90({}), 0.0);
}

TEST(GraspDatabase, BuildIsSortedMappedAndIndependentOfThreads) {
  const Catalog catalog = smallCatalog();
  const GraspDatabase one = buildGraspDatabase(catalog, {}, fastParams(), 1);
  const GraspDatabase two = buildGraspDatabase(catalog, {}, fastParams(), 2);
  const GraspDatabase four = buildGraspDatabase(catalog, {}, fastParams(), 4);
  expectSameDatabase(one, two);
  expectSameDatabase(one, four);

  ASSERT_EQ(one.items.size(), 4u);
  EXPECT_TRUE(one.items[3].grasps.empty());  // 8 cm cube: wider than the opening
  std::vector<double> all_fc;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& grasps = one.items[i].grasps;
    EXPECT_FALSE(grasps.empty()) << catalog.items[i].name;
    EXPECT_LE(grasps.size(), 25u);
    for (std::size_t j = 0; j < grasps.size(); ++j) {
      all_fc.push_back(grasps[j].ferrari_canny);
      EXPECT_GE(grasps[j].ferrari_canny, 0.001);
      EXPECT_DOUBLE_EQ(grasps[j].p_grasp, graspSuccessProbability(grasps[j].ferrari_canny, one.fc90));
      if (j > 0) {
        EXPECT_GE(grasps[j - 1].p_grasp, grasps[j].p_grasp);
      }
    }
  }
  EXPECT_DOUBLE_EQ(one.fc90, percentile90(all_fc));
  EXPECT_GT(one.fc90, 0.001);

  const GraspDatabaseSummary summary = summarize(one);
  EXPECT_EQ(summary.items_without_grasps, 1u);
  EXPECT_EQ(summary.grasps, all_fc.size());
  EXPECT_GE(summary.fraction_fc_above_0_001, summary.fraction_fc_above_0_002);
  const GraspHistogram histogram = graspHistogram(one, 10);
  std::size_t fc_total = 0, pg_total = 0;
  for (int b = 0; b < 10; ++b) {
    fc_total += histogram.fc_counts[b];
    pg_total += histogram.pg_counts[b];
  }
  EXPECT_EQ(fc_total, summary.candidates);
  EXPECT_EQ(pg_total, summary.grasps);
  EXPECT_GE(histogram.pg_counts[9], summary.grasps / 10);  // the top 10 % sit at p_g = 0.9
}

TEST(GraspDatabase, KeyChangesWithCatalogGripperAndParameters) {
  const Catalog catalog = smallCatalog();
  const std::uint64_t key = graspDatabaseKey(catalog, {}, fastParams());
  EXPECT_EQ(key, graspDatabaseKey(smallCatalog(), {}, fastParams()));
  EXPECT_NE(key, graspDatabaseKey(smallCatalog(0.031), {}, fastParams()));
  ParallelJawGripper narrow;
  narrow.max_opening_m = 0.04;
  EXPECT_NE(key, graspDatabaseKey(catalog, narrow, fastParams()));
  GraspSamplingParams other = fastParams();
  other.quality.cone_facets = 6;
  EXPECT_NE(key, graspDatabaseKey(catalog, {}, other));
  other = fastParams();
  other.seed = 2;
  EXPECT_NE(key, graspDatabaseKey(catalog, {}, other));
}

TEST(GraspDatabaseCache, ReusedWhenValidRebuiltWhenMissingStaleTruncatedOrCorrupt) {
  const std::filesystem::path path = scratchFile("cache_test.bin");
  const Catalog catalog = smallCatalog();
  GraspDatabaseOrigin origin;
  const GraspDatabase built = loadOrBuildGraspDatabase(path, catalog, {}, fastParams(), 2, &origin);
  EXPECT_TRUE(origin.rebuilt);
  EXPECT_NE(origin.reason.find("no cache file"), std::string::npos) << origin.reason;
  ASSERT_TRUE(std::filesystem::exists(path));

  const GraspDatabase reused = loadOrBuildGraspDatabase(path, catalog, {}, fastParams(), 2, &origin);
  EXPECT_FALSE(origin.rebuilt) << origin.reason;
  expectSameDatabase(built, reused);
  const std::string good = readBytes(path);

  // The catalog changed (one item 1 mm deeper): its hash, hence the key, differ.
  const Catalog changed = smallCatalog(0.031);
  const GraspDatabase rebuilt = loadOrBuildGraspDatabase(path, changed, {}, fastParams(), 2, &origin);
  EXPECT_TRUE(origin.rebuilt);
  EXPECT_NE(origin.reason.find("stale"), std::string::npos) << origin.reason;
  EXPECT_EQ(rebuilt.key, graspDatabaseKey(changed, {}, fastParams()));
  loadOrBuildGraspDatabase(path, changed, {}, fastParams(), 2, &origin);
  EXPECT_FALSE(origin.rebuilt) << "the rebuilt file is valid for the changed catalog";

  struct Damage {
    std::string name, bytes, expected_reason;
  };
  std::string flipped_payload = good, flipped_magic = good, other_version = good, flipped_count = good;
  flipped_payload[good.size() / 2] = static_cast<char>(flipped_payload[good.size() / 2] ^ 0x10);
  flipped_magic[0] = 'X';
  other_version[8] = static_cast<char>(other_version[8] + 1);
  flipped_count[48] = static_cast<char>(flipped_count[48] ^ 0x01);  // item count, in the payload's header
  const std::vector<Damage> damages = {
      {"truncated", good.substr(0, good.size() - 13), "truncated"},
      {"container header only", good.substr(0, 40), "truncated"},
      {"shorter than a header", good.substr(0, 30), "truncated header"},
      {"empty", "", "truncated header"},
      {"flipped payload byte", flipped_payload, "checksum"},
      {"flipped header count", flipped_count, "checksum"},
      {"bad magic", flipped_magic, "magic"},
      {"other version", other_version, "version"},
      {"trailing garbage", good + "xyz", "trailing"},
  };
  for (const Damage& damage : damages) {
    SCOPED_TRACE(damage.name);
    writeBytes(path, damage.bytes);
    GraspDatabase loaded;
    std::string why;
    EXPECT_FALSE(tryLoadGraspDatabase(path, built.key, catalog.items.size(), loaded, why));
    EXPECT_NE(why.find(damage.expected_reason), std::string::npos) << why;
    const GraspDatabase again = loadOrBuildGraspDatabase(path, catalog, {}, fastParams(), 2, &origin);
    EXPECT_TRUE(origin.rebuilt);
    expectSameDatabase(built, again);
    EXPECT_EQ(readBytes(path), good) << "the rebuilt file is the same bytes";
  }
  std::filesystem::remove(path);
}

// The first layout (file version 1): magic, version, doubles per grasp, key, item and grasp
// counts, FC90, items' size and a checksum of every other byte in a 64-byte header, then the
// items; made here from a container file's fields.
std::string firstLayoutOf(const std::string& container) {
  const std::string payload = container.substr(40);
  const std::string items = payload.substr(40);
  auto u64 = [](std::uint64_t v) {
    std::string out;
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>(v >> (8 * i)));
    return out;
  };
  std::string bytes = "DEEPBNGD";
  bytes += std::string("\x01\0\0\0\x15\0\0\0", 8);  // version 1, 21 doubles per grasp
  bytes += payload.substr(0, 32) + u64(items.size()) + u64(0) + items;
  Fnv1a64 h;
  h.bytes(bytes.data(), 56);
  h.bytes(bytes.data() + 64, bytes.size() - 64);
  bytes.replace(56, 8, u64(h.value()));
  return bytes;
}

TEST(GraspDatabaseCache, FilesOfTheFirstLayoutStillLoad) {
  const std::filesystem::path path = scratchFile("first_layout.bin");
  const Catalog catalog = smallCatalog();
  const GraspDatabase built = buildGraspDatabase(catalog, {}, fastParams(), 2);
  saveGraspDatabase(built, path);
  const std::string container = readBytes(path);
  ASSERT_EQ(container.compare(0, 8, "DEEPBINC"), 0);
  const std::string first = firstLayoutOf(container);
  writeBytes(path, first);
  GraspDatabase loaded;
  std::string why;
  ASSERT_TRUE(tryLoadGraspDatabase(path, built.key, catalog.items.size(), loaded, why)) << why;
  expectSameDatabase(built, loaded);
  std::string flipped = first;
  flipped[first.size() / 2] = static_cast<char>(flipped[first.size() / 2] ^ 0x08);
  writeBytes(path, flipped);
  EXPECT_FALSE(tryLoadGraspDatabase(path, built.key, catalog.items.size(), loaded, why));
  EXPECT_NE(why.find("checksum"), std::string::npos) << why;
  // Reused as it is, and rewritten in the container when rebuilt.
  writeBytes(path, first);
  GraspDatabaseOrigin origin;
  loadOrBuildGraspDatabase(path, catalog, {}, fastParams(), 2, &origin);
  EXPECT_FALSE(origin.rebuilt) << origin.reason;
  std::filesystem::remove(path);
}

TEST(GraspDatabaseCache, NoSingleFlippedByteOrTruncationIsEverTrusted) {
  const std::filesystem::path path = scratchFile("sweep_test.bin");
  const Catalog catalog = smallCatalog();
  GraspSamplingParams params = fastParams();
  params.max_grasps_per_item = 3;
  const GraspDatabase built = buildGraspDatabase(catalog, {}, params, 2);
  saveGraspDatabase(built, path);
  const std::string good = readBytes(path);
  GraspDatabase loaded;
  std::string why;
  ASSERT_TRUE(tryLoadGraspDatabase(path, built.key, catalog.items.size(), loaded, why)) << why;
  for (std::size_t at = 0; at < good.size(); ++at) {
    std::string bad = good;
    bad[at] = static_cast<char>(bad[at] ^ (1 << (at % 8)));
    writeBytes(path, bad);
    EXPECT_FALSE(tryLoadGraspDatabase(path, built.key, catalog.items.size(), loaded, why)) << "flip at " << at;
  }
  for (std::size_t length = 0; length < good.size(); length += 7) {
    writeBytes(path, good.substr(0, length));
    EXPECT_FALSE(tryLoadGraspDatabase(path, built.key, catalog.items.size(), loaded, why)) << "length " << length;
  }
  std::filesystem::remove(path);
}

TEST(GraspDatabaseCache, AnUnwritableCachePathStillGivesTheDatabase) {
  const std::filesystem::path dir = scratchFile("a_directory");
  std::filesystem::create_directories(dir / "inside");  // rename onto a non-empty directory fails
  GraspDatabaseOrigin origin;
  const GraspDatabase database = loadOrBuildGraspDatabase(dir, smallCatalog(), {}, fastParams(), 2, &origin);
  EXPECT_TRUE(origin.rebuilt);
  EXPECT_EQ(database.items.size(), 4u);
  EXPECT_TRUE(std::filesystem::is_directory(dir / "inside"));
  std::filesystem::remove_all(dir);
}

TEST(GraspDatabaseCache, ParametersAreValidated) {
  GraspSamplingParams bad = fastParams();
  bad.max_grasps_per_item = 0;
  EXPECT_THROW(buildGraspDatabase(smallCatalog(), {}, bad, 1), std::invalid_argument);
  bad = fastParams();
  bad.duplicate_distance_m = -1.0;
  try {
    bad.validate();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("duplicate_distance_m"), std::string::npos);
  }
}

}  // namespace
}  // namespace deepbin
