// Malformed inputs the other suites do not cover, each with the error text it must give:
// inverted-winding, closed-STL and size-limited meshes, grasp database files that pass the
// checksum yet lie, and LCM messages with lying counts or NaN taken from raw bytes.
#include "catalog/catalog.hpp"
#include "common/hashing.hpp"
#include "config/run_config.hpp"
#include "graspdb/grasp_database.hpp"
#include "transport/messages.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

namespace deepbin {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::path(DEEPBIN_BUILD_DIR) / "test_scratch" / "malformed" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}
void writeText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}
std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
std::string catalogError(const fs::path& file, const ImportOptions& options = {}) {
  try {
    importItem(file, options);
  } catch (const CatalogError& error) {
    return error.what();
  }
  return "(no CatalogError thrown)";
}

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "'" << (text) << "' lacks '" << (part) << "'"

/// OBJ of the unit cube [0, 1]^3 (12 triangles), outward (counter-clockwise) or inverted.
std::string cubeObj(bool inverted) {
  std::ostringstream out;
  for (int i = 0; i < 8; ++i) out << "v " << (i & 1) << " " << ((i >> 1) & 1) << " " << ((i >> 2) & 1) << "\n";
  const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                            {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  for (const auto& f : faces) {
    if (inverted) {
      out << "f " << f[0] + 1 << " " << f[2] + 1 << " " << f[1] + 1 << "\n";
    } else {
      out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << "\n";
    }
  }
  return out.str();
}

/// An ASCII STL of the tetrahedron (0,0,0), (s,0,0), (0,s,0), (0,0,s) with real facet
/// normals (so assimp keeps each facet's vertices apart); `drop_last` leaves it open.
std::string tetraStl(double s, bool drop_last = false) {
  const double p[4][3] = {{0, 0, 0}, {s, 0, 0}, {0, s, 0}, {0, 0, s}};
  const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const double normals[4][3] = {{0, 0, -1}, {0, -1, 0}, {-1, 0, 0}, {0.57735, 0.57735, 0.57735}};
  std::ostringstream out;
  out << "solid tet\n";
  for (int f = 0; f < (drop_last ? 3 : 4); ++f) {
    out << "facet normal " << normals[f][0] << " " << normals[f][1] << " " << normals[f][2] << "\nouter loop\n";
    for (int k : faces[f]) out << "vertex " << p[k][0] << " " << p[k][1] << " " << p[k][2] << "\n";
    out << "endloop\nendfacet\n";
  }
  out << "endsolid tet\n";
  return out.str();
}

}  // namespace

// --------------------------------------------------------------------------------------
// Meshes

// The importer uses each object's convex hull, whose faces qhull orients outward, so the
// winding of the file does not matter: an inverted mesh is accepted with the same hull and
// mass as the correctly wound one (and passes the manifold check, which ignores winding).
TEST(MalformedMesh, InvertedWindingIsAcceptedWithTheSameHullAndMass) {
  const fs::path dir = scratch("winding");
  writeText(dir / "outward.obj", cubeObj(false));
  writeText(dir / "inverted.obj", cubeObj(true));
  ImportOptions options;
  options.density_kg_m3 = 1000.0;
  const ItemModel outward = importItem(dir / "outward.obj", options);
  const ItemModel inverted = importItem(dir / "inverted.obj", options);
  EXPECT_NEAR(inverted.mass.volume_m3, 1.0, 1e-12);
  EXPECT_NEAR(inverted.mass.mass_kg, 1000.0, 1e-9);
  EXPECT_NEAR(inverted.mass.mass_kg, outward.mass.mass_kg, 1e-9);
  EXPECT_TRUE(inverted.mass.inertia_about_com.isApprox(outward.mass.inertia_about_com, 1e-12));
  ASSERT_EQ(inverted.parts.size(), 1u);
  const ConvexPolyhedron& hull = inverted.parts[0].hull;
  EXPECT_EQ(hull.faces.size(), 6u);
  for (const auto& face : hull.faces) {  // outward: the centre (origin = COM) is behind every face
    EXPECT_LT(face.normal.dot(Eigen::Vector3d::Zero()) - face.offset, 0.0);
    EXPECT_GT(face.normal.dot(hull.vertices[static_cast<std::size_t>(face.vertex_indices[0])]), 0.0);
  }
}

