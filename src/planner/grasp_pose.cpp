// Gripper poses (top-down and tilted) from item-frame grasps and item poses.
#include "planner/grasp_pose.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace deepbin {

double wrapJawAngle(double theta_rad) {
  if (!std::isfinite(theta_rad)) {
    std::ostringstream message;
    message << "wrapJawAngle: theta_rad is not finite (" << theta_rad << ")";
    throw std::invalid_argument(message.str());
  }
  // Bring into (-pi, pi], then fold by pi into (-pi/2, pi/2].
  double t = std::remainder(theta_rad, 2.0 * M_PI);  // [-pi, pi]
  if (t <= -M_PI_2) t += M_PI;
  if (t > M_PI_2) t -= M_PI;
  return t;
}

namespace {

/// The grasp axis in the crate frame (unit), checked as toTopDownGrasp documents.
Eigen::Vector3d worldAxis(const Grasp& grasp, const ItemPose& pose, const char* caller) {
  const double axis_norm = grasp.axis.norm();
  if (!std::isfinite(axis_norm) || axis_norm < 1e-9 || !grasp.center_m.allFinite()) {
    std::ostringstream message;
    message << caller << ": grasp on item " << pose.item_id << " has an unusable axis (" << grasp.axis.transpose()
            << ") or centre (" << grasp.center_m.transpose() << ")";
    throw std::invalid_argument(message.str());
  }
  return pose.orientation.normalized() * (grasp.axis / axis_norm);
}

/// The world axis' angle above the horizontal plane [rad] (toTopDownGrasp's filter).
double topDownAxisTilt(const Eigen::Vector3d& axis_world) {
  return std::atan2(std::abs(axis_world.z()), std::hypot(axis_world.x(), axis_world.y()));
}

/// What the tilted approaches of one grasp are built from: the axis pointing level or down
/// (a), its elevation (e) and the direction closest to straight up perpendicular to it (u).
struct TiltFrame {
  Eigen::Vector3d a, u;
  double elevation = 0.0;
};

/// The frame of the world axis, or nullopt when it has no tilted approach within the cone
/// (the cone itself checked by the caller).
std::optional<TiltFrame> tiltFrameOfAxis(const Eigen::Vector3d& axis_world, double max_approach_tilt_rad) {
  TiltFrame f;
  f.a = axis_world;
  if (f.a.z() > 0.0) f.a = -f.a;  // the jaws are symmetric: let the axis point level or down
  f.elevation = std::asin(std::min(1.0, std::abs(f.a.z())));
  if (f.elevation > max_approach_tilt_rad) return std::nullopt;
  f.u = Eigen::Vector3d::UnitZ() - f.a.z() * f.a;
  if (f.u.norm() < 1e-9) return std::nullopt;  // vertical axis: no approach within the cone
  f.u.normalize();
  return f;
}

/// The frame, or nullopt when the grasp has no tilted approach within the cone.
std::optional<TiltFrame> tiltFrame(const Grasp& grasp, const ItemPose& pose, double max_approach_tilt_rad, int tilt_levels) {
  if (!(max_approach_tilt_rad > 0.0) || tilt_levels < 1) return std::nullopt;
  return tiltFrameOfAxis(worldAxis(grasp, pose, "tiltedGrasps"), max_approach_tilt_rad);
}

/// Whether appendTiltedGrasps places a pose in this frame: phi = 0 when no top-down form
/// exists, or a level above the elevation.
bool placesTiltedPose(const TiltFrame& f, double max_approach_tilt_rad, int tilt_levels, double top_down_max_axis_tilt_rad) {
  if (f.elevation > top_down_max_axis_tilt_rad) return true;
  for (int k = 1; k <= tilt_levels; ++k) {
    if (max_approach_tilt_rad * k / tilt_levels > f.elevation) return true;
  }
  return false;
}

}  // namespace

bool hasTopDownGrasp(const Grasp& grasp, const ItemPose& pose, double max_tilt_rad) {
  return topDownAxisTilt(worldAxis(grasp, pose, "toTopDownGrasp")) <= max_tilt_rad;
}


