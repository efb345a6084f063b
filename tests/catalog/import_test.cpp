// Tests of mesh import (assimp + URDF): the 200 shared random objects, OBJ/STL/PLY single
// meshes giving their hull, multi-object files giving parts, and clear errors on bad input.
#include "catalog/catalog.hpp"
#include "catalog/test_files.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <atomic>
#include <chrono>
#include <fstream>
#include <random>
#include <sstream>

namespace fs = std::filesystem;

namespace deepbin {
namespace {

using test::TempDir;
using test::catchMessage;
using test::objCube;

fs::path randomObjectsDir() { return fs::path(DEEPBIN_SHARED_DIR) / "meshes" / "random_objects"; }

int countObjGroups(const fs::path& obj) {
  std::ifstream in(obj);
  std::string line;
  int groups = 0;
  while (std::getline(in, line)) groups += line.rfind("o ", 0) == 0 ? 1 : 0;
  return groups;
}

TEST(ImportRandomObjects, AllTwoHundredImportWithUrdfMassFrictionAndScale) {
  const fs::path dir = randomObjectsDir();
  if (!fs::is_directory(dir)) GTEST_SKIP() << "shared meshes not found at " << dir << " (set DEEPBIN_SHARED_DIR)";
  const Catalog catalog = importCatalogDir(dir);
  ASSERT_EQ(catalog.items.size() + catalog.rejected.size(), 200u);
  // The only unusable mesh in the set is 168, whose every vertex is "nan" in the file.
  for (const auto& rejected : catalog.rejected) {
    EXPECT_EQ(rejected.name, "random_objects/168") << rejected.reason;
    EXPECT_CONTAINS(rejected.reason, "168.obj");
    EXPECT_CONTAINS(rejected.reason, "not finite");
  }
  EXPECT_GE(catalog.items.size(), 199u);
  int density_fallbacks = 0;
  for (const auto& item : catalog.items) {
    const std::string stem = item.name.substr(item.name.rfind('/') + 1);
    EXPECT_EQ(item.name, "random_objects/" + stem);
    EXPECT_EQ(static_cast<int>(item.parts.size()), countObjGroups(dir / stem / (stem + ".obj"))) << item.name;
    // The URDF's 0.1 kg, unless it implies an impossible density over the parts' volume.
    std::vector<MassProperties> at_unit_density;
    for (const auto& part : item.parts) at_unit_density.push_back(massPropertiesOfClosedMesh(part.hull.surface(), 1.0));
    const double volume_m3 = combined(at_unit_density).volume_m3;
    if (0.1 / volume_m3 <= 20000.0) {
      EXPECT_NEAR(item.mass.mass_kg, 0.1, 1e-12) << item.name;
      EXPECT_EQ(item.mass_source, "urdf") << item.name;
      // Every URDF there gives the inertia ixx 1 iyy 1 izz 0: refused, the geometry's is used.
      ASSERT_EQ(item.warnings.size(), 1u) << item.name;
      EXPECT_CONTAINS(item.warnings[0], "izz 0");
      EXPECT_CONTAINS(item.warnings[0], "not positive definite");
    } else {
      ++density_fallbacks;
      EXPECT_NEAR(item.mass.mass_kg, 500.0 * volume_m3, 1e-12) << item.name;
      EXPECT_EQ(item.mass_source, "density (fallback)") << item.name;
      ASSERT_EQ(item.warnings.size(), 1u) << item.name;
      EXPECT_CONTAINS(item.warnings[0], item.name);
      EXPECT_CONTAINS(item.warnings[0], "URDF mass 0.1 kg");
    }
    EXPECT_EQ(item.friction, 1.0) << item.name;
    EXPECT_EQ(item.mass.center_of_mass, Eigen::Vector3d::Zero());
    const Eigen::Vector3d moments =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(item.mass.inertia_about_com).eigenvalues();
    EXPECT_GT(moments.minCoeff(), 0.0) << item.name;
    // Scale 0.015 from the URDF: a few centimetres, not metres or millimetres.
    const Eigen::Vector3d extents = item.bounds().sizes();
    EXPECT_GT(extents.minCoeff(), 0.005) << item.name;
    EXPECT_GT(extents.maxCoeff(), 0.03) << item.name;
    EXPECT_LT(extents.maxCoeff(), 0.2) << item.name;
    // The hull parts' own centre of mass (any density) is the item origin.
    std::vector<MassProperties> parts;
    for (const auto& part : item.parts) {
      EXPECT_EQ(part.shape, ItemPart::Shape::Convex);
      EXPECT_TRUE(part.pose_in_item.matrix().isIdentity());
      parts.push_back(massPropertiesOfClosedMesh(part.hull.surface(), 1.0));
    }
    EXPECT_LT(combined(parts).center_of_mass.norm(), 1e-9) << item.name;
    EXPECT_FALSE(item.visual_mesh.empty());
  }
  // 110, 167 and 178: 0.1 kg in 2.5, 0.43 and 0.26 cm^3 of parts (40 000 to 390 000 kg/m^3).
  EXPECT_EQ(density_fallbacks, 3);
  const int first = catalog.findByName("random_objects/000");
  ASSERT_GE(first, 0);
  EXPECT_TRUE(catalog.items[first].color_rgb.isApprox(Eigen::Vector3f(0.04f, 0.07f, 0.91f)));

  Catalog fitted = catalog;
  const ItemFitLimits limits;
  rejectItemsThatDoNotFit(fitted, limits);
  EXPECT_GT(fitted.items.size(), 50u);
  for (const auto& item : fitted.items) {
    EXPECT_LE(item.bounds().sizes().maxCoeff(), limits.crate_inner_size_m) << item.name;
    EXPECT_LE(minimumWidth(item), limits.gripper_max_opening_m) << item.name;
  }
  for (std::size_t i = catalog.rejected.size(); i < fitted.rejected.size(); ++i) {
    EXPECT_CONTAINS(fitted.rejected[i].reason, "exceeds");
  }
}

// The catalog as the code before URDF items imported it (hash recorded with that code, fitted
// to the default crate and gripper): with the density bounds relaxed, nothing has changed.
TEST(ImportRandomObjects, SameCatalogAsBeforeUrdfItemsWhenDensityBoundsAreRelaxed) {
  const fs::path dir = randomObjectsDir();
  if (!fs::is_directory(dir)) GTEST_SKIP() << "shared meshes not found at " << dir << " (set DEEPBIN_SHARED_DIR)";
  ImportOptions options;
  options.max_plausible_density_kg_m3 = 1e6;
  Catalog catalog = importCatalogDir(dir, options);
  EXPECT_EQ(catalog.items.size(), 199u);
  rejectItemsThatDoNotFit(catalog, ItemFitLimits{});
  EXPECT_EQ(catalog.items.size(), 107u);
  EXPECT_EQ(catalog.hash(), 0xe335bf70a0a79770ULL);
  for (const auto& item : catalog.items) EXPECT_EQ(item.mass.mass_kg, 0.1) << item.name;
}

TEST(ImportSingleMesh, ObjCubeGetsItsHullAndDensityMass) {
  TempDir tmp;
  const fs::path file = tmp.write("cube.obj", objCube("cube", 2.0, {1, 1, 1}));
  ImportOptions options;
  options.scale = 0.01;
  options.density_kg_m3 = 800.0;
  const ItemModel item = importItem(file, options);
  EXPECT_EQ(item.name, "cube");
  EXPECT_EQ(item.category, "imported");
  ASSERT_EQ(item.parts.size(), 1u);
  EXPECT_EQ(item.parts[0].hull.faces.size(), 6u);
  EXPECT_EQ(item.parts[0].hull.vertices.size(), 8u);
  EXPECT_NEAR(item.mass.mass_kg, 800.0 * 0.02 * 0.02 * 0.02, 1e-12);
  EXPECT_TRUE(item.bounds().min().isApprox(Eigen::Vector3d::Constant(-0.01), 1e-12));
  EXPECT_EQ(item.friction, -1.0);  // no URDF: drawn per episode
}

TEST(ImportSingleMesh, AsciiStlGivesTheHull) {
  TempDir tmp;
  // A tetrahedron, each facet with its own three vertices (as STL stores it).
  const Eigen::Vector3d p[4] = {{0, 0, 0}, {3, 0, 0}, {0, 3, 0}, {0, 0, 3}};
  const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  std::ostringstream stl;
  stl << "solid tet\n";
  for (const auto& f : faces) {
    stl << " facet normal 0 0 0\n  outer loop\n";
    for (int k : f) stl << "   vertex " << p[k].x() << " " << p[k].y() << " " << p[k].z() << "\n";
    stl << "  endloop\n endfacet\n";
  }
  stl << "endsolid tet\n";
  const fs::path file = tmp.write("tet.stl", stl.str());
  ImportOptions options;
  options.scale = 0.01;
  options.density_kg_m3 = 1000.0;
  const ItemModel item = importItem(file, options);
  ASSERT_EQ(item.parts.size(), 1u);
  EXPECT_EQ(item.parts[0].hull.vertices.size(), 4u);
  EXPECT_EQ(item.parts[0].hull.faces.size(), 4u);
  EXPECT_NEAR(item.mass.mass_kg, 1000.0 * std::pow(0.03, 3) / 6.0, 1e-12);
}

TEST(ImportSingleMesh, AsciiPlyWithQuadsGivesTheHull) {
  TempDir tmp;
  std::ostringstream ply;
  ply << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 6\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 8; ++i) ply << (i & 1 ? 4 : 0) << " " << (i & 2 ? 2 : 0) << " " << (i & 4 ? 1 : 0) << "\n";
  ply << "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";
  const fs::path file = tmp.write("brick.ply", ply.str());
  ImportOptions options;
  options.scale = 0.01;
  options.density_kg_m3 = 500.0;
  const ItemModel item = importItem(file, options);
  ASSERT_EQ(item.parts.size(), 1u);
  EXPECT_EQ(item.parts[0].hull.faces.size(), 6u);
  EXPECT_NEAR(item.mass.mass_kg, 500.0 * 0.04 * 0.02 * 0.01, 1e-12);
  EXPECT_TRUE(item.bounds().sizes().isApprox(Eigen::Vector3d(0.04, 0.02, 0.01), 1e-6));
}

TEST(ImportMultiObject, EachObjectIsAConvexPartAndUrdfNamingTheFileIsUsed) {
  TempDir tmp;
  const fs::path file =
      tmp.write("pair.obj", objCube("left", 1.0, {-1, 0, 0}, 1) + objCube("right", 1.0, {1, 0, 0}, 9));
  tmp.write("robot.urdf",
            "<robot name='r'><link name='l'><contact><lateral_friction value='0.7'/></contact>"
            "<inertial><mass value='0.0025'/></inertial>"
            "<visual><geometry><mesh filename='package://x/pair.obj' scale='0.02 0.02 0.02'/></geometry>"
            "<material name='m'><color rgba='0.1 0.2 0.3 1'/></material></visual>"
            "<collision><geometry><mesh filename='pair.obj' scale='0.01 0.01 0.01'/></geometry></collision>"
            "</link></robot>");
  const ItemModel item = importItem(file, ImportOptions{});
  ASSERT_EQ(item.parts.size(), 2u);
  EXPECT_NEAR(item.mass.mass_kg, 0.0025, 1e-15);  // 1250 kg/m^3 over the two cubes: plausible
  EXPECT_EQ(item.friction, 0.7);
  EXPECT_TRUE(item.color_rgb.isApprox(Eigen::Vector3f(0.1f, 0.2f, 0.3f)));
  // Collision scale 0.01 wins: two 1 cm cubes 2 cm apart, centre of mass midway.
  EXPECT_TRUE(item.bounds().sizes().isApprox(Eigen::Vector3d(0.03, 0.01, 0.01), 1e-9));
  EXPECT_TRUE(item.bounds().center().isZero(1e-12));
  // Inertia: two cubes of 1.25 g at +-0.01 m about the common centre.
  const double cube_mass = 0.00125, edge = 0.01;
  EXPECT_NEAR(item.mass.inertia_about_com(0, 0), 2 * cube_mass * edge * edge / 6.0, 1e-15);
  EXPECT_NEAR(item.mass.inertia_about_com(1, 1), 2 * (cube_mass * edge * edge / 6.0 + cube_mass * 1e-4), 1e-15);
  // The visual mesh is the <visual> one, at its own scale 0.02: twice the collision size.
  EXPECT_TRUE(item.visual_mesh.bounds().sizes().isApprox(Eigen::Vector3d(0.06, 0.02, 0.02), 1e-9));
}

TEST(ImportErrors, MissingFile) {
  const std::string message = catchMessage([] { importItem("/nonexistent/deepbin/thing.obj"); });
  EXPECT_CONTAINS(message, "/nonexistent/deepbin/thing.obj");
  EXPECT_CONTAINS(message, "does not exist");
}

TEST(ImportErrors, UnknownFormatAndUnreadableFile) {
  TempDir tmp;
  const fs::path text = tmp.write("notes.xyz", "hello\n");
  EXPECT_CONTAINS(catchMessage([&] { importItem(text); }), "unknown mesh format '.xyz'");
  const fs::path garbage = tmp.write("broken.ply", "this is not a ply file\n");
  const std::string message = catchMessage([&] { importItem(garbage); });
  EXPECT_CONTAINS(message, "broken.ply");
  EXPECT_CONTAINS(message, "cannot read mesh");
}

TEST(ImportErrors, EmptyMesh) {
  TempDir tmp;
  const fs::path vertices_only = tmp.write("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n");
  std::string message = catchMessage([&] { importItem(vertices_only); });
  EXPECT_CONTAINS(message, "points.obj");
  EXPECT_CONTAINS(message, "empty mesh");
  const fs::path empty_file = tmp.write("nothing.obj", "");
  EXPECT_CONTAINS(catchMessage([&] { importItem(empty_file); }), "empty mesh");
}

TEST(ImportErrors, NanVertex) {
  TempDir tmp;
  std::string text = objCube("cube", 1.0, {0, 0, 0});
  text.replace(text.find("v "), std::string("v -0.5").size(), "v nan");
  const fs::path file = tmp.write("nan.obj", text);
  const std::string message = catchMessage([&] { importItem(file); });
  EXPECT_CONTAINS(message, "nan.obj");
  EXPECT_CONTAINS(message, "vertex 0");
  EXPECT_CONTAINS(message, "not finite");
}

TEST(ImportErrors, NonManifoldSingleMeshUnlessAllowed) {
  TempDir tmp;
  const fs::path file = tmp.write("open.obj", objCube("open", 1.0, {0, 0, 0}, 1, /*drop_last_triangle=*/true));
  const std::string message = catchMessage([&] { importItem(file); });
  EXPECT_CONTAINS(message, "open.obj");
  EXPECT_CONTAINS(message, "non-manifold");
  EXPECT_CONTAINS(message, "3 edges");
  ImportOptions allow;
  allow.allow_non_manifold = true;
  const ItemModel item = importItem(file, allow);
  EXPECT_EQ(item.parts[0].hull.faces.size(), 6u);  // the hull closes it
}

TEST(ImportErrors, TooManyTriangles) {
  TempDir tmp;
  const fs::path file = tmp.write("cube.obj", objCube("cube", 1.0, {0, 0, 0}));
  ImportOptions options;
  options.max_triangles = 5;
  const std::string message = catchMessage([&] { importItem(file, options); });
  EXPECT_CONTAINS(message, "cube.obj");
  EXPECT_CONTAINS(message, "too many triangles: 12 > max_triangles 5");
}

TEST(ImportErrors, FlatGeometry) {
  TempDir tmp;
  // A flat square (open, so only reachable past the manifold check): no volume.
  const fs::path file = tmp.write("flat.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n");
  ImportOptions allow;
  allow.allow_non_manifold = true;
  const std::string message = catchMessage([&] { importItem(file, allow); });
  EXPECT_CONTAINS(message, "flat.obj");
  EXPECT_CONTAINS(message, "degenerate (flat)");
}

TEST(ImportErrors, BadUrdfValueNamesTheField) {
  TempDir tmp;
  const fs::path file = tmp.write("cube.obj", objCube("cube", 1.0, {0, 0, 0}));
  tmp.write("cube.urdf", "<robot><link><inertial><mass value='heavy'/></inertial></link></robot>");
  const std::string message = catchMessage([&] { importItem(file); });
  EXPECT_CONTAINS(message, "cube.urdf");
  EXPECT_CONTAINS(message, "<mass value>");
  EXPECT_CONTAINS(message, "heavy");
}

TEST(ImportCatalogDir, RejectsBadMeshesAndRefusesMissingOrEmptyFolders) {
  TempDir tmp;
  tmp.write("shelf/good.obj", objCube("good", 1.0, {0, 0, 0}));
  tmp.write("shelf/bad.obj", "v 0 0 0\n");
  tmp.write("shelf/good.mtl", "newmtl x\n");
  tmp.write("shelf/readme.txt", "not a mesh\n");
  const Catalog catalog = importCatalogDir(tmp.path() / "shelf");
  ASSERT_EQ(catalog.items.size(), 1u);
  EXPECT_EQ(catalog.items[0].name, "shelf/good");
  ASSERT_EQ(catalog.rejected.size(), 1u);
  EXPECT_EQ(catalog.rejected[0].name, "shelf/bad");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "bad.obj");

