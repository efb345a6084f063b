// Offscreen rasterisation of a list of coloured triangle meshes with OSMesa (Mesa's
// software GL, no display, no GPU): perspective camera, one directional light + ambient,
// flat (per-face) shading; or the depth of the same scene in metres. Legacy fixed-function
// GL; one context per renderer object.
#pragma once

#include "geometry/mesh.hpp"
#include "render/image.hpp"

#include <Eigen/Geometry>
#include <memory>
#include <vector>

namespace deepbin::render {

/// A pinhole camera looking from `eye_m` at `target_m` (crate frame, metres).
struct Camera {
  Eigen::Vector3d eye_m{0.16, -0.26, 0.46};
  Eigen::Vector3d target_m{0.0, 0.0, 0.04};
  Eigen::Vector3d up{0.0, 0.0, 1.0};
  double vertical_fov_rad = 0.6;
  double near_m = 0.05;
  double far_m = 3.0;
};

/// Lit colour of a surface with colour c and unit normal n: c * (ambient + diffuse * max(0, n . to_light)).
struct Lighting {
  Eigen::Vector3d direction_to_light{0.3, -0.5, 1.0};  // need not be unit length
  float ambient = 0.35f;
  float diffuse = 0.65f;
};

/// One object to draw: a mesh in its own frame, its pose in the crate frame, its colour.
struct DrawItem {
  const TriangleMesh* mesh = nullptr;  // must outlive the render call
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Vector3f color_rgb{0.5f, 0.5f, 0.5f};  // 0..1
  bool wireframe_overlay = false;                // also draw its edges (highlight)
  Eigen::Vector3f wire_rgb{1.0f, 1.0f, 1.0f};
  /// Drawn after every other item without depth test, so nothing hides it (marks such as a
  /// push arrow that runs through the items it pushes).
  bool always_on_top = false;
};

struct Scene {
  Camera camera;
  Lighting lighting;
  Eigen::Vector3f background_rgb{0.95f, 0.95f, 0.95f};
  std::vector<DrawItem> items;
  /// Meshes made for this scene only (e.g. jaws at an opening, a push arrow) that its items
  /// point to; shared so that a copy of the scene keeps them alive.
  std::vector<std::shared_ptr<const TriangleMesh>> owned_meshes;
};

/// Depth along the camera's optical axis [m] per pixel, row-major, row 0 at the top; 0 where
/// nothing was drawn (no surface between near_m and far_m).
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;  // (height x width)
};

class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class OffscreenRenderer {
 public:
  /// Creates an OSMesa context of `width_px` x `height_px` (RGBA, 24-bit depth). Throws
  /// RenderError when OSMesa cannot create or bind it.
  OffscreenRenderer(int width_px = 640, int height_px = 480);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  /// Draws the scene and returns the picture (row 0 at the top). Binds the context to the
  /// calling thread first, so a renderer may be created on one thread and used on another
  /// (never by two at once).
  Image render(const Scene& scene);
  /// Draws the scene's depth-tested items (not the always-on-top marks, not wireframes) and
  /// returns their depth: the z-buffer turned back into metres along the optical axis. For a
  /// camera looking straight down from eye height h, a surface at height z reads h - z.
  DepthImage renderDepth(const Scene& scene);

  int width() const { return width_; }
  int height() const { return height_; }
  /// GL_RENDERER of the context (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
  std::string rendererName();

 private:
  struct Context;
  void makeCurrent();
  /// Clears and rasterises `scene` (depth only: no colours, no marks, no wireframes).
  void draw(const Scene& scene, bool depth_only);
  int width_, height_;
  std::unique_ptr<Context> context_;
};

/// Projects a crate-frame point to pixel coordinates (x right, y down from the top-left
/// corner) for an image of the given size; what OffscreenRenderer draws matches this.
Eigen::Vector2d projectToPixel(const Camera& camera, int width_px, int height_px, const Eigen::Vector3d& point_m);
/// The colour OffscreenRenderer gives a flat face of colour `color_rgb` with unit normal `normal`.
Eigen::Vector3f litColor(const Lighting& lighting, const Eigen::Vector3f& color_rgb, const Eigen::Vector3d& normal);

}  // namespace deepbin::render