// STL stores each facet's own vertices with the facet normal; assimp does not join vertices
// whose normals differ. A closed STL must still count as manifold (regression: every real
// STL was refused as "non-manifold" before the importer welded vertices by position).
TEST(MalformedMesh, ClosedStlWithFacetNormalsIsManifoldAndAnOpenOneIsNot) {
  const fs::path dir = scratch("stl");
  writeText(dir / "closed.stl", tetraStl(0.03));
  const ItemModel item = importItem(dir / "closed.stl", ImportOptions{1.0, 1000.0});
  EXPECT_NEAR(item.mass.volume_m3, std::pow(0.03, 3) / 6.0, 1e-11);  // STL holds floats
  writeText(dir / "open.stl", tetraStl(0.03, /*drop_last=*/true));
  const std::string message = catalogError(dir / "open.stl");
  EXPECT_CONTAINS(message, "open.stl: non-manifold mesh: 3 edges are not shared by exactly 2 triangles");
}

TEST(MalformedMesh, NanInAnStlVertexIsRefused) {
  const fs::path dir = scratch("stl_nan");
  std::string text = tetraStl(1.0);
  text.replace(text.find("vertex 0 0 0"), 12, "vertex nan 0 0");
  writeText(dir / "nan.stl", text);
  const std::string message = catalogError(dir / "nan.stl");
  EXPECT_CONTAINS(message, "nan.stl");
  EXPECT_TRUE(message.find("not finite") != std::string::npos || message.find("cannot read mesh") != std::string::npos)
      << message;
}

// assimp 5.2 never returns on a PLY header without "end_header" (fuzz_mesh_ply found it):
// the importer refuses such files before assimp sees them.
TEST(MalformedMesh, TruncatedPlyHeaderIsRefusedInsteadOfHanging) {
  const fs::path dir = scratch("ply");
  writeText(dir / "cut.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n");
  EXPECT_EQ(catalogError(dir / "cut.ply"),
            (dir / "cut.ply").string() + ": cannot read mesh: malformed PLY, no 'end_header' line in the first 1 MiB (not a PLY or a truncated header)");
  writeText(dir / "no_data.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nend_header");
  EXPECT_CONTAINS(catalogError(dir / "no_data.ply"), "no_data.ply: ");  // assimp's own error, but no hang
}

// The triangle limit comes from the run config ([catalog] max_triangles) into importItem.
TEST(MalformedMesh, TriangleLimitFromTheRunConfigRefusesLargerMeshes) {
  const fs::path dir = scratch("huge");
  // A 20 x 20 x 20 grid sphere-ish blob: a closed box tessellated into 6 * 2 * n^2 triangles.
  const int n = 20;
  std::ostringstream obj;
  int next = 1;
  auto grid_face = [&](const Eigen::Vector3d& origin, const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
    const int first = next;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j) {
        const Eigen::Vector3d p = origin + u * (double(i) / n) + v * (double(j) / n);
        obj << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
        ++next;
      }
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const int a = first + i * (n + 1) + j, b = a + (n + 1);
        obj << "f " << a << " " << b << " " << b + 1 << "\nf " << a << " " << b + 1 << " " << a + 1 << "\n";
      }
  };
  grid_face({0, 0, 0}, {0, 1, 0}, {1, 0, 0});  // bottom, seen from below
  grid_face({0, 0, 1}, {1, 0, 0}, {0, 1, 0});  // top
  grid_face({0, 0, 0}, {1, 0, 0}, {0, 0, 1});  // y = 0
  grid_face({0, 1, 0}, {0, 0, 1}, {1, 0, 0});  // y = 1
  grid_face({0, 0, 0}, {0, 0, 1}, {0, 1, 0});  // x = 0
  grid_face({1, 0, 0}, {0, 1, 0}, {0, 0, 1});  // x = 1
  writeText(dir / "dense.obj", obj.str());
  const RunConfig limited = parseRunConfig("[catalog]\nmax_triangles = 4000\n", "limits.toml");
  EXPECT_EQ(catalogError(dir / "dense.obj", limited.catalog),
            (dir / "dense.obj").string() + ": too many triangles: 4800 > max_triangles 4000");
  const RunConfig defaults = parseRunConfig("", "defaults.toml");
  const ItemModel item = importItem(dir / "dense.obj", defaults.catalog);
  EXPECT_EQ(item.parts[0].hull.faces.size(), 6u);
  EXPECT_NEAR(item.mass.volume_m3, 1.0, 1e-9);
}

// --------------------------------------------------------------------------------------
// Grasp database files that pass the checksum but lie (a checksum is not a validation)

