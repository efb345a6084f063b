// Properties of rendered pile images on small inline scenes: size, background, crate and
// item colours where they must be, orientation of the top view, jaws, a tilted gripper and
// a push with its arrow, failure and fell-out marks; PNG round trip and contact sheet layout.
#include "catalog/primitive_parts.hpp"
#include "render/pile_scene.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <unistd.h>

namespace deepbin::render {
namespace {

Catalog boxCatalog() {
  Catalog catalog;
  catalog.items.push_back(assembleItem("cube_4cm", "box", {makeBoxPart({0.04, 0.04, 0.04})}, 500.0, {0.5f, 0.5f, 0.5f}));
  catalog.items.push_back(assembleItem("cube_3cm", "box", {makeBoxPart({0.03, 0.03, 0.03})}, 500.0, {0.5f, 0.5f, 0.5f}));
  return catalog;
}

PileState pileWith(int item_id, const Eigen::Vector3d& position_m) {
  PileState pile;
  ItemPose pose;
  pose.item_id = item_id;
  pose.position_m = position_m;
  pile.items.push_back(pose);
  return pile;
}

Rgb8 toRgb8(const Eigen::Vector3f& c) {
  return {static_cast<std::uint8_t>(std::lround(c.x() * 255)), static_cast<std::uint8_t>(std::lround(c.y() * 255)),
          static_cast<std::uint8_t>(std::lround(c.z() * 255))};
}

::testing::AssertionResult near(Rgb8 actual, Rgb8 expected, int tolerance = 2) {
  for (int k = 0; k < 3; ++k) {
    if (std::abs(int(actual[k]) - int(expected[k])) > tolerance) {
      return ::testing::AssertionFailure() << "colour (" << int(actual[0]) << ", " << int(actual[1]) << ", "
                                           << int(actual[2]) << ") is not (" << int(expected[0]) << ", "
                                           << int(expected[1]) << ", " << int(expected[2]) << ")";
    }
  }
  return ::testing::AssertionSuccess();
}

Rgb8 pixelAt(const Image& image, const Camera& camera, const Eigen::Vector3d& point) {
  const Eigen::Vector2d px = projectToPixel(camera, image.width, image.height, point);
  return image.at(static_cast<int>(px.x()), static_cast<int>(px.y()));
}

class RenderImageTest : public ::testing::Test {
 protected:
  Catalog catalog_ = boxCatalog();
  CrateConfig crate_;
  PileRenderer renderer_{catalog_, crate_, ParallelJawGripper{}};
  Lighting lighting_;
  Camera top_ = cameraFor(CameraView::Top, crate_);
  Rgb8 itemTop(int id) const { return toRgb8(litColor(lighting_, itemColor(id), Eigen::Vector3d::UnitZ())); }
  Rgb8 floorColor() const { return toRgb8(litColor(lighting_, colors::kFloor, Eigen::Vector3d::UnitZ())); }
};

TEST_F(RenderImageTest, TopViewPutsColoursWhereTheyBelongWithPlusXRightAndPlusYUp) {
  const Image image = renderer_.render(pileWith(0, {0.04, 0.0, 0.02}), {}, CameraView::Top);
  ASSERT_EQ(image.width, 640);
  ASSERT_EQ(image.height, 480);
  const Rgb8 background = toRgb8(Scene{}.background_rgb);
  EXPECT_TRUE(near(image.at(3, 3), background));
  EXPECT_TRUE(near(image.at(636, 476), background));
  // The cube's top face at +x, the bare floor at the mirrored -x position.
  EXPECT_TRUE(near(pixelAt(image, top_, {0.04, 0.0, 0.04}), itemTop(0)));
  EXPECT_TRUE(near(pixelAt(image, top_, {-0.04, 0.0, 0.0}), floorColor()));
  const Eigen::Vector2d item_px = projectToPixel(top_, 640, 480, {0.04, 0.0, 0.04});
  EXPECT_GT(item_px.x(), 320 + 40);  // right of the centre
  EXPECT_NEAR(item_px.y(), 240, 2);
  // Top of the +x wall (2 mm thick, 15 cm high).
  const double wall_x = crate_.inner_size_m / 2 + crate_.wall_m / 2;
  EXPECT_TRUE(near(pixelAt(image, top_, {wall_x, 0.0, crate_.inner_size_m}),
                   toRgb8(litColor(lighting_, colors::kWall, Eigen::Vector3d::UnitZ()))));
  // Rows are not upside down: an item at +y appears in the upper half of the image.
  const Image up = renderer_.render(pileWith(1, {0.0, 0.045, 0.015}), {}, CameraView::Top);
  const Eigen::Vector2d up_px = projectToPixel(top_, 640, 480, {0.0, 0.045, 0.03});
  EXPECT_LT(up_px.y(), 240 - 40);
  EXPECT_TRUE(near(up.at(static_cast<int>(up_px.x()), static_cast<int>(up_px.y())), itemTop(1)));
  EXPECT_TRUE(near(pixelAt(up, top_, {0.0, -0.045, 0.0}), floorColor()));
}

TEST_F(RenderImageTest, ObliqueViewShowsTheItemAndTheCrate) {
  const Image image = renderer_.render(pileWith(0, {0.0, 0.0, 0.02}), {}, CameraView::Oblique);
  const Camera oblique = cameraFor(CameraView::Oblique, crate_);
  EXPECT_TRUE(near(pixelAt(image, oblique, {0.0, 0.0, 0.04}), itemTop(0)));
  EXPECT_TRUE(near(pixelAt(image, oblique, {-0.05, 0.05, 0.0}), floorColor()));
  EXPECT_TRUE(near(image.at(3, 3), toRgb8(Scene{}.background_rgb)));
}

TEST_F(RenderImageTest, JawsAreDrawnAtTheGraspAndFailedGraspsAreMarkedRed) {
  GraspAction grasp;
  grasp.kind = GraspAction::Kind::Grasp;
  grasp.item_id = 0;
  grasp.x_m = -0.03;
  grasp.y_m = 0.02;
  grasp.theta_rad = 0.0;
  grasp.depth_m = 0.03;
  SnapshotMarks marks;
  marks.target_item_id = 0;
  marks.grasp = grasp;
  const PileState pile = pileWith(0, {-0.03, 0.02, 0.02});
  const ParallelJawGripper gripper;
  // Top of the +x finger: x = +(opening + thickness) / 2 in the gripper frame.
  const Eigen::Vector3d finger_top(grasp.x_m + (gripper.max_opening_m + gripper.finger_thickness_m) / 2, grasp.y_m,
                                   grasp.depth_m + gripper.finger_length_m + gripper.palm_height_m);
  const Image ok = renderer_.render(pile, marks, CameraView::Top);
  EXPECT_TRUE(near(pixelAt(ok, top_, finger_top), toRgb8(litColor(lighting_, colors::kJaws, Eigen::Vector3d::UnitZ()))));
  EXPECT_FALSE(near(ok.at(1, 1), colors::kFailedBorder));
  marks.grasp_failed = true;
  const Image failed = renderer_.render(pile, marks, CameraView::Top);
  EXPECT_TRUE(near(pixelAt(failed, top_, finger_top),
                   toRgb8(litColor(lighting_, colors::kFailedJaws, Eigen::Vector3d::UnitZ()))));
  EXPECT_TRUE(near(failed.at(1, 1), colors::kFailedBorder, 0));
  EXPECT_TRUE(near(failed.at(638, 240), colors::kFailedBorder, 0));
}

// Whether `pixel` is `color` under some lighting of a flat face (ambient .. ambient +
// diffuse): how a gripper face looks whatever its tilt.
bool isShadeOf(Rgb8 pixel, const Eigen::Vector3f& color, const Lighting& lighting = {}) {
  const Eigen::Vector3f p(pixel[0] / 255.0f, pixel[1] / 255.0f, pixel[2] / 255.0f);
  const float shade = p.dot(color) / color.squaredNorm();
  if (shade < lighting.ambient - 0.02f || shade > lighting.ambient + lighting.diffuse + 0.02f) return false;
  return ((p - shade * color).cwiseAbs().maxCoeff()) <= 3.0f / 255.0f;
}

TEST_F(RenderImageTest, TiltedGraspDrawsTheGripperAlongItsApproachNotStraightAbove) {
  const ParallelJawGripper gripper;
  const double tilt_rad = 0.6;  // ~34 degrees from vertical, the approach leaning towards +x
  GraspAction grasp;
  grasp.kind = GraspAction::Kind::Grasp;
  grasp.item_id = 1;
  grasp.x_m = 0.0;
  grasp.y_m = 0.0;
  grasp.depth_m = 0.02;
  grasp.theta_rad = 0.5 * EIGEN_PI;
  grasp.opening_m = 0.03;  // the 3 cm cube's width: fingers at y = +-(0.03 + 0.006) / 2
  // Jaw axis (gripper x) along world y; approach axis (gripper z) tilted from +z towards +x.
  const Eigen::Quaterniond top_down(Eigen::AngleAxisd(0.5 * EIGEN_PI, Eigen::Vector3d::UnitZ()));
  grasp.gripper_orientation = Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitY()) * top_down;
  SnapshotMarks marks;  // no target highlight: its white edges cross the cube's centre
  marks.grasp = grasp;
  const PileState pile = pileWith(1, {0.0, 0.0, 0.015});
  const Image tilted = renderer_.render(pile, marks, CameraView::Top);

