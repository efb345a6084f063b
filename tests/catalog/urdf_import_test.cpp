// Tests of URDF import on URDFs written here: links composed through fixed joints into one
// item (vertex positions, mass and inertia checked by hand), primitives, visual vs collision
// geometry, package:// and relative paths, mass fallbacks, catalog folders and clear errors.
#include "catalog/catalog.hpp"
#include "catalog/test_files.hpp"
#include "catalog/urdf_import.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace fs = std::filesystem;

namespace deepbin {
namespace {

using test::TempDir;
using test::catchMessage;
using test::objCube;

constexpr double kPi = 3.14159265358979323846;

/// OBJ text of an axis-aligned box with half extents `half` centred at the origin, 12 triangles.
std::string objBox(const Eigen::Vector3d& half, bool drop_last_triangle = false) {
  std::ostringstream out;
  out << "o box\n";
  for (int i = 0; i < 8; ++i) {
    out << "v " << (i & 1 ? 1 : -1) * half.x() << " " << (i & 2 ? 1 : -1) * half.y() << " "
        << (i & 4 ? 1 : -1) * half.z() << "\n";
  }
  const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                            {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  for (int f = 0; f < (drop_last_triangle ? 11 : 12); ++f) {
    out << "f " << faces[f][0] + 1 << " " << faces[f][1] + 1 << " " << faces[f][2] + 1 << "\n";
  }
  return out.str();
}

/// The 8 corners of a box with half extents `half` (item axes) centred at `center`.
std::vector<Eigen::Vector3d> corners(const Eigen::Vector3d& center, const Eigen::Vector3d& half) {
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < 8; ++i) {
    out.push_back(center + Eigen::Vector3d((i & 1 ? 1 : -1) * half.x(), (i & 2 ? 1 : -1) * half.y(),
                                           (i & 4 ? 1 : -1) * half.z()));
  }
  return out;
}

/// True when every point of `expected` is within `tolerance` of a vertex of `hull` and the counts match.
bool sameVertexSet(const ConvexPolyhedron& hull, const std::vector<Eigen::Vector3d>& expected, double tolerance) {
  if (hull.vertices.size() != expected.size()) return false;
  for (const auto& e : expected) {
    const bool found = std::any_of(hull.vertices.begin(), hull.vertices.end(),
                                   [&](const Eigen::Vector3d& v) { return (v - e).norm() < tolerance; });
    if (!found) return false;
  }
  return true;
}

Eigen::Matrix3d diagonal(double a, double b, double c) { return Eigen::Vector3d(a, b, c).asDiagonal(); }

// Three links, each its own OBJ (a 2 x 1 x 1 cm box, mesh units cm, scale 0.01), joined by
// fixed joints with offsets and a quarter turn, with a geometry origin on the tip:
//   base: box at the root origin, axes as the root;
//   mid:  joint base->mid xyz (0.1 0 0) rpy (0 0 pi/2): centre (0.1, 0, 0), its x along root y;
//   tip:  joint mid->tip xyz (0 0.05 0): frame at (0.1, 0, 0) + Rz(90)(0, 0.05, 0) = (0.05, 0, 0),
//         turned as mid; collision origin xyz (0.01 0 0) -> centre (0.05, 0.01, 0).
const char* kThreeLinkUrdf = R"(<?xml version="1.0"?>
<robot name="chain">
  <link name="base">
    <inertial><origin xyz="0.001 0 0"/><mass value="0.003"/>
      <inertia ixx="5e-8" iyy="1.25e-7" izz="1.25e-7" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><mesh filename="meshes/base.obj" scale="0.01 0.01 0.01"/></geometry></collision>
  </link>
  <link name="mid">
    <inertial><mass value="0.002"/>
      <inertia ixx="3.3e-8" iyy="8.3e-8" izz="8.3e-8" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><mesh filename="meshes/mid.obj" scale="0.01"/></geometry></collision>
  </link>
  <link name="tip">
    <inertial><origin xyz="0.01 0 0"/><mass value="0.001"/>
      <inertia ixx="1.6e-8" iyy="4.1e-8" izz="4.2e-8" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.01 0 0"/><geometry><mesh filename="meshes/tip.obj" scale="0.01 0.01 0.01"/></geometry></collision>
  </link>
  <joint name="base_to_mid" type="fixed"><parent link="base"/><child link="mid"/>
    <origin xyz="0.1 0 0" rpy="0 0 1.5707963267948966"/></joint>
  <joint name="mid_to_tip" type="fixed"><parent link="mid"/><child link="tip"/>
    <origin xyz="0 0.05 0"/></joint>
</robot>
)";

void writeThreeLinkSet(const TempDir& tmp, const std::string& folder) {
  const std::string box = objBox({1.0, 0.5, 0.5});
  tmp.write(folder + "/meshes/base.obj", box);
  tmp.write(folder + "/meshes/mid.obj", box);
  tmp.write(folder + "/meshes/tip.obj", box);
  tmp.write(folder + "/chain.urdf", kThreeLinkUrdf);
}

TEST(UrdfMultiLink, FixedJointsPlaceThePartsAndComposeMassAndInertia) {
  TempDir tmp;
  writeThreeLinkSet(tmp, "set");
  const ItemModel item = importUrdfItem(tmp.path() / "set" / "chain.urdf");
  EXPECT_EQ(item.name, "chain");
  EXPECT_EQ(item.mass_source, "urdf");
  EXPECT_TRUE(item.warnings.empty()) << item.warnings.front();
  ASSERT_EQ(item.parts.size(), 3u);

  // Composed by hand: masses at their inertial origins in the root frame.
  const double m[3] = {0.003, 0.002, 0.001};
  const Eigen::Vector3d c[3] = {{0.001, 0, 0}, {0.1, 0, 0}, {0.05, 0.01, 0}};
  const Eigen::Vector3d com = (m[0] * c[0] + m[1] * c[1] + m[2] * c[2]) / 0.006;
  EXPECT_NEAR(com.x(), 0.0421666666666667, 1e-12);
  EXPECT_NEAR(com.y(), 0.0016666666666667, 1e-12);
  // A quarter turn about z swaps the x and y moments of mid and tip.
  const Eigen::Matrix3d inertia_in_root[3] = {diagonal(5e-8, 1.25e-7, 1.25e-7), diagonal(8.3e-8, 3.3e-8, 8.3e-8),
                                              diagonal(4.1e-8, 1.6e-8, 4.2e-8)};
  Eigen::Matrix3d expected_inertia = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d d = c[i] - com;
    expected_inertia += inertia_in_root[i] + m[i] * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
  }
  EXPECT_NEAR(item.mass.mass_kg, 0.006, 1e-15);
  EXPECT_TRUE(item.mass.inertia_about_com.isApprox(expected_inertia, 1e-9))
      << item.mass.inertia_about_com << "\nexpected\n" << expected_inertia;
  EXPECT_NEAR(item.mass.inertia_about_com(0, 1), expected_inertia(0, 1), 1e-15);  // the off-diagonal term
  EXPECT_GT(std::abs(expected_inertia(0, 1)), 1e-9);  // (it is not zero: the check above could fail)

