// Tests of a catalog folder laid out like pybullet_data: every mesh a URDF or an SDF of the
// folder references, as visual or collision, is part of that item and never an item of its
// own (duck_vhacd.urdf draws duck.obj and collides with duck_vhacd.obj); the meshes nothing
// references, the URDFs and the SDFs are exactly the items.
#include "catalog/catalog.hpp"

#include "test_files.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace deepbin {
namespace {

using test::catchMessage;
using test::objCube;
using test::TempDir;

std::vector<std::string> itemNames(const Catalog& catalog) {
  std::vector<std::string> names;
  for (const auto& item : catalog.items) names.push_back(item.name);
  return names;
}

/// A URDF of one link drawing `visual` and colliding with `collision` (mesh file names).
std::string urdfOf(const std::string& visual, const std::string& collision) {
  return "<?xml version='1.0' ?><robot name='r'><link name='baseLink'>"
         "<contact><lateral_friction value='1.0'/></contact>"
         "<inertial><mass value='.1'/></inertial>"
         "<visual><geometry><mesh filename='" + visual + "' scale='.05 .05 .05'/></geometry>"
         "<material name='yellow'><color rgba='1 1 0.4 1'/></material></visual>"
         "<collision><geometry><mesh filename='" + collision + "' scale='.05 .05 .05'/></geometry></collision>"
         "</link></robot>";
}

/// pybullet_data in small: URDFs beside meshes they draw and collide with, a URDF of one mesh
/// for both, a primitive URDF, a random_urdfs subfolder, a loose SDF model with its meshes,
/// a world SDF of two models, and meshes no file references.
void writePybulletLikeFolder(const TempDir& tmp) {
  const std::string cube = objCube("body", 1.0, {0, 0, 0});
  const std::string two_cubes = objCube("a", 1.0, {-1, 0, 0}, 1) + objCube("b", 1.0, {1, 0, 0}, 9);
  tmp.write("pybullet_data/duck_vhacd.urdf", urdfOf("duck.obj", "duck_vhacd.obj"));
  tmp.write("pybullet_data/duck.obj", cube);             // the visual: a closed mesh, it would import
  tmp.write("pybullet_data/duck_vhacd.obj", two_cubes);  // the collision: convex pieces
  tmp.write("pybullet_data/mug.urdf", urdfOf("mug.obj", "mug_col.obj"));
  tmp.write("pybullet_data/mug.obj", cube);
  tmp.write("pybullet_data/mug_col.obj", two_cubes);
  tmp.write("pybullet_data/teddy_vhacd.urdf", urdfOf("teddy2_VHACD_CHs.obj", "teddy2_VHACD_CHs.obj"));
  tmp.write("pybullet_data/teddy2_VHACD_CHs.obj", two_cubes);
  tmp.write("pybullet_data/cube_small.urdf",
            "<robot name='c'><link name='l'><collision><geometry><box size='0.05 0.05 0.05'/></geometry>"
            "</collision></link></robot>");
  tmp.write("pybullet_data/random_urdfs/000/000.urdf", urdfOf("000.obj", "000_coll.obj"));
  tmp.write("pybullet_data/random_urdfs/000/000.obj", cube);
  tmp.write("pybullet_data/random_urdfs/000/000_coll.obj", two_cubes);
  // An SDF outside a Gazebo model folder (no model.config), its meshes in a subfolder.
  tmp.write("pybullet_data/kiva_shelf/model.sdf",
            "<sdf version='1.6'><model name='shelf'><link name='base'>"
            "<visual name='v'><geometry><mesh><uri>meshes/shelf.obj</uri><scale>0.05 0.05 0.05</scale></mesh>"
            "</geometry></visual><collision name='c'><geometry><mesh><uri>meshes/shelf_col.obj</uri>"
            "<scale>0.05 0.05 0.05</scale></mesh></geometry></collision></link></model></sdf>");
  tmp.write("pybullet_data/kiva_shelf/meshes/shelf.obj", cube);
  tmp.write("pybullet_data/kiva_shelf/meshes/shelf_col.obj", two_cubes);
  // A world of two models: not one item (rejected), and its mesh is not an item either.
  tmp.write("pybullet_data/stadium.sdf",
            "<sdf version='1.6'><world name='w'><model name='a'><link name='l'><collision name='c'><geometry>"
            "<mesh><uri>stadium.obj</uri></mesh></geometry></collision></link></model>"
            "<model name='b'><link name='l'><collision name='c'><geometry><box><size>1 1 1</size></box>"
            "</geometry></collision></link></model></world></sdf>");
  tmp.write("pybullet_data/stadium.obj", cube);
  // Meshes no URDF or SDF references: items of their own.
  tmp.write("pybullet_data/block.obj", cube);
  tmp.write("pybullet_data/random_urdfs/000/spare.obj", cube);
}

TEST(ReferencedMeshes, PybulletLikeFolderImportsEachObjectOnce) {
  TempDir tmp;
  writePybulletLikeFolder(tmp);
  ImportOptions options;
  options.scale = 0.05;
  const Catalog catalog = importCatalogDir(tmp.path() / "pybullet_data", options);
  EXPECT_EQ(itemNames(catalog), (std::vector<std::string>{
                                    "pybullet_data/block",
                                    "pybullet_data/cube_small",
                                    "pybullet_data/duck_vhacd",
                                    "pybullet_data/kiva_shelf/model",
                                    "pybullet_data/mug",
                                    "pybullet_data/random_urdfs/000",
                                    "pybullet_data/random_urdfs/000/spare",
                                    "pybullet_data/teddy_vhacd",
                                }));
  ASSERT_EQ(catalog.rejected.size(), 1u);
  EXPECT_EQ(catalog.rejected[0].name, "pybullet_data/stadium");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "stadium.sdf");