namespace {

GraspDatabase handMadeDatabase() {
  GraspDatabase database;
  database.key = 0x1234;
  database.fc90 = 0.01;
  database.items.resize(2);
  Grasp g;
  g.center_m = {0.01, 0.0, 0.02};
  g.width_m = 0.03;
  g.contact1_m = {-0.005, 0, 0.02};
  g.contact2_m = {0.025, 0, 0.02};
  g.normal1 = -Eigen::Vector3d::UnitX();
  g.normal2 = Eigen::Vector3d::UnitX();
  g.ferrari_canny = 0.008;
  g.p_grasp = 0.72;
  database.items[0].grasps = {g, g};
  database.items[0].candidate_ferrari_canny = {0.008, 0.008, 0.0001};
  database.items[1].grasps = {g};
  database.items[1].candidate_ferrari_canny = {0.008};
  return database;
}

void putU64(std::string& bytes, std::size_t at, std::uint64_t value) {
  for (int i = 0; i < 8; ++i) bytes[at + static_cast<std::size_t>(i)] = static_cast<char>(value >> (8 * i));
}
void putF64(std::string& bytes, std::size_t at, double value) {
  std::uint64_t bits;
  std::memcpy(&bits, &value, 8);
  putU64(bytes, at, bits);
}
/// Recomputes the container's FNV-1a/64 checksum (of bytes 0..31, then of the payload after
/// the 40-byte header; stored at bytes 32..39).
void fixChecksum(std::string& bytes) {
  Fnv1a64 h;
  h.bytes(bytes.data(), 32);
  h.bytes(bytes.data() + 40, bytes.size() - 40);
  putU64(bytes, 32, h.value());
}

}  // namespace

