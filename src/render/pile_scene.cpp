// Scene building for pile snapshots: crate boxes, item meshes at their poses, the gripper
// (finger and palm boxes, wrist cylinder) at the action's pose, a push's arrow.
#include "render/pile_scene.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include <fmt/format.h>

namespace deepbin::render {

CameraView cameraViewFromString(const std::string& name) {
  if (name == "oblique") return CameraView::Oblique;
  if (name == "top") return CameraView::Top;
  throw std::invalid_argument(fmt::format("camera view '{}' is not one of: oblique, top", name));
}

Camera cameraFor(CameraView view, const CrateConfig& crate) {
  const double s = crate.inner_size_m;
  Camera camera;
  if (view == CameraView::Top) {
    camera.target_m = {0.0, 0.0, 0.0};
    camera.eye_m = {0.0, 0.0, 3.7 * s};
    camera.up = {0.0, 1.0, 0.0};
    camera.vertical_fov_rad = 0.42;
  } else {
    camera.target_m = {0.0, 0.0, 0.2 * s};
    camera.eye_m = camera.target_m + 4.2 * s * Eigen::Vector3d(0.3, -0.45, 1.6).normalized();
    camera.up = {0.0, 0.0, 1.0};
    camera.vertical_fov_rad = 0.6;
  }
  return camera;
}

Camera overheadDepthCamera(const CrateConfig& crate, double height_m) {
  const double half_outer = crate.inner_size_m / 2.0 + crate.wall_m;
  if (!(height_m > crate.inner_size_m + 0.05) || !(height_m < 1.9)) {
    throw std::invalid_argument(fmt::format("overheadDepthCamera: height {} m must be above the crate rim + 5 cm "
                                            "({} m) and below 1.9 m", height_m, crate.inner_size_m + 0.05));
  }
  Camera camera;
  camera.eye_m = {0.0, 0.0, height_m};
  camera.target_m = {0.0, 0.0, 0.0};
  camera.up = {0.0, 1.0, 0.0};
  camera.vertical_fov_rad = 2.0 * std::atan(1.05 * half_outer / (height_m - crate.inner_size_m));  // the rim
  camera.near_m = 0.05;
  camera.far_m = 2.0;
  return camera;
}

TriangleMesh boxMesh(const Eigen::Vector3d& size_m, const Eigen::Vector3d& center_m) {
  TriangleMesh mesh;
  const Eigen::Vector3d h = size_m / 2.0;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.push_back(center_m + Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                                                       (i & 4) ? h.z() : -h.z()));
  }
  // Counter-clockwise seen from outside.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.triangles.emplace_back(q[0], q[1], q[2]);
    mesh.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return mesh;
}

TriangleMesh cylinderMesh(double radius_m, double length_m, const Eigen::Vector3d& center_m, int segments) {
  if (!(radius_m > 0.0) || !(length_m > 0.0) || segments < 3) {
    throw std::invalid_argument(fmt::format("cylinderMesh: radius_m {} and length_m {} must be positive, segments {} >= 3",
                                            radius_m, length_m, segments));
  }
  TriangleMesh mesh;
  const double h = length_m / 2.0;
  for (int i = 0; i < segments; ++i) {
    const double a = 2.0 * EIGEN_PI * i / segments;
    const Eigen::Vector3d rim(radius_m * std::cos(a), radius_m * std::sin(a), 0.0);
    mesh.vertices.push_back(center_m + rim - Eigen::Vector3d(0, 0, h));  // 2i: bottom
    mesh.vertices.push_back(center_m + rim + Eigen::Vector3d(0, 0, h));  // 2i + 1: top
  }
  const int bottom = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back(center_m - Eigen::Vector3d(0, 0, h));
  mesh.vertices.push_back(center_m + Eigen::Vector3d(0, 0, h));
  for (int i = 0; i < segments; ++i) {
    const int j = (i + 1) % segments;
    mesh.triangles.emplace_back(2 * i, 2 * j, 2 * j + 1);  // side, counter-clockwise from outside
    mesh.triangles.emplace_back(2 * i, 2 * j + 1, 2 * i + 1);
    mesh.triangles.emplace_back(bottom, 2 * j, 2 * i);
    mesh.triangles.emplace_back(bottom + 1, 2 * i + 1, 2 * j + 1);
  }
  return mesh;
}