  // Vertices in the item frame (origin at the composed centre of mass).
  const Eigen::Vector3d along_x(0.01, 0.005, 0.005), along_y(0.005, 0.01, 0.005);
  EXPECT_TRUE(sameVertexSet(item.parts[0].hull, corners(Eigen::Vector3d(0, 0, 0) - com, along_x), 1e-12));
  EXPECT_TRUE(sameVertexSet(item.parts[1].hull, corners(Eigen::Vector3d(0.1, 0, 0) - com, along_y), 1e-12));
  EXPECT_TRUE(sameVertexSet(item.parts[2].hull, corners(Eigen::Vector3d(0.05, 0.01, 0) - com, along_y), 1e-12));
  for (const auto& part : item.parts) {
    EXPECT_EQ(part.shape, ItemPart::Shape::Convex);
    EXPECT_TRUE(part.pose_in_item.matrix().isIdentity());
  }
  // No <visual>: the collision meshes serve as the visual mesh.
  EXPECT_EQ(item.visual_mesh.triangles.size(), 36u);
  EXPECT_TRUE(item.visual_mesh.bounds().isApprox(item.bounds(), 1e-12));
}

TEST(UrdfMultiLink, CatalogFolderGivesOneItemAndNoPieceOfItsOwn) {
  TempDir tmp;
  writeThreeLinkSet(tmp, "objects/chain");
  tmp.write("objects/loose.obj", objCube("loose", 1.0, {0, 0, 0}));  // no URDF references it
  const Catalog catalog = importCatalogDir(tmp.path() / "objects");
  ASSERT_EQ(catalog.items.size(), 2u) << (catalog.rejected.empty() ? "" : catalog.rejected[0].reason);
  EXPECT_EQ(catalog.items[0].name, "objects/chain");
  EXPECT_EQ(catalog.items[0].parts.size(), 3u);
  EXPECT_EQ(catalog.items[1].name, "objects/loose");
  EXPECT_TRUE(catalog.rejected.empty());
}