TEST(MalformedGraspDatabase, ValidChecksumWithLyingCountsOrNanIsRefusedWithTheReason) {
  const fs::path dir = scratch("graspdb");
  const fs::path path = dir / "db.bin";
  const GraspDatabase database = handMadeDatabase();
  saveGraspDatabase(database, path);
  const std::string good = readBytes(path);
  GraspDatabase loaded;
  std::string why;
  ASSERT_TRUE(tryLoadGraspDatabase(path, database.key, 2, loaded, why)) << why;
  EXPECT_EQ(loaded.items[0].grasps.size(), 2u);

  constexpr std::size_t kPayload = 80, kGraspBytes = 21 * 8;  // the items, after both headers
  struct Lie {
    std::string name;
    std::function<void(std::string&)> edit;
    std::string reason;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Lie> lies = {
      {"item 0 claims a huge grasp count", [](std::string& b) { putU64(b, kPayload, 1ULL << 60); },
       "item 0 claims 1152921504606846976 grasps, more than the payload holds"},
      {"item 0 claims one grasp fewer", [](std::string& b) { putU64(b, kPayload, 1); }, ""},
      {"header grasp count lies", [](std::string& b) { putU64(b, 56, 4); }, "3 grasps read, header says 4"},
      {"NaN in a grasp", [&](std::string& b) { putF64(b, kPayload + 8 + 3 * 8, nan); },
       "non-finite value in a grasp of item 0"},
      {"inf candidate FC",
       [&](std::string& b) { putF64(b, kPayload + 8 + 2 * kGraspBytes + 8, std::numeric_limits<double>::infinity()); },
       "non-finite candidate FC in item 0"},
      {"NaN FC90", [&](std::string& b) { putF64(b, 64, nan); }, "FC90 is not a finite non-negative number"},
      {"huge candidate count",
       [](std::string& b) { putU64(b, kPayload + 8 + 2 * kGraspBytes, ~0ULL); },
       "item 0 claims 18446744073709551615 candidate values, more than the payload holds"},
      {"item count", [](std::string& b) { putU64(b, 48, 3); }, "3 items, the catalog has 2"},
  };
  for (const Lie& lie : lies) {
    SCOPED_TRACE(lie.name);
    std::string bytes = good;
    lie.edit(bytes);
    fixChecksum(bytes);
    writeText(path, bytes);
    EXPECT_FALSE(tryLoadGraspDatabase(path, database.key, 2, loaded, why));
    EXPECT_FALSE(why.empty());
    if (!lie.reason.empty()) {
      EXPECT_CONTAINS(why, lie.reason);
    }
    EXPECT_CONTAINS(why, path.string());
  }
  fs::remove_all(dir);
}

// --------------------------------------------------------------------------------------
// LCM messages from raw bytes: lying counts and NaN that only the decoder sees

namespace {

using namespace transport;

template <class Message>
std::vector<std::uint8_t> rawEncode(const Message& msg) {  // no validation: hostile sender
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}
void putBigEndian32(std::vector<std::uint8_t>& b, std::size_t at, std::int32_t value) {
  const auto u = static_cast<std::uint32_t>(value);
  for (int i = 0; i < 4; ++i) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(u >> (24 - 8 * i));
}

}  // namespace

TEST(MalformedMessage, CandidateCountsThatLieEitherWayAreRefused) {
  std::vector<PlannedGrasp> planned(3);
  for (int i = 0; i < 3; ++i) planned[static_cast<std::size_t>(i)].grasp.item_id = i;
  const std::vector<std::uint8_t> good = encodeMessage(toMessage(planned, {1, 0, 0, 0}));
  const std::size_t count_at = 8 + 8 + 4 + 8 + 4;  // fingerprint, utime, worker, episode, step
  std::vector<std::uint8_t> fewer = good;
  putBigEndian32(fewer, count_at, 2);
  // One candidate is 121 bytes (kind int8, two int32, 14 doubles); the header before the
  // list 36: claiming 2 of the 3 leaves the third as trailing bytes.
  ASSERT_EQ(good.size(), 36u + 3u * 121u);
  EXPECT_EQ(decodeMessage<grasp_candidates_t>(fewer.data(), fewer.size()).error,
            "grasp_candidates_t: 121 trailing bytes after the 278-byte message");
  std::vector<std::uint8_t> more = good;
  putBigEndian32(more, count_at, 4);
  EXPECT_CONTAINS(decodeMessage<grasp_candidates_t>(more.data(), more.size()).error, "grasp_candidates_t");
  EXPECT_FALSE(decodeMessage<grasp_candidates_t>(more.data(), more.size()));
  std::vector<std::uint8_t> huge = good;
  putBigEndian32(huge, count_at, 1 << 30);
  EXPECT_CONTAINS(decodeMessage<grasp_candidates_t>(huge.data(), huge.size()).error,
                  "grasp_candidates_t.num_candidates = 1073741824");
}

TEST(MalformedMessage, StepResultRemovedCountThatLiesIsRefused) {
  StepResult result;
  result.target_item_id = 2;
  result.grasp_succeeded = true;
  result.removed_ids = {2};
  result.reward = 1.0;
  const std::vector<std::uint8_t> good = encodeMessage(toMessage(result, {1, 0, 0, 0}, 0.0));
  const std::size_t removed_at = 8 + 24 + 1 + 4 + 1 + 8;
  for (std::int32_t lie : {0, 2, 65, -5}) {
    std::vector<std::uint8_t> bytes = good;
    putBigEndian32(bytes, removed_at, lie);
    Decoded<step_result_t> decoded = decodeMessage<step_result_t>(bytes.data(), bytes.size());
    EXPECT_FALSE(decoded) << "num_removed = " << lie;
    EXPECT_CONTAINS(decoded.error, "step_result_t");
  }
}

TEST(MalformedMessage, NanFromTheWireIsRefusedNamingTheField) {
  GraspAction action;
  action.item_id = 1;
  action.p_grasp = 0.5;
  grasp_action_t a = toMessage(action, {1, 0, 0, 0});
  a.grasp.depth_m = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::uint8_t> bytes = rawEncode(a);
  EXPECT_EQ(decodeMessage<grasp_action_t>(bytes.data(), bytes.size()).error,
            "grasp_action_t.grasp.depth_m = nan is not finite");

  std::vector<PlannedGrasp> planned(2);
  planned[0].grasp.item_id = 0;
  planned[1].grasp.item_id = 1;
  grasp_candidates_t c = toMessage(planned, {1, 0, 0, 0});
  c.candidates[1].p_grasp = -std::numeric_limits<double>::infinity();
  bytes = rawEncode(c);
  EXPECT_CONTAINS(decodeMessage<grasp_candidates_t>(bytes.data(), bytes.size()).error,
                  "candidates[1].p_grasp = -inf is not finite");

  StepResult result;
  result.target_item_id = 2;
  step_result_t r = toMessage(result, {1, 0, 0, 0}, 0.0);
  r.reward = std::numeric_limits<double>::quiet_NaN();
  bytes = rawEncode(r);
  EXPECT_EQ(decodeMessage<step_result_t>(bytes.data(), bytes.size()).error, "step_result_t.reward = nan is not finite");
}

}  // namespace deepbin