TriangleMesh flatArrowMesh(double length_m, double shaft_width_m, double head_length_m, double head_width_m) {
  if (!(length_m > 0.0) || !std::isfinite(length_m) || !(shaft_width_m > 0.0) || !(head_length_m > 0.0) ||
      !(head_width_m > 0.0)) {
    throw std::invalid_argument(fmt::format("flatArrowMesh: length_m {}, shaft_width_m {}, head_length_m {} and "
                                            "head_width_m {} must be positive and finite",
                                            length_m, shaft_width_m, head_length_m, head_width_m));
  }
  TriangleMesh mesh;
  const double head = std::min(head_length_m, length_m);
  const double neck = length_m - head;
  if (neck > 0.0) {
    const double w = shaft_width_m / 2.0;
    mesh.vertices = {{0, -w, 0}, {neck, -w, 0}, {neck, w, 0}, {0, w, 0}};
    mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  }
  const int base = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back({neck, -head_width_m / 2.0, 0});
  mesh.vertices.push_back({length_m, 0, 0});
  mesh.vertices.push_back({neck, head_width_m / 2.0, 0});
  mesh.triangles.emplace_back(base, base + 1, base + 2);
  return mesh;
}

Eigen::Isometry3d gripperPose(const GraspAction& action) {
  const Eigen::Vector3d tip(action.x_m, action.y_m, action.depth_m);
  const Eigen::Quaterniond& q = action.gripper_orientation;
  if (!tip.allFinite() || !q.coeffs().allFinite() || !(q.norm() > 1e-9)) {
    throw std::invalid_argument(fmt::format(
        "gripperPose: action on item {} has fingertip centre ({}, {}, {}) and gripper_orientation (w {}, x {}, y {}, "
        "z {}); both must be finite and the quaternion non-zero",
        action.item_id, tip.x(), tip.y(), tip.z(), q.w(), q.x(), q.y(), q.z()));
  }
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = tip;
  const bool default_orientation = q.w() == 1.0 && q.x() == 0.0 && q.y() == 0.0 && q.z() == 0.0;
  if (default_orientation && action.theta_rad != 0.0 && std::isfinite(action.theta_rad)) {
    pose.linear() = Eigen::AngleAxisd(action.theta_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  } else {
    pose.linear() = q.normalized().toRotationMatrix();
  }
  return pose;
}

double drawnOpening(const GraspAction& action, const ParallelJawGripper& gripper) {
  if (action.kind == GraspAction::Kind::Push) return 0.0;
  if (!(action.opening_m > 0.0)) return gripper.max_opening_m;
  return std::min(action.opening_m, gripper.max_opening_m);
}

Eigen::Vector3f itemColor(int item_id) {
  const double golden = 0.6180339887498949;
  const double frac = std::fmod(static_cast<double>(std::max(item_id, 0)) * golden, 1.0);
  const double hue = 0.08 + 0.84 * frac;  // skip the reds at both ends
  const double s = 0.6, v = 0.9;
  const double h6 = hue * 6.0;
  const int sector = static_cast<int>(std::floor(h6)) % 6;
  const double f = h6 - std::floor(h6);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = v, g = t, b = p;
  switch (sector) {
    case 0: r = v; g = t; b = p; break;
    case 1: r = q; g = v; b = p; break;
    case 2: r = p; g = v; b = t; break;
    case 3: r = p; g = q; b = v; break;
    case 4: r = t; g = p; b = v; break;
    default: r = v; g = p; b = q; break;
  }
  return {static_cast<float>(r), static_cast<float>(g), static_cast<float>(b)};
}

PileRenderer::PileRenderer(const Catalog& catalog, const CrateConfig& crate, const ParallelJawGripper& gripper,
                           int width_px, int height_px)
    : catalog_(catalog), crate_(crate), gripper_(gripper), renderer_(width_px, height_px) {
  gripper_.validate();
  const double s = crate.inner_size_m, w = crate.wall_m, outer = s + 2 * w;
  crate_meshes_.push_back(boxMesh({outer, outer, w}, {0, 0, -w / 2}));                       // floor
  crate_meshes_.push_back(boxMesh({w, outer, s + w}, {(s + w) / 2, 0, (s - w) / 2}));        // +x wall
  crate_meshes_.push_back(boxMesh({w, outer, s + w}, {-(s + w) / 2, 0, (s - w) / 2}));       // -x wall
  crate_meshes_.push_back(boxMesh({s, w, s + w}, {0, (s + w) / 2, (s - w) / 2}));            // +y wall
  crate_meshes_.push_back(boxMesh({s, w, s + w}, {0, -(s + w) / 2, (s - w) / 2}));           // -y wall
  if (gripper_.hasWrist()) {
    wrist_mesh_ = cylinderMesh(gripper_.wrist_diameter_m / 2.0, gripper_.wrist_length_m, gripper_.wristCenter());
  }
}

Scene PileRenderer::buildScene(const PileState& pile, const SnapshotMarks& marks, CameraView view) const {
  Scene scene;
  scene.camera = cameraFor(view, crate_);
  for (std::size_t i = 0; i < crate_meshes_.size(); ++i) {
    DrawItem part;
    part.mesh = &crate_meshes_[i];
    part.color_rgb = i == 0 ? colors::kFloor : colors::kWall;
    scene.items.push_back(part);
  }
  auto modelOf = [&](int item_id) -> const ItemModel& {
    if (item_id < 0 || item_id >= static_cast<int>(catalog_.items.size())) {
      throw std::out_of_range(fmt::format("PileRenderer: item id {} is not in the catalog of {} items", item_id,
                                          catalog_.items.size()));
    }
    return catalog_.items[static_cast<std::size_t>(item_id)];
  };
  auto poseOf = [](const ItemPose& p) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = p.orientation.normalized().toRotationMatrix();
    pose.translation() = p.position_m;
    return pose;
  };
  for (const ItemPose& p : pile.items) {
    DrawItem item;
    item.mesh = &modelOf(p.item_id).visual_mesh;
    item.pose = poseOf(p);
    item.color_rgb = itemColor(p.item_id);
    item.wireframe_overlay = p.item_id == marks.target_item_id;
    item.wire_rgb = colors::kHighlightWire;
    scene.items.push_back(item);
  }
  for (const ItemPose& p : marks.fell_out) {
    DrawItem item;
    item.mesh = &modelOf(p.item_id).visual_mesh;
    item.pose = poseOf(p);
    item.color_rgb = colors::kFellOut;
    scene.items.push_back(item);
  }
  const bool draws_gripper =
      marks.grasp && (marks.grasp->kind == GraspAction::Kind::Grasp || marks.grasp->kind == GraspAction::Kind::Push);
  if (draws_gripper) {
    const GraspAction& action = *marks.grasp;
    const Eigen::Isometry3d gripper_pose = gripperPose(action);
    const Eigen::Vector3f color = marks.grasp_failed ? colors::kFailedJaws : colors::kJaws;
    auto add = [&](const TriangleMesh* mesh, const Eigen::Isometry3d& pose, const Eigen::Vector3f& rgb) {
      DrawItem item;
      item.mesh = mesh;
      item.pose = pose;
      item.color_rgb = rgb;
      scene.items.push_back(item);
    };
    for (const GripperBox& box : gripper_.collisionBoxes(drawnOpening(action, gripper_))) {
      scene.owned_meshes.push_back(std::make_shared<const TriangleMesh>(boxMesh(box.size_m, box.center_m)));
      add(scene.owned_meshes.back().get(), gripper_pose, color);
    }
    if (!wrist_mesh_.triangles.empty()) add(&wrist_mesh_, gripper_pose, color);
    if (action.kind == GraspAction::Kind::Push) {
      const Eigen::Vector3d& d = action.push_direction;
      if (!d.allFinite() || !(d.head<2>().norm() > 1e-9) || !(action.push_length_m > 0.0) ||
          !std::isfinite(action.push_length_m)) {
        throw std::invalid_argument(fmt::format(
            "PileRenderer: push of item {} has direction ({}, {}, {}) and push_length_m {}; need a finite horizontal "
            "direction and a positive length",
            action.item_id, d.x(), d.y(), d.z(), action.push_length_m));
      }
      // The fingertip centre's path: from the start, push_length_m along the direction.
      Eigen::Isometry3d arrow_pose = Eigen::Isometry3d::Identity();
      arrow_pose.translation() = gripper_pose.translation();
      arrow_pose.linear() = Eigen::AngleAxisd(std::atan2(d.y(), d.x()), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      scene.owned_meshes.push_back(std::make_shared<const TriangleMesh>(flatArrowMesh(action.push_length_m)));
      add(scene.owned_meshes.back().get(), arrow_pose, colors::kPushArrow);
      scene.items.back().always_on_top = true;
    }
  }
  return scene;
}

Image PileRenderer::render(const PileState& pile, const SnapshotMarks& marks, CameraView view) {
  Image image = renderer_.render(buildScene(pile, marks, view));
  if (marks.grasp_failed) drawBorder(image, colors::kFailedBorder, std::max(3, image.width / 80));
  return image;
}

DepthImage PileRenderer::renderDepth(const PileState& pile, const Camera& camera) {
  Scene scene = buildScene(pile, SnapshotMarks{}, CameraView::Top);
  scene.camera = camera;
  return renderer_.renderDepth(scene);
}

PileState pileWithout(const PileState& before, const StepResult& result) {
  PileState after = before;
  after.step_index = before.step_index + 1;
  auto gone = [&](const ItemPose& p) {
    const auto in = [&](const std::vector<int>& ids) { return std::find(ids.begin(), ids.end(), p.item_id) != ids.end(); };
    return in(result.removed_ids) || in(result.fell_out_ids);
  };
  after.items.erase(std::remove_if(after.items.begin(), after.items.end(), gone), after.items.end());
  return after;
}

}  // namespace deepbin::render
