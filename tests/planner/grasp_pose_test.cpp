// Tests of the top-down 4-DOF conversion: angle wrapping, the jaw-axis tilt filter, the
// world position/angle/depth of a grasp on a rotated, translated item, and the planner's
// cheap "has a pose" filters against the poses themselves.
#include "planner/grasp_pose.hpp"

#include "planner/planner_scenes.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <vector>

namespace deepbin {
namespace {

using test::centredGrasp;
using test::degrees;
using test::poseAt;

TEST(WrapJawAngle, FoldsIntoHalfOpenInterval) {
  EXPECT_NEAR(wrapJawAngle(0.3), 0.3, 1e-12);
  EXPECT_NEAR(wrapJawAngle(0.3 + M_PI), 0.3, 1e-12);
  EXPECT_NEAR(wrapJawAngle(0.3 - M_PI), 0.3, 1e-12);
  EXPECT_NEAR(wrapJawAngle(degrees(100)), degrees(-80), 1e-12);
  EXPECT_NEAR(wrapJawAngle(M_PI_2), M_PI_2, 1e-12);
  EXPECT_NEAR(wrapJawAngle(-M_PI_2), M_PI_2, 1e-12);  // -pi/2 is the same pose as +pi/2
  EXPECT_NEAR(wrapJawAngle(7 * M_PI + 0.1), 0.1, 1e-9);
  for (double t = -10.0; t < 10.0; t += 0.37) {
    const double w = wrapJawAngle(t);
    EXPECT_GT(w, -M_PI_2);
    EXPECT_LE(w, M_PI_2);
    EXPECT_NEAR(std::remainder(t - w, M_PI), 0.0, 1e-9) << t;
  }
  EXPECT_THROW(wrapJawAngle(std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
}

TEST(PlacedGrasp, TiltFilterKeepsNearlyHorizontalAxesOnly) {
  const Grasp along_x = centredGrasp(Eigen::Vector3d::UnitX(), 0.03, 0.5);
  const double limit = degrees(15);
  for (double tilt_deg : {0.0, 5.0, 14.9, 15.1, 30.0, 90.0}) {
    // Rotating the item about y tilts its x axis by the same angle out of the horizontal plane.
    const ItemPose pose = poseAt(0, Eigen::Vector3d(0, 0, 0.05),
                                 Eigen::Quaterniond(Eigen::AngleAxisd(degrees(tilt_deg), Eigen::Vector3d::UnitY())));
    const auto g = toTopDownGrasp(along_x, pose, limit);
    EXPECT_EQ(g.has_value(), tilt_deg <= 15.0) << tilt_deg;
    if (g) {
      EXPECT_NEAR(g->tilt_rad, degrees(tilt_deg), 1e-9);
      EXPECT_NEAR(g->closing_width_m, 0.03 * std::cos(degrees(tilt_deg)), 1e-12);
    }
  }
  // A vertical jaw axis is never usable, and the sign of the tilt does not matter.
  EXPECT_FALSE(toTopDownGrasp(centredGrasp(Eigen::Vector3d::UnitZ(), 0.03, 0.5), poseAt(0, {0, 0, 0}), limit));
  EXPECT_TRUE(toTopDownGrasp(along_x, poseAt(0, {0, 0, 0}, Eigen::Quaterniond(Eigen::AngleAxisd(
                                                                degrees(-10), Eigen::Vector3d::UnitY()))),
                             limit));
}

TEST(PlacedGrasp, FourDofPoseFollowsTheItemPose) {
  // Grasp 1 cm off the centre along item y, jaw axis along item x.
  const Grasp g = centredGrasp(Eigen::Vector3d::UnitX(), 0.02, 0.7, Eigen::Vector3d(0.0, 0.01, 0.0));
  const Eigen::Quaterniond about_z(Eigen::AngleAxisd(degrees(100), Eigen::Vector3d::UnitZ()));
  const ItemPose pose = poseAt(3, Eigen::Vector3d(0.02, -0.03, 0.04), about_z);
  const auto td = toTopDownGrasp(g, pose, degrees(15));
  ASSERT_TRUE(td);
  // Item y after 100 deg about z is (-sin 100, cos 100, 0).
  EXPECT_NEAR(td->x_m, 0.02 - 0.01 * std::sin(degrees(100)), 1e-12);
  EXPECT_NEAR(td->y_m, -0.03 + 0.01 * std::cos(degrees(100)), 1e-12);
  EXPECT_NEAR(td->depth_m, 0.04, 1e-12);
  EXPECT_NEAR(td->theta_rad, degrees(-80), 1e-12);  // 100 deg folded by the jaw symmetry
  EXPECT_NEAR(td->p_grasp, 0.7, 0.0);
  EXPECT_NEAR(td->closing_width_m, 0.02, 1e-12);

  // A general rotation: the depth is the world z of the centre, theta the horizontal axis angle.
  const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())) *
                               Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 1, 0).normalized()));
  const Grasp off = centredGrasp(Eigen::Vector3d(1, 0.2, 0), 0.03, 0.4, Eigen::Vector3d(0.005, -0.004, 0.012));
  const ItemPose p2 = poseAt(1, Eigen::Vector3d(-0.01, 0.02, 0.03), q);
  const auto td2 = toTopDownGrasp(off, p2, degrees(20));
  ASSERT_TRUE(td2);
  const Eigen::Vector3d c = p2.position_m + q * off.center_m;
  const Eigen::Vector3d a = q * off.axis;
  EXPECT_NEAR(td2->x_m, c.x(), 1e-12);
  EXPECT_NEAR(td2->y_m, c.y(), 1e-12);
  EXPECT_NEAR(td2->depth_m, c.z(), 1e-12);
  EXPECT_NEAR(std::remainder(td2->theta_rad - std::atan2(a.y(), a.x()), M_PI), 0.0, 1e-12);
  EXPECT_NEAR(td2->tilt_rad, std::asin(std::abs(a.z())), 1e-12);
}