TEST(UrdfMass, NegativeMassFallsBackToDensityWithAWarning) {
  TempDir tmp;
  const auto urdf = [&](const std::string& file, const std::string& mass) {
    return tmp.write(file, "<robot name='r'><link name='body'><inertial><mass value='" + mass +
                               "'/></inertial><collision><geometry><box size='0.02 0.02 0.02'/></geometry>"
                               "</collision></link></robot>");
  };
  ImportOptions options;
  options.density_kg_m3 = 700.0;
  const double density_mass = 700.0 * 8e-6;
  for (const std::string bad : {"-0.5", "0", "nan", "inf"}) {
    const ItemModel item = importUrdfItem(urdf("bad.urdf", bad), options);
    EXPECT_NEAR(item.mass.mass_kg, density_mass, 1e-15) << bad;
    EXPECT_EQ(item.mass_source, "density (fallback)") << bad;
    ASSERT_EQ(item.warnings.size(), 1u) << bad;
    EXPECT_CONTAINS(item.warnings[0], "item 'bad'");
    EXPECT_CONTAINS(item.warnings[0], "link 'body'");
    EXPECT_CONTAINS(item.warnings[0], "<mass value> " + bad);
  }
  // Positive but absurd for 8 cm^3: 1000 kg (1.25e8 kg/m^3) and 1 mg (0.125 kg/m^3).
  for (const std::string absurd : {"1000", "1e-06"}) {
    const ItemModel item = importUrdfItem(urdf("absurd.urdf", absurd), options);
    EXPECT_NEAR(item.mass.mass_kg, density_mass, 1e-15) << absurd;
    ASSERT_EQ(item.warnings.size(), 1u) << absurd;
    EXPECT_CONTAINS(item.warnings[0], "item 'absurd'");
    EXPECT_CONTAINS(item.warnings[0], "link 'body' " + absurd + " kg");
    EXPECT_CONTAINS(item.warnings[0], "outside [10, 20000]");
  }
  const ItemModel plausible = importUrdfItem(urdf("fine.urdf", "0.008"), options);  // 1000 kg/m^3
  EXPECT_EQ(plausible.mass.mass_kg, 0.008);
  EXPECT_EQ(plausible.mass_source, "urdf");
  EXPECT_TRUE(plausible.warnings.empty());
  // mass_from = density ignores even a plausible URDF mass.
  options.mass_from = MassFrom::Density;
  const ItemModel by_density = importUrdfItem(urdf("fine.urdf", "0.008"), options);
  EXPECT_NEAR(by_density.mass.mass_kg, density_mass, 1e-15);
  EXPECT_EQ(by_density.mass_source, "density");
}

TEST(UrdfMass, ImplausibleInertiaIsReplacedByTheGeometrysWithAWarning) {
  TempDir tmp;
  // 2 cm cube of 8 g: its own inertia is 8e-3 * 4e-4 / 6 = 5.33e-7; 1 kg m^2 is impossible.
  const fs::path file = tmp.write("cube.urdf",
                                  "<robot name='r'><link name='body'><inertial><mass value='0.008'/>"
                                  "<inertia ixx='1' iyy='1' izz='1'/></inertial><collision><geometry>"
                                  "<box size='0.02 0.02 0.02'/></geometry></collision></link></robot>");
  const ItemModel item = importUrdfItem(file);
  EXPECT_EQ(item.mass.mass_kg, 0.008);
  EXPECT_NEAR(item.mass.inertia_about_com(0, 0), 0.008 * 4e-4 / 6.0, 1e-15);
  ASSERT_EQ(item.warnings.size(), 1u);
  EXPECT_CONTAINS(item.warnings[0], "link 'body'");
  EXPECT_CONTAINS(item.warnings[0], "too large for the geometry");
}

