#include "tissueguard/hw/sim/depth_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>

#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/trial.h"

#ifdef TG_HAVE_OSMESA
#include <GL/gl.h>
#include <GL/osmesa.h>
#endif

namespace tissueguard::hw::sim {

CameraModel CameraModel::look_at(const Eigen::Vector3d& position, const Eigen::Vector3d& target,
                                 int width, int height, double fov_y_deg, double min_range_m,
                                 double max_range_m) {
  CameraModel c;
  c.width = width;
  c.height = height;
  c.fy = (height / 2.0) / std::tan(fov_y_deg * M_PI / 360.0);
  c.fx = c.fy;
  c.cx = width / 2.0;
  c.cy = height / 2.0;
  c.min_range_m = min_range_m;
  c.max_range_m = max_range_m;
  const Eigen::Vector3d z = (target - position).normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(z.dot(up)) > 0.99) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = z.cross(up).normalized();  // image right
  const Eigen::Vector3d y = z.cross(x);                // image down
  c.base_from_camera.linear().col(0) = x;
  c.base_from_camera.linear().col(1) = y;
  c.base_from_camera.linear().col(2) = z;
  c.base_from_camera.translation() = position;
  return c;
}

RenderMethod parse_render_method(const std::string& s) {
  if (s == "raycast") return RenderMethod::kRaycast;
  if (s == "osmesa") return RenderMethod::kOsmesa;
  throw ConfigError("camera method '" + s + "' is not one of: raycast, osmesa");
}

namespace {

std::vector<float> render_raycast(const CameraModel& cam, const std::vector<Eigen::Vector3d>& xb,
                                  const std::vector<std::array<int, 3>>& tris) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> depth(static_cast<std::size_t>(cam.width * cam.height),
                           std::numeric_limits<float>::infinity());
  const Eigen::Isometry3d cb = cam.base_from_camera.inverse();
  std::vector<Eigen::Vector3d> xc(xb.size());
  for (std::size_t i = 0; i < xb.size(); ++i) xc[i] = cb * xb[i];
  for (const auto& t : tris) {
    const Eigen::Vector3d& a = xc[t[0]];
    const Eigen::Vector3d& b = xc[t[1]];
    const Eigen::Vector3d& c = xc[t[2]];
    const Eigen::Vector3d e1 = b - a, e2 = c - a;
    // Back faces (normal away from the camera at the origin) are culled.
    if (e1.cross(e2).dot(a) >= 0) continue;
    if (a.z() < cam.min_range_m && b.z() < cam.min_range_m && c.z() < cam.min_range_m) continue;
    if (a.z() <= 1e-6 || b.z() <= 1e-6 || c.z() <= 1e-6) continue;  // crosses the image plane
    double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
    for (const Eigen::Vector3d* p : {&a, &b, &c}) {
      const double u = cam.fx * p->x() / p->z() + cam.cx;
      const double v = cam.fy * p->y() / p->z() + cam.cy;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    const int u0 = std::max(0, static_cast<int>(std::floor(umin - 0.5)));
    const int u1 = std::min(cam.width - 1, static_cast<int>(std::ceil(umax - 0.5)));
    const int v0 = std::max(0, static_cast<int>(std::floor(vmin - 0.5)));
    const int v1 = std::min(cam.height - 1, static_cast<int>(std::ceil(vmax - 0.5)));
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        // Ray through the pixel centre, d.z = 1 so the ray parameter is the depth z.
        const Eigen::Vector3d d((u + 0.5 - cam.cx) / cam.fx, (v + 0.5 - cam.cy) / cam.fy, 1.0);
        // Moller-Trumbore.
        const Eigen::Vector3d pv = d.cross(e2);
        const double det = e1.dot(pv);
        if (std::abs(det) < 1e-14) continue;
        const double inv = 1.0 / det;
        const Eigen::Vector3d tv = -a;
        const double bu = tv.dot(pv) * inv;
        if (bu < 0 || bu > 1) continue;
        const Eigen::Vector3d qv = tv.cross(e1);
        const double bv = d.dot(qv) * inv;
        if (bv < 0 || bu + bv > 1) continue;
        const double z = e2.dot(qv) * inv;
        float& px = depth[static_cast<std::size_t>(v * cam.width + u)];
        if (z > 0 && z < px) px = static_cast<float>(z);
      }
  }
  for (float& z : depth)
    if (!(z >= cam.min_range_m && z <= cam.max_range_m)) z = nan;
  return depth;
}

#ifdef TG_HAVE_OSMESA
// One off-screen context per thread, re-created when the image size changes.
struct OsmesaContext {
  OSMesaContext ctx{nullptr};
  int w{0}, h{0};
  std::vector<unsigned char> colour;
  ~OsmesaContext() {
    if (ctx) OSMesaDestroyContext(ctx);
  }
  void ensure(int width, int height) {
    if (ctx && w == width && h == height) {
      OSMesaMakeCurrent(ctx, colour.data(), GL_UNSIGNED_BYTE, w, h);
      return;
    }
    if (!ctx) ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (!ctx) throw HardwareError("sim camera: OSMesaCreateContextExt failed");
    w = width;
    h = height;
    colour.assign(static_cast<std::size_t>(w * h * 4), 0);
    if (!OSMesaMakeCurrent(ctx, colour.data(), GL_UNSIGNED_BYTE, w, h))
      throw HardwareError("sim camera: OSMesaMakeCurrent failed");
  }
};