// The planner lists a grasp as usable by hasTopDownGrasp / hasTiltedGrasp and places its
// poses only when it tries it: the filters must agree with the poses exactly, also for axes
// right at the filters' angles.
TEST(PlacedGrasp, PoseFiltersAgreeWithThePlacedPoses) {
  std::mt19937_64 rng(20261217);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int top_down = 0, tilted = 0, neither = 0;
  std::vector<PlacedGrasp> appended(2);  // appending keeps what is already there
  for (int n = 0; n < 4000; ++n) {
    Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
    if (n % 4 == 0) {  // an elevation exactly at 15 or 30 deg (or at 7.5, 22.5, 45)
      const double elevation = degrees(7.5 * (1 + n / 4 % 6));
      const double azimuth = 2 * M_PI * unit(rng);
      axis = Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                             std::sin(elevation));
    }
    const Grasp grasp = centredGrasp(axis, 0.03, 0.7, Eigen::Vector3d(0.001 * (n % 7), 0.002, -0.003));
    const Eigen::Quaterniond q =
        n % 4 == 0 ? Eigen::Quaterniond::Identity()
                   : Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized();
    const ItemPose pose = poseAt(0, {0.01, -0.02, 0.04}, q);
    const double max_tilt = degrees(15), cone = degrees(n % 3 == 0 ? 0 : 30);
    const int levels = 1 + n % 2;
    const bool has_top_down = toTopDownGrasp(grasp, pose, max_tilt).has_value();
    const std::vector<PlacedGrasp> poses = tiltedGrasps(grasp, pose, cone, levels, max_tilt);
    EXPECT_EQ(hasTopDownGrasp(grasp, pose, max_tilt), has_top_down) << n;
    EXPECT_EQ(hasTiltedGrasp(grasp, pose, cone, levels, max_tilt), !poses.empty()) << n;
    EXPECT_EQ(hasGraspPose(grasp, pose, max_tilt, cone, levels), has_top_down || !poses.empty()) << n;
    appended.resize(2);
    ASSERT_EQ(appendTiltedGrasps(grasp, pose, cone, levels, max_tilt, appended), poses.size()) << n;
    for (std::size_t k = 0; k < poses.size(); ++k) {
      EXPECT_EQ(appended[2 + k].rotation, poses[k].rotation) << n;
      EXPECT_EQ(appended[2 + k].approach_tilt_rad, poses[k].approach_tilt_rad) << n;
      EXPECT_EQ(appended[2 + k].theta_rad, poses[k].theta_rad) << n;
    }
    top_down += has_top_down;
    tilted += !has_top_down && !poses.empty();
    neither += !has_top_down && poses.empty();
  }
  // All three cases occur, so the comparisons above covered each.
  EXPECT_GT(top_down, 200);
  EXPECT_GT(tilted, 200);
  EXPECT_GT(neither, 200);
}

TEST(PlacedGrasp, RejectsADegenerateAxis) {
  Grasp g = centredGrasp(Eigen::Vector3d::UnitX(), 0.02, 0.5);
  g.axis = Eigen::Vector3d::Zero();
  EXPECT_THROW(toTopDownGrasp(g, poseAt(0, {0, 0, 0}), degrees(15)), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