TEST(UrdfPrimitives, BoxCylinderAndSphereBecomeExactParts) {
  TempDir tmp;
  tmp.write("prims/block.urdf",
            "<robot name='block'><link name='l'><collision><geometry><box size='0.05 0.04 0.03'/></geometry>"
            "</collision></link></robot>");
  tmp.write("prims/sphere_small.urdf",
            "<robot name='s'><link name='l'><contact><lateral_friction value='0.8'/></contact><collision>"
            "<geometry><sphere radius='0.03'/></geometry></collision></link></robot>");
  // A cylinder (axis along z) turned to lie along y, raised 5 cm on a box base.
  tmp.write("prims/lamp.urdf",
            "<robot name='lamp'><link name='l'>"
            "<collision><geometry><box size='0.04 0.04 0.02'/></geometry></collision>"
            "<collision><origin xyz='0 0 0.05' rpy='1.5707963267948966 0 0'/>"
            "<geometry><cylinder radius='0.01' length='0.06'/></geometry></collision></link></robot>");
  ImportOptions options;
  options.density_kg_m3 = 1000.0;
  const Catalog catalog = importCatalogDir(tmp.path() / "prims", options);  // no mesh file at all
  ASSERT_EQ(catalog.items.size(), 3u);
  ASSERT_TRUE(catalog.rejected.empty());

  const ItemModel& block = catalog.items[0];
  EXPECT_EQ(block.name, "prims/block");
  ASSERT_EQ(block.parts.size(), 1u);
  EXPECT_EQ(block.parts[0].shape, ItemPart::Shape::Box);
  EXPECT_TRUE(block.parts[0].box_size_m.isApprox(Eigen::Vector3d(0.05, 0.04, 0.03)));
  EXPECT_NEAR(block.mass.mass_kg, 1000.0 * 0.05 * 0.04 * 0.03, 1e-15);
  EXPECT_TRUE(block.bounds().sizes().isApprox(Eigen::Vector3d(0.05, 0.04, 0.03), 1e-12));
  EXPECT_FALSE(block.visual_mesh.empty());  // drawn as its faceted hull

  const ItemModel& lamp = catalog.items[1];
  ASSERT_EQ(lamp.parts.size(), 2u);
  EXPECT_EQ(lamp.parts[1].shape, ItemPart::Shape::Cylinder);
  EXPECT_EQ(lamp.parts[1].radius_m, 0.01);
  EXPECT_EQ(lamp.parts[1].length_m, 0.06);
  // The cylinder's axis (its part z) lies along the item's -y after roll pi/2.
  EXPECT_TRUE((lamp.parts[1].pose_in_item.linear() * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitY(), 1e-12));
  const double box_mass = 1000.0 * 0.04 * 0.04 * 0.02, cylinder_mass = 1000.0 * kPi * 1e-4 * 0.06;
  EXPECT_NEAR(lamp.mass.mass_kg, box_mass + cylinder_mass, 1e-12);
  const double com_z = cylinder_mass * 0.05 / (box_mass + cylinder_mass);
  EXPECT_NEAR(lamp.parts[0].pose_in_item.translation().z(), -com_z, 1e-12);
  EXPECT_NEAR(lamp.parts[1].pose_in_item.translation().z(), 0.05 - com_z, 1e-12);
  EXPECT_NEAR(lamp.bounds().sizes().y(), 0.06, 1e-12);

  const ItemModel& sphere = catalog.items[2];
  EXPECT_EQ(sphere.name, "prims/sphere_small");
  ASSERT_EQ(sphere.parts.size(), 1u);
  EXPECT_EQ(sphere.parts[0].shape, ItemPart::Shape::Sphere);
  EXPECT_NEAR(sphere.mass.mass_kg, 1000.0 * 4.0 / 3.0 * kPi * 2.7e-5, 1e-12);
  EXPECT_NEAR(sphere.mass.inertia_about_com(2, 2), 0.4 * sphere.mass.mass_kg * 9e-4, 1e-15);
  EXPECT_EQ(sphere.friction, 0.8);
}