  const Eigen::Isometry3d pose = gripperPose(grasp);
  const Eigen::Vector3d axis = pose.linear() * Eigen::Vector3d::UnitZ();
  ASSERT_GT(axis.x(), 0.5);  // the wrist leans towards +x
  // Along the tilted approach axis above the palm (the wrist stub), the gripper colour.
  const double wrist_bottom = gripper.finger_length_m + gripper.palm_height_m;
  int on_axis = 0, mirrored = 0, samples = 0;
  for (double t = wrist_bottom + 0.01; t < wrist_bottom + gripper.wrist_length_m - 0.01; t += 0.01) {
    ++samples;
    on_axis += isShadeOf(pixelAt(tilted, top_, pose * Eigen::Vector3d(0, 0, t)), colors::kJaws);
    // The mirror image of the axis (tilted towards -x) stays free of the gripper.
    const Eigen::Vector3d mirror(-axis.x() * t, axis.y() * t, axis.z() * t);
    mirrored += isShadeOf(pixelAt(tilted, top_, pose.translation() + mirror), colors::kJaws);
  }
  EXPECT_EQ(on_axis, samples) << "wrist pixels along the tilted approach";
  EXPECT_EQ(mirrored, 0) << "gripper pixels on the side the approach does not tilt to";
  // The fingers are at the given opening, on either side of the cube.
  const double finger_y = (grasp.opening_m + gripper.finger_thickness_m) / 2;
  for (double side : {-1.0, 1.0}) {
    EXPECT_TRUE(isShadeOf(pixelAt(tilted, top_, pose * Eigen::Vector3d(side * finger_y, 0, 0.002)), colors::kJaws))
        << "finger at " << side;
  }
  // Straight above the grasp the cube's top shows: nothing of the gripper is there.
  EXPECT_TRUE(near(pixelAt(tilted, top_, {0.0, 0.0, 0.03}), itemTop(1)));

