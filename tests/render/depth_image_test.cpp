// Depth images of small inline piles from the overhead depth camera: the floor reads the
// camera height, a box's top its height minus the box's top, nothing drawn reads 0, the image
// is oriented as projectToPixel says, and the marks of a snapshot are left out.
#include "catalog/primitive_parts.hpp"
#include "render/pile_scene.hpp"

#include <gtest/gtest.h>

namespace deepbin::render {
namespace {

Catalog boxCatalog() {
  Catalog catalog;
  catalog.items.push_back(assembleItem("box_4x3x2", "box", {makeBoxPart({0.04, 0.03, 0.02})}, 500.0, {0.5f, 0.5f, 0.5f}));
  return catalog;
}

float depthAt(const DepthImage& image, const Camera& camera, const Eigen::Vector3d& point_m) {
  const Eigen::Vector2d px = projectToPixel(camera, image.width, image.height, point_m);
  const int x = static_cast<int>(px.x()), y = static_cast<int>(px.y());
  EXPECT_TRUE(x >= 0 && x < image.width && y >= 0 && y < image.height) << px.transpose();
  return image.depth_m[static_cast<std::size_t>(y) * image.width + x];
}

TEST(DepthImage, FloorAndBoxTopReadTheirHeightsBelowTheCamera) {
  const Catalog catalog = boxCatalog();
  const CrateConfig crate;
  PileRenderer renderer(catalog, crate, ParallelJawGripper{}, 96, 96);
  const Camera camera = overheadDepthCamera(crate, 0.5);
  PileState pile;
  ItemPose box;
  box.item_id = 0;
  box.position_m = {0.03, -0.035, 0.01};  // resting on the floor: its top at z = 0.02
  pile.items.push_back(box);
  const DepthImage depth = renderer.renderDepth(pile, camera);
  ASSERT_EQ(depth.width, 96);
  ASSERT_EQ(depth.height, 96);
  ASSERT_EQ(depth.depth_m.size(), 96u * 96u);
  EXPECT_NEAR(depthAt(depth, camera, {0.03, -0.035, 0.02}), 0.5 - 0.02, 1e-4);
  EXPECT_NEAR(depthAt(depth, camera, {-0.04, 0.04, 0.0}), 0.5, 1e-4);  // bare floor
  // The wall tops (z = crate height) at the rim, and nothing beyond it in the image corners.
  EXPECT_NEAR(depthAt(depth, camera, {crate.inner_size_m / 2 + crate.wall_m / 2, 0.0, crate.inner_size_m}),
              0.5 - crate.inner_size_m, 1e-4);
  EXPECT_EQ(depth.depth_m[0], 0.0f);
  // Image right is +x, image up is +y: the box (at +x, -y) is in the lower right quarter, and
  // its mirror images are bare floor.
  const Eigen::Vector2d px = projectToPixel(camera, 96, 96, {0.03, -0.035, 0.02});
  EXPECT_GT(px.x(), 48);
  EXPECT_GT(px.y(), 48);
  EXPECT_NEAR(depthAt(depth, camera, {-0.03, -0.035, 0.0}), 0.5, 1e-4);
  EXPECT_NEAR(depthAt(depth, camera, {0.03, 0.035, 0.0}), 0.5, 1e-4);
}

TEST(DepthImage, EmptyCrateIsTheFloorNothingIsZeroAndBadCameraHeightsAreRefused) {
  const Catalog catalog = boxCatalog();
  const CrateConfig crate;
  PileRenderer renderer(catalog, crate, ParallelJawGripper{}, 32, 32);
  const Camera camera = overheadDepthCamera(crate);
  const DepthImage depth = renderer.renderDepth(PileState{}, camera);
  EXPECT_NEAR(depth.depth_m[16 * 32 + 16], camera.eye_m.z(), 1e-4);
  Camera up = camera;  // looking away from the crate: nothing drawn anywhere
  up.target_m = {0.0, 0.0, 1.0};
  up.up = {0.0, 1.0, 0.0};
  const DepthImage nothing = renderer.renderDepth(PileState{}, up);
  for (float d : nothing.depth_m) ASSERT_EQ(d, 0.0f);
  EXPECT_THROW(overheadDepthCamera(crate, 0.1), std::invalid_argument);  // inside the crate
}

}  // namespace
}  // namespace deepbin::render