TEST(UrdfPrimitives, RollPitchYawIsRollThenPitchThenYawAboutFixedAxes) {
  TempDir tmp;
  // R = Rz(yaw) Ry(pitch) Rx(roll) with roll = yaw = pi/2: the box's x goes to the item's y,
  // its y to z, its z to x (the other order, Rx Rz, would send x to z).
  const fs::path file = tmp.write("turned.urdf",
                                  "<robot name='t'><link name='l'><collision>"
                                  "<origin rpy='1.5707963267948966 0 1.5707963267948966'/>"
                                  "<geometry><box size='0.03 0.02 0.01'/></geometry></collision></link></robot>");
  const ItemModel item = importUrdfItem(file);
  EXPECT_TRUE(item.bounds().sizes().isApprox(Eigen::Vector3d(0.01, 0.03, 0.02), 1e-12)) << item.bounds().sizes();
}

TEST(UrdfVisualAndCollision, RendererGetsTheVisualMeshPhysicsTheCollisionOne) {
  TempDir tmp;
  // Like pybullet_data's mug: a non-manifold visual mesh and a collision mesh of two pieces.
  tmp.write("mugs/mug.obj", objBox({2.0, 2.0, 2.0}, /*drop_last_triangle=*/true));
  tmp.write("mugs/mug_col.obj", objCube("a", 1.0, {-1, 0, 0}, 1) + objCube("b", 1.0, {1, 0, 0}, 9));
  tmp.write("mugs/mug.urdf",
            "<robot name='mug'><material name='blue'><color rgba='0 0 1 1'/></material><link name='base'>"
            "<inertial><mass value='0.002'/></inertial>"
            "<visual><geometry><mesh filename='mug.obj' scale='0.01 0.01 0.01'/></geometry>"
            "<material name='blue'/></visual>"
            "<collision><geometry><mesh filename='mug_col.obj' scale='0.01 0.01 0.01'/></geometry></collision>"
            "</link></robot>");
  const Catalog catalog = importCatalogDir(tmp.path() / "mugs");
  ASSERT_TRUE(catalog.rejected.empty()) << catalog.rejected[0].reason;
  ASSERT_EQ(catalog.items.size(), 1u);  // mug_col.obj and mug.obj are not items of their own
  const ItemModel& mug = catalog.items[0];
  EXPECT_EQ(mug.name, "mugs/mug");
  ASSERT_EQ(mug.parts.size(), 2u);  // physics: the two collision cubes
  EXPECT_TRUE(mug.bounds().sizes().isApprox(Eigen::Vector3d(0.03, 0.01, 0.01), 1e-12));
  EXPECT_EQ(mug.visual_mesh.triangles.size(), 11u);  // rendering: the open visual mesh
  EXPECT_TRUE(mug.visual_mesh.bounds().sizes().isApprox(Eigen::Vector3d(0.04, 0.04, 0.04), 1e-12));
  EXPECT_TRUE(mug.color_rgb.isApprox(Eigen::Vector3f(0, 0, 1)));  // the robot-level material
  EXPECT_EQ(mug.mass.mass_kg, 0.002);

  // A non-manifold collision mesh is still refused, naming the URDF, the link and the mesh.
  tmp.write("bad/thing.obj", objBox({1.0, 1.0, 1.0}, true));
  tmp.write("bad/thing.urdf", "<robot name='t'><link name='shell'><collision><geometry><mesh filename='thing.obj'/>"
                              "</geometry></collision></link></robot>");
  const std::string message = catchMessage([&] { importUrdfItem(tmp.path() / "bad" / "thing.urdf"); });
  EXPECT_CONTAINS(message, "thing.urdf");
  EXPECT_CONTAINS(message, "link 'shell'");
  EXPECT_CONTAINS(message, "thing.obj");
  EXPECT_CONTAINS(message, "non-manifold");
}