  // The same grasp top-down covers that spot with the palm and wrist: the test can tell.
  marks.grasp->gripper_orientation = top_down;
  const Image vertical = renderer_.render(pile, marks, CameraView::Top);
  EXPECT_TRUE(isShadeOf(pixelAt(vertical, top_, {0.0, 0.0, 0.03}), colors::kJaws));
  EXPECT_FALSE(isShadeOf(pixelAt(vertical, top_, pose * Eigen::Vector3d(0, 0, wrist_bottom + 0.1)), colors::kJaws));
}

TEST_F(RenderImageTest, PushDrawsTheClosedGripperAtTheStartAndAnArrowOfThePush) {
  const ParallelJawGripper gripper;
  GraspAction push;
  push.kind = GraspAction::Kind::Push;
  push.item_id = 0;
  push.x_m = -0.03;  // beside the cube (x 0.0 .. 0.04), fingertips 1 cm above the floor
  push.y_m = 0.0;
  push.depth_m = 0.01;
  push.gripper_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * EIGEN_PI, Eigen::Vector3d::UnitZ()));
  push.push_direction = Eigen::Vector3d(1.0, 0.0, 0.0);
  push.push_length_m = 0.06;
  SnapshotMarks marks;
  marks.target_item_id = 0;
  marks.grasp = push;
  const PileState pile = pileWith(0, {0.02, 0.0, 0.02});
  const Image image = renderer_.render(pile, marks, CameraView::Top);
  const Rgb8 arrow = toRgb8(litColor(lighting_, colors::kPushArrow, Eigen::Vector3d::UnitZ()));
  const Rgb8 jaws_top = toRgb8(litColor(lighting_, colors::kJaws, Eigen::Vector3d::UnitZ()));
  const Eigen::Vector3d start(push.x_m, push.y_m, push.depth_m);
  const Eigen::Vector3d d = push.push_direction;
  // The arrow runs from the start over the cube to the end of the push, drawn over it.
  EXPECT_TRUE(near(pixelAt(image, top_, start + 0.5 * push.push_length_m * d), arrow));
  EXPECT_TRUE(near(pixelAt(image, top_, start + 0.9 * push.push_length_m * d), arrow));  // the head
  EXPECT_FALSE(near(pixelAt(image, top_, start + (push.push_length_m + 0.01) * d), arrow));  // ends there
  EXPECT_FALSE(near(pixelAt(image, top_, start - 0.03 * d), arrow));                         // one way
  EXPECT_TRUE(near(pixelAt(image, top_, start + 0.75 * push.push_length_m * d), arrow));
  EXPECT_TRUE(near(pixelAt(image, top_, start + 0.75 * push.push_length_m * d + Eigen::Vector3d(0, 0.01, 0.03)),
                   itemTop(0)));  // a thin arrow: the cube's top beside it
  // The closed gripper at the start: the palm (7 cm along the jaw axis, world y) over it.
  const double palm_top = push.depth_m + gripper.finger_length_m + gripper.palm_height_m;
  EXPECT_TRUE(near(pixelAt(image, top_, start + Eigen::Vector3d(0, 0.03, palm_top)), jaws_top));
  // Closed, as the simulator's pusher (collisionBoxes(0)); the palm hides the fingers from above.
  EXPECT_EQ(drawnOpening(push, gripper), 0.0);
  // A grasp draws no arrow.
  marks.grasp->kind = GraspAction::Kind::Grasp;
  marks.grasp->push_length_m = 0.0;
  const Image grasp_image = renderer_.render(pile, marks, CameraView::Top);
  EXPECT_FALSE(near(pixelAt(grasp_image, top_, start + 0.5 * 0.06 * d), arrow));
}

