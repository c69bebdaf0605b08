#include "tissueguard/render/cloud_renderer.h"

#include <GL/gl.h>
#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "tissueguard/core/error.h"

namespace tissueguard::render {

struct CloudRenderer::Impl {
  OSMesaContext context{nullptr};
  std::vector<std::uint8_t> buffer;  // GL's frame, bottom row first
};

CloudRenderer::CloudRenderer() : impl_(std::make_unique<Impl>()) {
  // RGBA, 24-bit depth, no stencil or accumulation; legacy (compatibility) GL.
  impl_->context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!impl_->context) throw Error("CloudRenderer: OSMesaCreateContextExt failed (no OSMesa)");
}

CloudRenderer::~CloudRenderer() {
  if (impl_ && impl_->context) OSMesaDestroyContext(impl_->context);
}

namespace {

void colour(const Rgb& c, double scale = 1.0) {
  glColor3d(std::clamp(c.r * scale, 0.0, 1.0), std::clamp(c.g * scale, 0.0, 1.0),
            std::clamp(c.b * scale, 0.0, 1.0));
}

double lowest_z(const Scene& s) {
  double z = 1e30;
  for (const auto* c : {&s.current_m, &s.goal_m})
    for (Eigen::Index i = 0; i < c->cols(); ++i)
      if (std::isfinite((*c)(2, i))) z = std::min(z, static_cast<double>((*c)(2, i)));
  return z < 1e29 ? z : 0.0;
}

void draw_points(const Eigen::Matrix3Xf& pts) {
  glBegin(GL_POINTS);
  for (Eigen::Index i = 0; i < pts.cols(); ++i)
    if (pts.col(i).allFinite()) glVertex3f(pts(0, i), pts(1, i), pts(2, i));
  glEnd();
}

}  // namespace

Image CloudRenderer::render(const Scene& scene, const OrbitCamera& camera, int width, int height) {
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192)
    throw Error("CloudRenderer::render: bad size " + std::to_string(width) + "x" +
                std::to_string(height));
  auto& buf = impl_->buffer;
  buf.assign(static_cast<std::size_t>(width) * height * 4, 0);
  if (!OSMesaMakeCurrent(impl_->context, buf.data(), GL_UNSIGNED_BYTE, width, height))
    throw Error("CloudRenderer::render: OSMesaMakeCurrent failed");

  const SceneStyle& st = scene.style;
  glViewport(0, 0, width, height);
  glClearColor(static_cast<float>(st.background.r), static_cast<float>(st.background.g),
               static_cast<float>(st.background.b), 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glDisable(GL_LIGHTING);
  glDisable(GL_BLEND);
  glDisable(GL_POINT_SMOOTH);  // square points: exact colours, no blending fringes

  glMatrixMode(GL_PROJECTION);
  const Eigen::Matrix4d proj = camera.projection_matrix(static_cast<double>(width) / height);
  glLoadMatrixd(proj.data());
  glMatrixMode(GL_MODELVIEW);
  const Eigen::Matrix4d view = camera.view_matrix();
  glLoadMatrixd(view.data());

  // Table grid at the table height (under the clouds).
  if (scene.show_grid && st.grid_spacing_m > 0) {
    const double z = scene.table_z_m ? *scene.table_z_m : lowest_z(scene) - 0.002;
    const double cx = std::round(camera.target_m.x() / st.grid_spacing_m) * st.grid_spacing_m;
    const double cy = std::round(camera.target_m.y() / st.grid_spacing_m) * st.grid_spacing_m;
    // Only around the clouds: a grid to the horizon would dominate a small terminal view.
    double reach = 0.0;
    for (const auto* c : {&scene.current_m, &scene.goal_m})
      for (Eigen::Index i = 0; i < c->cols(); ++i)
        if (c->col(i).allFinite())
          reach = std::max({reach, std::abs((*c)(0, i) - cx), std::abs((*c)(1, i) - cy)});
    const double half = reach > 0 ? std::min(st.grid_half_extent_m, reach + 2 * st.grid_spacing_m)
                                  : st.grid_half_extent_m;
    const int n = static_cast<int>(std::ceil(half / st.grid_spacing_m));
    const double e = n * st.grid_spacing_m;
    glLineWidth(1.0f);
    colour(st.grid);
    glBegin(GL_LINES);
    for (int i = -n; i <= n; ++i) {
      const double o = i * st.grid_spacing_m;
      glVertex3d(cx + o, cy - e, z);
      glVertex3d(cx + o, cy + e, z);
      glVertex3d(cx - e, cy + o, z);
      glVertex3d(cx + e, cy + o, z);
    }
    glEnd();
  }

  // Goal first, then the current cloud: where they coincide the depth test (LEQUAL) lets
  // the current shape show on top, which is what the surgeon compares against.
  glPointSize(static_cast<float>(st.point_size_px));
  colour(st.goal);
  draw_points(scene.goal_m);

  if (scene.current_m.cols() > 0) {
    if (st.shade_current_by_height) {
      float zlo = 1e30f, zhi = -1e30f;
      for (Eigen::Index i = 0; i < scene.current_m.cols(); ++i)
        if (std::isfinite(scene.current_m(2, i))) {
          zlo = std::min(zlo, scene.current_m(2, i));
          zhi = std::max(zhi, scene.current_m(2, i));
        }
      const float span = std::max(1e-6f, zhi - zlo);
      glBegin(GL_POINTS);
      for (Eigen::Index i = 0; i < scene.current_m.cols(); ++i) {
        if (!scene.current_m.col(i).allFinite()) continue;
        colour(st.current, 0.7 + 0.3 * (scene.current_m(2, i) - zlo) / span);
        glVertex3f(scene.current_m(0, i), scene.current_m(1, i), scene.current_m(2, i));
      }
      glEnd();
    } else {
      colour(st.current);
      draw_points(scene.current_m);
    }
  }

  // Markers on top of everything.
  glDisable(GL_DEPTH_TEST);
  for (std::size_t k = 0; k < scene.tool_tips_m.size(); ++k) {
    const Eigen::Vector3d& p = scene.tool_tips_m[k];
    if (!p.allFinite()) continue;
    const Rgb c = tool_colour(st, k);
    colour(c);
    glLineWidth(2.0f);
    glBegin(GL_LINES);  // the instrument shaft, drawn upwards from the tip
    glVertex3d(p.x(), p.y(), p.z());
    glVertex3d(p.x(), p.y(), p.z() + 0.04);
    glEnd();
    glPointSize(static_cast<float>(std::max(1.0, st.grasp_size_px * 0.7)));
    glBegin(GL_POINTS);
    glVertex3d(p.x(), p.y(), p.z());
    glEnd();
  }
  if (scene.grasp_point_m && scene.grasp_point_m->allFinite()) {
    glPointSize(static_cast<float>(st.grasp_size_px));
    colour(st.grasp);
    glBegin(GL_POINTS);
    glVertex3d(scene.grasp_point_m->x(), scene.grasp_point_m->y(), scene.grasp_point_m->z());
    glEnd();
  }
  glFinish();

  // GL's row 0 is the bottom; the image's is the top.
  Image out(width, height);
  const std::size_t stride = static_cast<std::size_t>(width) * 4;
  for (int y = 0; y < height; ++y)
    std::memcpy(out.row(y), buf.data() + static_cast<std::size_t>(height - 1 - y) * stride, stride);
  return out;
}

}  // namespace tissueguard::render