TEST(UrdfPaths, PackageAndRelativeMeshPathsResolve) {
  TempDir tmp;
  tmp.write("lib/gizmo/meshes/a.obj", objCube("a", 1.0, {0, 0, 0}));
  tmp.write("lib/gizmo/meshes/b.obj", objCube("b", 1.0, {3, 0, 0}));
  tmp.write("lib/gizmo/urdf/gizmo.urdf",
            "<robot name='gizmo'>"
            "<link name='one'><collision><geometry><mesh filename='package://gizmo/meshes/a.obj' scale='0.01'/>"
            "</geometry></collision></link>"
            "<link name='two'><collision><geometry><mesh filename='../meshes/b.obj' scale='0.01'/>"
            "</geometry></collision></link>"
            "<joint name='j' type='fixed'><parent link='one'/><child link='two'/></joint></robot>");
  const Catalog catalog = importCatalogDir(tmp.path() / "lib");
  ASSERT_TRUE(catalog.rejected.empty()) << catalog.rejected[0].reason;
  ASSERT_EQ(catalog.items.size(), 1u);
  EXPECT_EQ(catalog.items[0].name, "lib/gizmo/urdf/gizmo");
  ASSERT_EQ(catalog.items[0].parts.size(), 2u);
  EXPECT_TRUE(catalog.items[0].bounds().sizes().isApprox(Eigen::Vector3d(0.04, 0.01, 0.01), 1e-12));
}

TEST(UrdfGazebo, ModelConfigNamesTheUrdfOrTheSdfAndTheModelFolderIsOneItem) {
  TempDir tmp;
  tmp.write("models/crate_lid/model.config",
            "<?xml version='1.0'?><model><name>lid</name><sdf version='1.6'>lid.urdf</sdf></model>");
  tmp.write("models/crate_lid/lid.urdf",
            "<robot name='lid'><link name='l'><collision><geometry><mesh filename='model://crate_lid/meshes/lid.obj'"
            " scale='0.01'/></geometry></collision></link></robot>");
  tmp.write("models/crate_lid/meshes/lid.obj", objCube("lid", 2.0, {0, 0, 0}));
  // An SDF model: two links (poses in the model frame) joined by a fixed joint, a mesh and a box.
  tmp.write("models/pot/model.config", "<model><name>pot</name><sdf version='1.6'>model.sdf</sdf></model>");
  tmp.write("models/pot/model.sdf",
            "<sdf version='1.6'><model name='pot'>"
            "<link name='body'><inertial><mass>0.016</mass></inertial>"
            "<collision name='c'><geometry><mesh><uri>model://pot/meshes/pot.obj</uri><scale>0.01 0.01 0.01</scale>"
            "</mesh></geometry><surface><friction><ode><mu>0.6</mu></ode></friction></surface></collision>"
            "<visual name='v'><geometry><mesh><uri>meshes/pot.obj</uri><scale>0.01 0.01 0.01</scale></mesh></geometry>"
            "<material><diffuse>0 1 0 1</diffuse></material></visual></link>"
            "<link name='handle'><pose>0.03 0 0 0 0 1.5707963267948966</pose><inertial><mass>0.004</mass></inertial>"
            "<collision name='c'><pose>0 0.005 0 0 0 0</pose><geometry><box><size>0.02 0.01 0.01</size></box>"
            "</geometry></collision></link>"
            "<joint name='fix' type='fixed'><parent>body</parent><child>handle</child></joint></model></sdf>");
  tmp.write("models/pot/meshes/pot.obj", objCube("pot", 2.0, {0, 0, 0}));
  tmp.write("models/hinge/model.config", "<model><sdf version='1.6'>model.sdf</sdf></model>");
  tmp.write("models/hinge/model.sdf",
            "<sdf version='1.6'><model name='h'><link name='a'><collision name='c'><geometry><sphere><radius>0.01"
            "</radius></sphere></geometry></collision></link><link name='b'><collision name='c'><geometry><sphere>"
            "<radius>0.01</radius></sphere></geometry></collision></link><joint name='door' type='revolute'>"
            "<parent>a</parent><child>b</child></joint></model></sdf>");
  const Catalog catalog = importCatalogDir(tmp.path() / "models");
  ASSERT_EQ(catalog.items.size(), 2u);
  EXPECT_EQ(catalog.items[0].name, "models/crate_lid");
  EXPECT_TRUE(catalog.items[0].bounds().sizes().isApprox(Eigen::Vector3d::Constant(0.02), 1e-12));

  const ItemModel& pot = catalog.items[1];  // pot.obj is part of the model, not an item of its own
  EXPECT_EQ(pot.name, "models/pot");
  ASSERT_EQ(pot.parts.size(), 2u);
  EXPECT_EQ(pot.parts[1].shape, ItemPart::Shape::Box);
  // The handle box: link at x 0.03 turned 90 degrees about z, its collision 5 mm along the
  // link's y = the model's -x: centre (0.025, 0, 0), its 2 cm side along the model's y.
  const double com_x = 0.004 * 0.025 / 0.02;  // the mesh link's centre of mass is at 0
  EXPECT_NEAR(pot.parts[1].pose_in_item.translation().x(), 0.025 - com_x, 1e-12);
  EXPECT_TRUE(pot.bounds().sizes().isApprox(Eigen::Vector3d(0.04, 0.02, 0.02), 1e-12))
      << pot.bounds().sizes().transpose();
  EXPECT_NEAR(pot.mass.mass_kg, 0.02, 1e-15);
  EXPECT_EQ(pot.mass_source, "urdf");
  EXPECT_EQ(pot.friction, 0.6);
  EXPECT_TRUE(pot.color_rgb.isApprox(Eigen::Vector3f(0, 1, 0)));

  ASSERT_EQ(catalog.rejected.size(), 1u);
  EXPECT_EQ(catalog.rejected[0].name, "models/hinge");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "model.sdf");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "joint 'door'");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "'revolute'");
}