TEST(GripperPoseTest, OrientationIsUsedAndFourDofActionsFallBackToTheta) {
  GraspAction a;
  a.x_m = 0.01;
  a.y_m = 0.02;
  a.depth_m = 0.03;
  a.theta_rad = 0.4;  // orientation left at identity: a 4-DOF action, posed by theta
  EXPECT_TRUE(gripperPose(a).linear().isApprox(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix()));
  EXPECT_EQ(gripperPose(a).translation(), Eigen::Vector3d(0.01, 0.02, 0.03));
  a.gripper_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(gripperPose(a).linear().isApprox(a.gripper_orientation.toRotationMatrix()));
  a.gripper_orientation.coeffs() *= 2.0;  // not unit: normalised
  EXPECT_TRUE(gripperPose(a).linear().isApprox(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()).toRotationMatrix()));
  a.gripper_orientation = Eigen::Quaterniond(0, 0, 0, 0);
  EXPECT_THROW(gripperPose(a), std::invalid_argument);
  a.gripper_orientation = Eigen::Quaterniond(std::nan(""), 0, 0, 0);
  EXPECT_THROW(gripperPose(a), std::invalid_argument);
  const ParallelJawGripper gripper;
  a.opening_m = 0.02;
  EXPECT_EQ(drawnOpening(a, gripper), 0.02);
  a.opening_m = 0.0;  // not given: fully open
  EXPECT_EQ(drawnOpening(a, gripper), gripper.max_opening_m);
  a.opening_m = 0.2;
  EXPECT_EQ(drawnOpening(a, gripper), gripper.max_opening_m);
}

