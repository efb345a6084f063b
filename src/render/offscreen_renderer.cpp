// OSMesa context + legacy GL drawing. Shading is computed here per face (flat), so the
// colour of a face is exactly litColor(); GL only rasterises and depth-tests. The depth image
// reads the z-buffer back (glReadPixels, float) and undoes the perspective mapping.
#include "render/offscreen_renderer.hpp"

#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace deepbin::render {

namespace {

Eigen::Matrix4d lookAt(const Camera& c) {
  const Eigen::Vector3d forward = (c.target_m - c.eye_m).normalized();
  Eigen::Vector3d right = forward.cross(c.up);
  if (right.norm() < 1e-9) throw RenderError("Camera: 'up' is parallel to the viewing direction");
  right.normalize();
  const Eigen::Vector3d true_up = right.cross(forward);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = right.transpose();
  view.block<1, 3>(1, 0) = true_up.transpose();
  view.block<1, 3>(2, 0) = -forward.transpose();
  view(0, 3) = -right.dot(c.eye_m);
  view(1, 3) = -true_up.dot(c.eye_m);
  view(2, 3) = forward.dot(c.eye_m);
  return view;
}

Eigen::Matrix4d perspective(const Camera& c, double aspect) {
  const double f = 1.0 / std::tan(c.vertical_fov_rad / 2.0);
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = f / aspect;
  p(1, 1) = f;
  p(2, 2) = (c.far_m + c.near_m) / (c.near_m - c.far_m);
  p(2, 3) = 2.0 * c.far_m * c.near_m / (c.near_m - c.far_m);
  p(3, 2) = -1.0;
  return p;
}

void validateCamera(const Camera& c) {
  const bool finite = c.eye_m.allFinite() && c.target_m.allFinite() && c.up.allFinite();
  if (!finite || (c.target_m - c.eye_m).norm() < 1e-9) {
    throw RenderError("Camera: eye_m and target_m must be finite and distinct");
  }
  if (!(c.vertical_fov_rad > 0.0 && c.vertical_fov_rad < 3.1) || !(c.near_m > 0.0 && c.far_m > c.near_m)) {
    throw RenderError(fmt::format("Camera: vertical_fov_rad {} must be in (0, 3.1), 0 < near_m {} < far_m {}",
                                  c.vertical_fov_rad, c.near_m, c.far_m));
  }
}

}  // namespace

struct OffscreenRenderer::Context {
  OSMesaContext gl = nullptr;
  std::vector<std::uint8_t> rgba;  // (height x width x 4), row 0 at the bottom
};

OffscreenRenderer::OffscreenRenderer(int width_px, int height_px)
    : width_(width_px), height_(height_px), context_(std::make_unique<Context>()) {
  if (width_px <= 0 || height_px <= 0 || width_px > 8192 || height_px > 8192) {
    throw RenderError(fmt::format("OffscreenRenderer: size {} x {} px must be in 1..8192", width_px, height_px));
  }
  context_->gl = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!context_->gl) throw RenderError("OffscreenRenderer: OSMesaCreateContextExt failed");
  context_->rgba.assign(static_cast<std::size_t>(width_) * height_ * 4, 0);
  makeCurrent();
}

OffscreenRenderer::~OffscreenRenderer() {
  if (context_ && context_->gl) OSMesaDestroyContext(context_->gl);
}

void OffscreenRenderer::makeCurrent() {
  if (!OSMesaMakeCurrent(context_->gl, context_->rgba.data(), GL_UNSIGNED_BYTE, width_, height_)) {
    throw RenderError(fmt::format("OffscreenRenderer: OSMesaMakeCurrent failed for {} x {}", width_, height_));
  }
}

std::string OffscreenRenderer::rendererName() {
  makeCurrent();
  const GLubyte* name = glGetString(GL_RENDERER);
  return name ? reinterpret_cast<const char*>(name) : std::string("(null)");
}

Eigen::Vector3f litColor(const Lighting& lighting, const Eigen::Vector3f& color_rgb, const Eigen::Vector3d& normal) {
  const double lambert = std::max(0.0, normal.dot(lighting.direction_to_light.normalized()));
  const float shade = lighting.ambient + lighting.diffuse * static_cast<float>(lambert);
  return (color_rgb * shade).cwiseMin(1.0f).cwiseMax(0.0f);
}

Eigen::Vector2d projectToPixel(const Camera& camera, int width_px, int height_px, const Eigen::Vector3d& point_m) {
  const Eigen::Matrix4d pv = perspective(camera, static_cast<double>(width_px) / height_px) * lookAt(camera);
  const Eigen::Vector4d clip = pv * point_m.homogeneous();
  const Eigen::Vector3d ndc = clip.head<3>() / clip.w();
  return {(ndc.x() + 1.0) * 0.5 * width_px, (1.0 - ndc.y()) * 0.5 * height_px};
}