  EXPECT_CONTAINS(catchMessage([&] { importCatalogDir(tmp.path() / "missing"); }), "does not exist");
  tmp.write("textonly/readme.txt", "x\n");
  EXPECT_CONTAINS(catchMessage([&] { importCatalogDir(tmp.path() / "textonly"); }), "holds no mesh");
  EXPECT_EQ(loadCatalog("").items.size(), 96u);
}

TEST(FitLimits, RejectsTooLargeAndTooWideItemsNamingTheNumbers) {
  TempDir tmp;
  ImportOptions options;
  options.scale = 0.01;
  tmp.write("items/long.obj", objCube("a", 1.0, {0, 0, 0}, 1) + objCube("b", 1.0, {16, 0, 0}, 9));  // 17 cm
  tmp.write("items/fat.obj", objCube("fat", 6.0, {0, 0, 0}));                                         // 6 cm cube
  tmp.write("items/slim.obj", objCube("slim", 4.0, {0, 0, 0}));                                       // 4 cm cube
  Catalog catalog = importCatalogDir(tmp.path() / "items", options);
  ASSERT_EQ(catalog.items.size(), 3u);
  rejectItemsThatDoNotFit(catalog, ItemFitLimits{});
  ASSERT_EQ(catalog.items.size(), 1u);
  EXPECT_EQ(catalog.items[0].name, "items/slim");
  ASSERT_EQ(catalog.rejected.size(), 2u);
  EXPECT_EQ(catalog.rejected[0].name, "items/fat");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "smallest width 0.0600 m");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "0.0500 m");
  EXPECT_EQ(catalog.rejected[1].name, "items/long");
  EXPECT_CONTAINS(catalog.rejected[1].reason, "largest extent 0.1700 m");
  EXPECT_CONTAINS(catalog.rejected[1].reason, "0.1500 m");
}