TEST_F(RenderImageTest, ItemsThatFellOutAreRedAndRemovedItemsAreGone) {
  StepResult result;
  result.removed_ids = {1};
  result.fell_out_ids = {0};
  PileState before = pileWith(0, {0.04, 0.0, 0.02});
  before.items.push_back(pileWith(1, {-0.04, 0.0, 0.015}).items[0]);
  const PileState after = pileWithout(before, result);
  EXPECT_TRUE(after.items.empty());
  EXPECT_EQ(after.step_index, before.step_index + 1);
  SnapshotMarks marks;
  marks.fell_out.push_back(before.items[0]);
  const Image image = renderer_.render(after, marks, CameraView::Top);
  EXPECT_TRUE(near(pixelAt(image, top_, {0.04, 0.0, 0.04}),
                   toRgb8(litColor(lighting_, colors::kFellOut, Eigen::Vector3d::UnitZ()))));
  EXPECT_TRUE(near(pixelAt(image, top_, {-0.04, 0.0, 0.0}), floorColor()));
}

TEST(OffscreenRendererTest, WorksWithoutADisplay) {
  ::unsetenv("DISPLAY");
  ::unsetenv("WAYLAND_DISPLAY");
  OffscreenRenderer renderer(64, 48);
  EXPECT_NE(renderer.rendererName(), "(null)");
  Scene scene;
  scene.background_rgb = {0.2f, 0.4f, 0.6f};
  const Image image = renderer.render(scene);
  EXPECT_EQ(image.width, 64);
  EXPECT_EQ(image.height, 48);
  EXPECT_TRUE(near(image.at(10, 40), toRgb8(scene.background_rgb)));
}

TEST(ItemColorTest, NeighbouringIdsGetDistinctNonRedColours) {
  for (int id = 0; id < 64; ++id) {
    const Eigen::Vector3f c = itemColor(id);
    EXPECT_FALSE(c.x() > 0.8f && c.y() < 0.45f && c.z() < 0.45f) << "id " << id << " looks red";
    for (int other = id + 1; other < std::min(id + 10, 64); ++other) {
      EXPECT_GT((c - itemColor(other)).norm(), 0.05f) << "ids " << id << " and " << other;
    }
  }
}

TEST(ImageTest, PngRoundTripAndContactSheetLayout) {
  Image image(7, 5, {10, 20, 30});
  image.set(6, 4, {200, 100, 50});
  const auto path = std::filesystem::temp_directory_path() / ("deepbin_png_" + std::to_string(::getpid()) + ".png");
  writePng(path, image);
  const Image back = readPng(path);
  std::filesystem::remove(path);
  EXPECT_TRUE(back == image);
  EXPECT_THROW(readPng(path), ImageError);

  const Image sheet = contactSheet({image, image, image}, 2, 1, {255, 255, 255});
  EXPECT_EQ(sheet.width, 2 * 7 + 3);
  EXPECT_EQ(sheet.height, 2 * 5 + 3);
  EXPECT_TRUE(near(sheet.at(1, 1), {10, 20, 30}, 0));
  EXPECT_TRUE(near(sheet.at(1 + 6, 1 + 4), {200, 100, 50}, 0));
  EXPECT_TRUE(near(sheet.at(sheet.width - 2, sheet.height - 2), {255, 255, 255}, 0));  // empty 4th cell
  const Image half = downscale(Image(8, 6, {40, 80, 120}), 2);
  EXPECT_EQ(half.width, 4);
  EXPECT_EQ(half.height, 3);
  EXPECT_TRUE(near(half.at(3, 2), {40, 80, 120}, 0));
}

}  // namespace
}  // namespace deepbin::render