TEST(UrdfBesideMesh, AUrdfWithoutGeometryGivesItsMassToTheMeshOfTheSameStem) {
  TempDir tmp;
  tmp.write("old/cube.obj", objCube("cube", 2.0, {0, 0, 0}));  // 2 x 2 x 2 units, 8 cm^3 at scale 0.01
  tmp.write("old/cube.urdf", "<robot><link><contact><lateral_friction value='0.9'/></contact>"
                             "<inertial><mass value='0.004'/></inertial></link></robot>");
  ImportOptions options;
  options.scale = 0.01;
  const Catalog catalog = importCatalogDir(tmp.path() / "old", options);
  ASSERT_TRUE(catalog.rejected.empty()) << catalog.rejected[0].reason;
  ASSERT_EQ(catalog.items.size(), 1u);
  EXPECT_EQ(catalog.items[0].name, "old/cube");
  EXPECT_EQ(catalog.items[0].mass.mass_kg, 0.004);
  EXPECT_EQ(catalog.items[0].mass_source, "urdf");
  EXPECT_EQ(catalog.items[0].friction, 0.9);
  // The same through importItem; an absurd mass there falls back to density too.
  tmp.write("old/cube.urdf", "<robot><link><inertial><mass value='40'/></inertial></link></robot>");
  const ItemModel absurd = importItem(tmp.path() / "old" / "cube.obj", options);
  EXPECT_NEAR(absurd.mass.mass_kg, 500.0 * 8e-6, 1e-15);
  EXPECT_EQ(absurd.mass_source, "density (fallback)");
  ASSERT_EQ(absurd.warnings.size(), 1u);
  EXPECT_CONTAINS(absurd.warnings[0], "URDF mass 40 kg");
}

TEST(UrdfErrors, GeometryTooLargeForNumbersIsAClearError) {
  TempDir tmp;
  const fs::path file = tmp.write("huge.urdf", "<robot name='h'><link name='slab'><collision><geometry>"
                                               "<box size='1e300 1e300 1e300'/></geometry></collision></link></robot>");
  const std::string message = catchMessage([&] { importUrdfItem(file); });
  EXPECT_CONTAINS(message, "huge.urdf");
  EXPECT_CONTAINS(message, "degenerate geometry");
}