TEST(CatalogHash, StableAcrossImportsAndSensitiveToChanges) {
  TempDir tmp;
  tmp.write("set/a.obj", objCube("a", 1.0, {0, 0, 0}));
  tmp.write("set/b.obj", objCube("b", 2.0, {0, 0, 0}));
  const Catalog first = importCatalogDir(tmp.path() / "set");
  const Catalog second = importCatalogDir(tmp.path() / "set");
  EXPECT_EQ(first.hash(), second.hash());
  Catalog changed = first;
  changed.items[1].friction = 0.5;
  EXPECT_NE(changed.hash(), first.hash());
  changed = first;
  changed.items[0].mass.mass_kg *= 1.001;
  EXPECT_NE(changed.hash(), first.hash());
  changed = first;
  changed.items[0].parts[0].hull.vertices[3].x() += 1e-9;
  EXPECT_NE(changed.hash(), first.hash());
  changed = first;
  changed.items[0].name = "renamed";
  EXPECT_NE(changed.hash(), first.hash());
  changed = first;
  std::swap(changed.items[0], changed.items[1]);
  EXPECT_NE(changed.hash(), first.hash());
  // An empty catalog hashes its item count (8 zero bytes) with FNV-1a/64: pins the algorithm.
  std::uint64_t expected = 0xcbf29ce484222325ULL;
  for (int i = 0; i < 8; ++i) expected = (expected ^ 0u) * 0x100000001b3ULL;
  EXPECT_EQ(Catalog{}.hash(), expected);
}

}  // namespace
}  // namespace deepbin