std::optional<PlacedGrasp> toTopDownGrasp(const Grasp& grasp, const ItemPose& pose, double max_tilt_rad) {
  const Eigen::Vector3d axis_world = worldAxis(grasp, pose, "toTopDownGrasp");
  const double horizontal = std::hypot(axis_world.x(), axis_world.y());
  const double tilt = topDownAxisTilt(axis_world);
  if (tilt > max_tilt_rad) return std::nullopt;
  const Eigen::Vector3d centre_world = pose.position_m + pose.orientation.normalized() * grasp.center_m;
  PlacedGrasp out;
  out.x_m = centre_world.x();
  out.y_m = centre_world.y();
  out.depth_m = centre_world.z();
  out.theta_rad = wrapJawAngle(std::atan2(axis_world.y(), axis_world.x()));
  out.tilt_rad = tilt;
  out.closing_width_m = grasp.width_m * horizontal;
  out.p_grasp = grasp.p_grasp;
  out.rotation = Eigen::AngleAxisd(out.theta_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return out;
}

bool hasTiltedGrasp(const Grasp& grasp, const ItemPose& pose, double max_approach_tilt_rad, int tilt_levels,
                    double top_down_max_axis_tilt_rad) {
  const std::optional<TiltFrame> f = tiltFrame(grasp, pose, max_approach_tilt_rad, tilt_levels);
  return f && placesTiltedPose(*f, max_approach_tilt_rad, tilt_levels, top_down_max_axis_tilt_rad);
}

bool hasGraspPose(const Grasp& grasp, const ItemPose& pose, double top_down_max_axis_tilt_rad, double max_approach_tilt_rad,
                  int tilt_levels) {
  const Eigen::Vector3d axis_world = worldAxis(grasp, pose, "hasGraspPose");
  if (topDownAxisTilt(axis_world) <= top_down_max_axis_tilt_rad) return true;
  if (!(max_approach_tilt_rad > 0.0) || tilt_levels < 1) return false;
  const std::optional<TiltFrame> f = tiltFrameOfAxis(axis_world, max_approach_tilt_rad);
  return f && placesTiltedPose(*f, max_approach_tilt_rad, tilt_levels, top_down_max_axis_tilt_rad);
}

std::size_t appendTiltedGrasps(const Grasp& grasp, const ItemPose& pose, double max_approach_tilt_rad, int tilt_levels,
                               double top_down_max_axis_tilt_rad, std::vector<PlacedGrasp>& out) {
  const std::size_t before = out.size();
  const std::optional<TiltFrame> f = tiltFrame(grasp, pose, max_approach_tilt_rad, tilt_levels);
  if (!f) return 0;
  const Eigen::Vector3d& a = f->a;
  const Eigen::Vector3d& u = f->u;
  const double elevation = f->elevation;
  const Eigen::Vector3d v = a.cross(u);
  const Eigen::Vector3d centre = pose.position_m + pose.orientation.normalized() * grasp.center_m;
  const double theta = wrapJawAngle(std::atan2(a.y(), a.x()));

  auto place = [&](double phi) {
    const Eigen::Vector3d z = std::cos(phi) * u + std::sin(phi) * v;
    PlacedGrasp& g = out.emplace_back();
    g.x_m = centre.x();
    g.y_m = centre.y();
    g.depth_m = centre.z();
    g.theta_rad = theta;
    g.tilt_rad = elevation;
    g.closing_width_m = grasp.width_m;
    g.p_grasp = grasp.p_grasp;
    g.rotation.col(0) = a;
    g.rotation.col(2) = z;
    g.rotation.col(1) = z.cross(a);
    g.approach_tilt_rad = std::acos(std::clamp(z.z(), -1.0, 1.0));
  };
  if (elevation > top_down_max_axis_tilt_rad) place(0.0);
  const double cos_e = std::cos(elevation);
  for (int k = 1; k <= tilt_levels; ++k) {
    const double t = max_approach_tilt_rad * k / tilt_levels;
    if (t <= elevation) continue;
    const double phi = std::acos(std::clamp(std::cos(t) / cos_e, -1.0, 1.0));
    place(phi);
    place(-phi);
  }
  return out.size() - before;
}

std::vector<PlacedGrasp> tiltedGrasps(const Grasp& grasp, const ItemPose& pose, double max_approach_tilt_rad,
                                      int tilt_levels, double top_down_max_axis_tilt_rad) {
  std::vector<PlacedGrasp> out;
  appendTiltedGrasps(grasp, pose, max_approach_tilt_rad, tilt_levels, top_down_max_axis_tilt_rad, out);
  return out;
}

GraspAction toGraspAction(const PlacedGrasp& grasp, int item_id) {
  GraspAction action;
  action.kind = GraspAction::Kind::Grasp;
  action.item_id = item_id;
  action.x_m = grasp.x_m;
  action.y_m = grasp.y_m;
  action.theta_rad = grasp.theta_rad;
  action.depth_m = grasp.depth_m;
  action.p_grasp = grasp.p_grasp;
  action.gripper_orientation = Eigen::Quaterniond(grasp.rotation).normalized();
  action.opening_m = grasp.closing_width_m;
  return action;
}

}  // namespace deepbin