  // duck_vhacd: physics from the two collision pieces, the renderer draws duck.obj.
  const ItemModel& duck = catalog.items[2];
  ASSERT_EQ(duck.parts.size(), 2u);
  EXPECT_EQ(duck.mass_source, "urdf");
  EXPECT_EQ(duck.visual_mesh.triangles.size(), 12u);
  EXPECT_TRUE(duck.bounds().sizes().isApprox(Eigen::Vector3d(0.15, 0.05, 0.05), 1e-12)) << duck.bounds().sizes();
  // The loose SDF's item: its collision mesh's two pieces.
  EXPECT_EQ(catalog.items[3].parts.size(), 2u);
  EXPECT_EQ(catalog.items[3].visual_mesh.triangles.size(), 12u);
}

TEST(ReferencedMeshes, UnreadableSdfStillClaimsTheMeshesItNames) {
  TempDir tmp;
  tmp.write("set/lamp.sdf", "<sdf version='1.6'><model name='lamp'><link name='l'><visual name='v'><geometry><mesh>"
                            "<uri>lamp.obj</uri></mesh></geometry></visual>");  // cut short: malformed XML
  tmp.write("set/lamp.obj", objCube("lamp", 1.0, {0, 0, 0}));
  tmp.write("set/other.obj", objCube("other", 1.0, {0, 0, 0}));
  const Catalog catalog = importCatalogDir(tmp.path() / "set");
  EXPECT_EQ(itemNames(catalog), std::vector<std::string>{"set/other"});
  ASSERT_EQ(catalog.rejected.size(), 1u);
  EXPECT_EQ(catalog.rejected[0].name, "set/lamp");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "malformed XML");
  // A folder of SDFs alone is a catalog folder too.
  tmp.write("only_sdf/ball.sdf", "<sdf version='1.6'><model name='ball'><link name='l'><collision name='c'>"
                                 "<geometry><sphere><radius>0.02</radius></sphere></geometry></collision></link>"
                                 "</model></sdf>");
  EXPECT_EQ(itemNames(importCatalogDir(tmp.path() / "only_sdf")), std::vector<std::string>{"only_sdf/ball"});
  tmp.write("empty/readme.txt", "nothing");
  EXPECT_CONTAINS(catchMessage([&] { importCatalogDir(tmp.path() / "empty"); }), "no URDF and no SDF");
}

}  // namespace
}  // namespace deepbin