std::vector<float> render_osmesa(const CameraModel& cam, const std::vector<Eigen::Vector3d>& xb,
                                 const std::vector<std::array<int, 3>>& tris) {
  thread_local OsmesaContext gl;
  gl.ensure(cam.width, cam.height);
  const double n = std::max(0.01, cam.min_range_m * 0.5), f = cam.max_range_m * 1.5;
  // OpenGL's eye frame looks down -z with y up: flip the optical frame's y and z.
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(1, 1) = -1;
  flip(2, 2) = -1;
  const Eigen::Matrix4d view = flip * cam.base_from_camera.inverse().matrix();
  Eigen::Matrix4d proj = Eigen::Matrix4d::Zero();
  proj(0, 0) = 2 * cam.fx / cam.width;
  proj(1, 1) = 2 * cam.fy / cam.height;
  proj(0, 2) = 1 - 2 * cam.cx / cam.width;
  proj(1, 2) = 2 * cam.cy / cam.height - 1;
  proj(2, 2) = -(f + n) / (f - n);
  proj(2, 3) = -2 * f * n / (f - n);
  proj(3, 2) = -1;
  glViewport(0, 0, cam.width, cam.height);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glClearDepth(1.0);
  glClear(GL_DEPTH_BUFFER_BIT | GL_COLOR_BUFFER_BIT);
  glMatrixMode(GL_PROJECTION);
  glLoadMatrixd(proj.data());  // Eigen is column-major, as OpenGL wants
  glMatrixMode(GL_MODELVIEW);
  glLoadMatrixd(view.data());
  glBegin(GL_TRIANGLES);
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k) glVertex3d(xb[t[k]].x(), xb[t[k]].y(), xb[t[k]].z());
  glEnd();
  glFinish();
  std::vector<float> buf(static_cast<std::size_t>(cam.width * cam.height));
  glReadPixels(0, 0, cam.width, cam.height, GL_DEPTH_COMPONENT, GL_FLOAT, buf.data());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> depth(buf.size(), nan);
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const float d = buf[static_cast<std::size_t>((cam.height - 1 - v) * cam.width + u)];
      if (d >= 1.0f) continue;
      const double zn = 2.0 * d - 1.0;
      const double z = 2.0 * f * n / ((f + n) - zn * (f - n));
      if (z >= cam.min_range_m && z <= cam.max_range_m)
        depth[static_cast<std::size_t>(v * cam.width + u)] = static_cast<float>(z);
    }
  return depth;
}
#endif

}  // namespace

bool osmesa_available() {
#ifdef TG_HAVE_OSMESA
  return true;
#else
  return false;
#endif
}

std::vector<float> render_depth(RenderMethod m, const CameraModel& cam,
                                const std::vector<Eigen::Vector3d>& x_base,
                                const std::vector<std::array<int, 3>>& tris) {
  if (m == RenderMethod::kOsmesa) {
#ifdef TG_HAVE_OSMESA
    return render_osmesa(cam, x_base, tris);
#else
    throw HardwareError("sim camera: built without OSMesa; use camera.method raycast");
#endif
  }
  return render_raycast(cam, x_base, tris);
}

CameraFrame depth_to_frame(const CameraModel& cam, const std::vector<float>& depth,
                           const SensorNoise& noise, double stamp_s, long sequence) {
  CameraFrame f;
  f.width = cam.width;
  f.height = cam.height;
  f.stamp_s = stamp_s;
  f.sequence = sequence;
  f.frame_id = "sim_camera_depth_optical_frame";
  f.base_from_camera = cam.base_from_camera;
  f.points_m.resize(3, cam.width * cam.height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::mt19937_64 rng(mix_seed(noise.seed, static_cast<std::uint64_t>(sequence)));
  auto uniform = [&rng] { return (static_cast<double>(rng() >> 11) + 0.5) / 9007199254740992.0; };
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const int i = v * cam.width + u;
      double z = depth[static_cast<std::size_t>(i)];
      bool ok = std::isfinite(z);
      if (ok && noise.dropout_fraction > 0 && uniform() < noise.dropout_fraction) ok = false;
      if (ok && noise.noise_m > 0) {
        // Box-Muller (std::normal_distribution differs between standard libraries).
        const double g = std::sqrt(-2 * std::log(uniform())) * std::cos(2 * M_PI * uniform());
        z += g * noise.noise_m * (z / 0.3) * (z / 0.3);
      }
      if (!ok) {
        f.points_m.col(i).setConstant(nan);
        continue;
      }
      f.points_m(0, i) = static_cast<float>((u + 0.5 - cam.cx) / cam.fx * z);
      f.points_m(1, i) = static_cast<float>((v + 0.5 - cam.cy) / cam.fy * z);
      f.points_m(2, i) = static_cast<float>(z);
    }
  return f;
}

std::vector<Eigen::Vector3f> frame_points_base(const CameraFrame& f) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(static_cast<std::size_t>(f.points_m.cols()));
  const Eigen::Isometry3f t = f.base_from_camera.cast<float>();
  for (Eigen::Index i = 0; i < f.points_m.cols(); ++i) {
    const Eigen::Vector3f p = f.points_m.col(i);
    if (p.allFinite()) out.push_back(t * p);
  }
  return out;
}

}  // namespace tissueguard::hw::sim
