// What a pile snapshot shows: the crate (floor and walls), the items with their visual
// meshes in distinct colours, the chosen action's gripper at its full pose (fingers at the
// grasp opening, palm, wrist stub; a push: the closed gripper at the start and an arrow of
// the push), the target highlighted, and items that fell out in red; camera presets
// (oblique as in the seed's Figures 3-4, top view).
#pragma once

#include "catalog/catalog.hpp"
#include "gripper/gripper.hpp"
#include "mdp/crate.hpp"
#include "mdp/pile_types.hpp"
#include "render/offscreen_renderer.hpp"

#include <optional>
#include <string>
#include <vector>

namespace deepbin::render {

enum class CameraView { Oblique, Top };
/// "oblique" or "top"; throws std::invalid_argument naming the value otherwise.
CameraView cameraViewFromString(const std::string& name);
/// Oblique: from above the front-right corner, about 70 degrees down. Top: straight down,
/// image right = crate +x, image up = crate +y.
Camera cameraFor(CameraView view, const CrateConfig& crate);

/// The fixed depth camera of the Python environment's depth observation: straight down from
/// `height_m` above the crate floor's centre, image right = crate +x, image up = crate +y, the
/// field of view just covering the crate's rim (5% margin); near 0.05 m, far 2 m.
Camera overheadDepthCamera(const CrateConfig& crate, double height_m = 0.5);

/// An axis-aligned box mesh with full edge lengths `size_m`, centred at `center_m`.
TriangleMesh boxMesh(const Eigen::Vector3d& size_m, const Eigen::Vector3d& center_m = Eigen::Vector3d::Zero());
/// A closed cylinder along z (radius, full length), centred at `center_m`, `segments` sides.
TriangleMesh cylinderMesh(double radius_m, double length_m, const Eigen::Vector3d& center_m = Eigen::Vector3d::Zero(),
                          int segments = 24);
/// A flat arrow in the z = 0 plane from the origin along +x, `length_m` long (tip at
/// x = length_m): a shaft of `shaft_width_m` and a triangular head.
TriangleMesh flatArrowMesh(double length_m, double shaft_width_m = 0.004, double head_length_m = 0.015,
                           double head_width_m = 0.012);

/// The gripper frame of an action in the crate frame: origin at the fingertip centre
/// (x_m, y_m, depth_m), rotation gripper_orientation (normalised). An action whose
/// orientation was left at its default (identity) while theta_rad is not 0 is a 4-DOF
/// top-down action and is posed by theta_rad about z. Throws std::invalid_argument naming
/// the item and the values for a non-finite position or an orientation that is not
/// finite or has norm ~0.
Eigen::Isometry3d gripperPose(const GraspAction& action);
/// The jaw opening a snapshot draws: opening_m clamped to [0, max_opening_m] for a grasp
/// (0, i.e. not given, draws the fully open jaws), 0 (closed) for a push.
double drawnOpening(const GraspAction& action, const ParallelJawGripper& gripper);

/// Distinct, stable colour per catalog item id (golden-ratio hues, avoiding red, which
/// marks items that fell out and failed grasps).
Eigen::Vector3f itemColor(int item_id);

namespace colors {
inline const Eigen::Vector3f kFloor{0.62f, 0.55f, 0.45f};
inline const Eigen::Vector3f kWall{0.78f, 0.72f, 0.62f};
inline const Eigen::Vector3f kJaws{0.22f, 0.24f, 0.30f};      // fingers, palm and wrist stub
inline const Eigen::Vector3f kPushArrow{1.0f, 0.0f, 1.0f};    // fully saturated magenta: no item colour is
inline const Eigen::Vector3f kFailedJaws{0.90f, 0.08f, 0.08f};
inline const Eigen::Vector3f kFellOut{0.90f, 0.08f, 0.08f};
inline const Eigen::Vector3f kHighlightWire{1.0f, 1.0f, 1.0f};
inline const Rgb8 kFailedBorder{220, 20, 20};
}  // namespace colors

/// Marks on top of a pile.
struct SnapshotMarks {
  int target_item_id = -1;                // drawn with a white wireframe on top
  std::optional<GraspAction> grasp;       // gripper drawn when kind == Grasp or Push (+ arrow)
  bool grasp_failed = false;              // jaws in red and a red frame around the image
  std::vector<ItemPose> fell_out;         // drawn in red at these (last known) poses
};

/// Builds and renders pile scenes; the catalog must outlive it.
class PileRenderer {
 public:
  PileRenderer(const Catalog& catalog, const CrateConfig& crate, const ParallelJawGripper& gripper,
               int width_px = 640, int height_px = 480);
  /// The scene of `pile` (throws std::out_of_range naming an item id not in the catalog).
  Scene buildScene(const PileState& pile, const SnapshotMarks& marks, CameraView view) const;
  Image render(const PileState& pile, const SnapshotMarks& marks, CameraView view);
  /// The depth of the crate and the items of `pile` seen by `camera` (no marks).
  DepthImage renderDepth(const PileState& pile, const Camera& camera);
  OffscreenRenderer& renderer() { return renderer_; }

 private:
  const Catalog& catalog_;
  CrateConfig crate_;
  ParallelJawGripper gripper_;
  std::vector<TriangleMesh> crate_meshes_;  // floor, 4 walls
  TriangleMesh wrist_mesh_;                 // the wrist stub in the gripper frame (empty: none)
  OffscreenRenderer renderer_;
};

/// The pile after a step when its next state was not received (last step of an episode,
/// or a lost message): `before` without the removed and fallen-out items.
PileState pileWithout(const PileState& before, const StepResult& result);

}  // namespace deepbin::render