void OffscreenRenderer::draw(const Scene& scene, bool depth_only) {
  validateCamera(scene.camera);
  makeCurrent();
  glViewport(0, 0, width_, height_);
  glDisable(GL_LIGHTING);
  glDisable(GL_CULL_FACE);
  glDisable(GL_DITHER);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glShadeModel(GL_FLAT);
  glClearColor(scene.background_rgb.x(), scene.background_rgb.y(), scene.background_rgb.z(), 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

  const Eigen::Matrix4d projection = perspective(scene.camera, static_cast<double>(width_) / height_);
  const Eigen::Matrix4d view = lookAt(scene.camera);
  glMatrixMode(GL_PROJECTION);
  glLoadMatrixd(projection.data());  // Eigen is column-major, as GL expects
  glMatrixMode(GL_MODELVIEW);
  glLoadMatrixd(view.data());

  // Depth-tested items first, then the always-on-top ones over them.
  std::vector<const DrawItem*> order;
  for (const DrawItem& item : scene.items) {
    if (!item.always_on_top) order.push_back(&item);
  }
  if (!depth_only) {
    for (const DrawItem& item : scene.items) {
      if (item.always_on_top) order.push_back(&item);
    }
  }
  glColorMask(!depth_only, !depth_only, !depth_only, !depth_only);
  for (const DrawItem* item_ptr : order) {
    const DrawItem& item = *item_ptr;
    if (!item.mesh) throw RenderError("Scene: a DrawItem has no mesh");
    if (item.always_on_top) glDisable(GL_DEPTH_TEST);
    const TriangleMesh& mesh = *item.mesh;
    const int n_vertices = static_cast<int>(mesh.vertices.size());
    std::vector<Eigen::Vector3d> world(mesh.vertices.size());
    for (std::size_t i = 0; i < world.size(); ++i) world[i] = item.pose * mesh.vertices[i];
    glBegin(GL_TRIANGLES);
    for (const Eigen::Vector3i& t : mesh.triangles) {
      if (t.minCoeff() < 0 || t.maxCoeff() >= n_vertices) {
        glEnd();
        throw RenderError(fmt::format("Scene: triangle ({}, {}, {}) indexes past {} vertices", t.x(), t.y(), t.z(),
                                      n_vertices));
      }
      const Eigen::Vector3d& a = world[t.x()];
      const Eigen::Vector3d& b = world[t.y()];
      const Eigen::Vector3d& c = world[t.z()];
      Eigen::Vector3d normal = (b - a).cross(c - a);
      const double length = normal.norm();
      if (!(length > 0.0)) continue;  // degenerate
      normal /= length;
      if (!depth_only) {
        if (normal.dot(scene.camera.eye_m - a) < 0.0) normal = -normal;  // two-sided
        const Eigen::Vector3f lit = litColor(scene.lighting, item.color_rgb, normal);
        glColor3f(lit.x(), lit.y(), lit.z());
      }
      glVertex3d(a.x(), a.y(), a.z());
      glVertex3d(b.x(), b.y(), b.z());
      glVertex3d(c.x(), c.y(), c.z());
    }
    glEnd();
    if (item.wireframe_overlay && !depth_only) {
      glEnable(GL_POLYGON_OFFSET_LINE);
      glPolygonOffset(-1.0f, -1.0f);
      glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
      glLineWidth(1.0f);
      glColor3f(item.wire_rgb.x(), item.wire_rgb.y(), item.wire_rgb.z());
      glBegin(GL_TRIANGLES);
      for (const Eigen::Vector3i& t : mesh.triangles) {
        for (int k = 0; k < 3; ++k) glVertex3d(world[t[k]].x(), world[t[k]].y(), world[t[k]].z());
      }
      glEnd();
      glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
      glDisable(GL_POLYGON_OFFSET_LINE);
    }
    glEnable(GL_DEPTH_TEST);
  }
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glFinish();
  const GLenum error = glGetError();
  if (error != GL_NO_ERROR) throw RenderError(fmt::format("OffscreenRenderer: GL error 0x{:x}", error));
}

Image OffscreenRenderer::render(const Scene& scene) {
  draw(scene, /*depth_only=*/false);
  Image image(width_, height_);
  for (int y = 0; y < height_; ++y) {
    const std::uint8_t* src = context_->rgba.data() + static_cast<std::size_t>(height_ - 1 - y) * width_ * 4;  // flip
    std::uint8_t* dst = image.rgb.data() + static_cast<std::size_t>(y) * width_ * 3;
    for (int x = 0; x < width_; ++x) {
      dst[3 * x] = src[4 * x];
      dst[3 * x + 1] = src[4 * x + 1];
      dst[3 * x + 2] = src[4 * x + 2];
    }
  }
  return image;
}

DepthImage OffscreenRenderer::renderDepth(const Scene& scene) {
  draw(scene, /*depth_only=*/true);
  std::vector<float> window(static_cast<std::size_t>(width_) * height_);  // [0, 1], row 0 at the bottom
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_DEPTH_COMPONENT, GL_FLOAT, window.data());
  const GLenum error = glGetError();
  if (error != GL_NO_ERROR) throw RenderError(fmt::format("OffscreenRenderer: GL error 0x{:x} reading depth", error));
  // Window depth d (glDepthRange 0..1) -> NDC z = 2d - 1 -> eye-space distance along the axis.
  const double n = scene.camera.near_m, f = scene.camera.far_m;
  DepthImage out;
  out.width = width_;
  out.height = height_;
  out.depth_m.resize(window.size());
  for (int y = 0; y < height_; ++y) {
    const float* src = window.data() + static_cast<std::size_t>(height_ - 1 - y) * width_;  // flip
    float* dst = out.depth_m.data() + static_cast<std::size_t>(y) * width_;
    for (int x = 0; x < width_; ++x) {
      const double d = src[x];
      if (!(d < 1.0)) {
        dst[x] = 0.0f;  // the cleared value: nothing drawn here
        continue;
      }
      const double ndc = 2.0 * d - 1.0;
      dst[x] = static_cast<float>(2.0 * f * n / (f + n - ndc * (f - n)));
    }
  }
  return out;
}

}  // namespace deepbin::render