TEST(UrdfErrors, MissingMeshNamesTheUrdfTheLinkAndThePath) {
  TempDir tmp;
  const fs::path file = tmp.write("x/thing.urdf",
                                  "<robot name='t'><link name='handle'><collision><geometry>"
                                  "<mesh filename='meshes/none.obj'/></geometry></collision></link></robot>");
  const std::string message = catchMessage([&] { importUrdfItem(file); });
  EXPECT_CONTAINS(message, "thing.urdf");
  EXPECT_CONTAINS(message, "link 'handle'");
  EXPECT_CONTAINS(message, "meshes/none.obj");
  EXPECT_CONTAINS(message, "not found");
  // In a folder: reported by name and left out, the others import.
  tmp.write("x/ok.obj", objCube("ok", 1.0, {0, 0, 0}));
  const Catalog catalog = importCatalogDir(tmp.path() / "x");
  ASSERT_EQ(catalog.items.size(), 1u);
  EXPECT_EQ(catalog.items[0].name, "x/ok");
  ASSERT_EQ(catalog.rejected.size(), 1u);
  EXPECT_EQ(catalog.rejected[0].name, "x/thing");
  EXPECT_CONTAINS(catalog.rejected[0].reason, "meshes/none.obj");
}

TEST(UrdfErrors, MalformedXmlRevoluteJointSeveralRobotsAndBadNumbers) {
  TempDir tmp;
  const fs::path cube = tmp.write("e/cube.obj", objCube("cube", 1.0, {0, 0, 0}));
  const std::string link = "<link name='a'><collision><geometry><mesh filename='cube.obj'/></geometry></collision></link>"
                           "<link name='b'><collision><geometry><box size='1 1 1'/></geometry></collision></link>";
  const fs::path malformed = tmp.write("e/malformed.urdf", "<robot name='m'><link name='a'></robot>");
  std::string message = catchMessage([&] { importUrdfItem(malformed); });
  EXPECT_CONTAINS(message, "malformed.urdf");
  EXPECT_CONTAINS(message, "malformed XML");

  const fs::path revolute = tmp.write("e/hinge.urdf", "<robot name='h'>" + link +
                                                          "<joint name='hinge' type='revolute'><parent link='a'/>"
                                                          "<child link='b'/></joint></robot>");
  message = catchMessage([&] { importUrdfItem(revolute); });
  EXPECT_CONTAINS(message, "hinge.urdf");
  EXPECT_CONTAINS(message, "joint 'hinge'");
  EXPECT_CONTAINS(message, "'revolute'");
  EXPECT_CONTAINS(message, "not a single item");

  const fs::path two = tmp.write("e/two.urdf", "<robot name='a'>" + link.substr(0, link.find("<link name='b'")) +
                                                   "</robot><robot name='b'></robot>");
  message = catchMessage([&] { importUrdfItem(two); });
  EXPECT_CONTAINS(message, "two.urdf");
  EXPECT_CONTAINS(message, "2 <robot> elements");

  const fs::path apart = tmp.write("e/apart.urdf", "<robot name='p'>" + link + "</robot>");
  message = catchMessage([&] { importUrdfItem(apart); });
  EXPECT_CONTAINS(message, "apart.urdf");
  EXPECT_CONTAINS(message, "2 separate bodies");

  const fs::path bad_origin = tmp.write("e/origin.urdf",
                                        "<robot name='o'><link name='rim'><collision><origin xyz='0 zero 0'/>"
                                        "<geometry><box size='1 1 1'/></geometry></collision></link></robot>");
  message = catchMessage([&] { importUrdfItem(bad_origin); });
  EXPECT_CONTAINS(message, "origin.urdf");
  EXPECT_CONTAINS(message, "link 'rim'");
  EXPECT_CONTAINS(message, "<origin xyz>");
  EXPECT_CONTAINS(message, "'zero'");

  const fs::path bad_size = tmp.write("e/size.urdf", "<robot name='s'><link name='lid'><collision><geometry>"
                                                     "<box size='0.1 -0.1 0.1'/></geometry></collision></link></robot>");
  message = catchMessage([&] { importUrdfItem(bad_size); });
  EXPECT_CONTAINS(message, "link 'lid'");
  EXPECT_CONTAINS(message, "<box size> must be positive");

  // In a folder each failing URDF is reported by name; cube.obj, which they reference (the
  // unreadable two.urdf by its text), is not an item of its own.
  const Catalog catalog = importCatalogDir(tmp.path() / "e");
  EXPECT_TRUE(catalog.items.empty());
  EXPECT_EQ(catalog.rejected.size(), 6u);
  for (const auto& rejected : catalog.rejected) EXPECT_NE(rejected.name, "e/cube");
  (void)cube;
}

}  // namespace
}  // namespace deepbin
