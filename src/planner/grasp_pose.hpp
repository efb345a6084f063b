// Item-frame grasps placed in the crate frame as gripper poses: the top-down 4-DOF form
// (jaw axis nearly horizontal, vertical approach) and tilted approaches (the approach axis
// turned about the jaw axis, within a cone around straight down).
#pragma once

#include "graspdb/grasp.hpp"
#include "mdp/pile_types.hpp"

#include <Eigen/Geometry>
#include <cstddef>
#include <optional>
#include <vector>

namespace deepbin {

/// A grasp placed in the crate frame: the gripper pose and its 4-DOF summary.
struct PlacedGrasp {
  double x_m = 0.0, y_m = 0.0;   // grasp centre, crate frame
  double theta_rad = 0.0;        // jaw (closing) axis angle about z, in (-pi/2, pi/2]
  double depth_m = 0.0;          // grasp centre height z, crate frame
  double tilt_rad = 0.0;         // angle between the world jaw axis and the horizontal plane
  double closing_width_m = 0.0;  // distance between the jaws where they stop (the contacts)
  double p_grasp = 0.0;
  /// World from gripper frame (gripper.hpp: x jaw axis, z approach axis pointing up, away
  /// from the item). Top-down: the rotation about z by theta_rad.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double approach_tilt_rad = 0.0;  // angle between the approach axis and straight down
};

/// Wraps an angle to (-pi/2, pi/2]: the two jaws are symmetric, so theta and theta + pi
/// are the same gripper pose. Throws std::invalid_argument for a non-finite angle.
double wrapJawAngle(double theta_rad);

/// The grasp in the world for an item at `pose`: centre = pose * center_m, axis rotated by
/// the orientation, approached straight down. Returns nullopt when the world axis is tilted
/// more than `max_tilt_rad` from horizontal (not usable by a top-down gripper); the jaws
/// then close horizontally over the axis' horizontal projection. Throws
/// std::invalid_argument for a grasp with a non-finite or zero axis.
std::optional<PlacedGrasp> toTopDownGrasp(const Grasp& grasp, const ItemPose& pose, double max_tilt_rad);
/// toTopDownGrasp(...).has_value(), without placing the grasp (the same test, the same throws).
bool hasTopDownGrasp(const Grasp& grasp, const ItemPose& pose, double max_tilt_rad);

/// Tilted approaches of the grasp: the jaws close exactly along the world grasp axis a and
/// the approach axis z is perpendicular to it, z = cos(phi) u + sin(phi) (a x u), u the
/// direction closest to straight up that is perpendicular to a. With the axis' elevation e,
/// the approach tilt t satisfies cos t = cos(phi) cos e. For each level t_k = k
/// max_approach_tilt_rad / tilt_levels (k = 1 .. tilt_levels) with t_k >= e both signs of
/// phi are returned, and phi = 0 (t = e) when e exceeds `top_down_max_axis_tilt_rad` (no
/// top-down form exists) and e <= max_approach_tilt_rad; ordered by increasing tilt, the
/// phi > 0 one first. Empty when max_approach_tilt_rad is 0. Throws as toTopDownGrasp.
std::vector<PlacedGrasp> tiltedGrasps(const Grasp& grasp, const ItemPose& pose, double max_approach_tilt_rad,
                                      int tilt_levels, double top_down_max_axis_tilt_rad);
/// The same poses appended to `out` (no allocation once `out` has grown); returns how many.
std::size_t appendTiltedGrasps(const Grasp& grasp, const ItemPose& pose, double max_approach_tilt_rad, int tilt_levels,
                               double top_down_max_axis_tilt_rad, std::vector<PlacedGrasp>& out);
/// !tiltedGrasps(...).empty(), without placing the poses (the same tests, the same throws).
bool hasTiltedGrasp(const Grasp& grasp, const ItemPose& pose, double max_approach_tilt_rad, int tilt_levels,
                    double top_down_max_axis_tilt_rad);
/// hasTopDownGrasp(grasp, pose, top_down_max_axis_tilt_rad) || hasTiltedGrasp(...), the
/// grasp's world axis computed once (what the planner asks of every grasp of every item).
bool hasGraspPose(const Grasp& grasp, const ItemPose& pose, double top_down_max_axis_tilt_rad, double max_approach_tilt_rad,
                  int tilt_levels);

/// The grasp as the simulator's action (kind Grasp): 4-DOF summary, orientation and opening.
GraspAction toGraspAction(const PlacedGrasp& grasp, int item_id);

}  // namespace deepbin
