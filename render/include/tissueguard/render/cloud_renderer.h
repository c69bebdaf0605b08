#pragma once
// Off-screen rendering of a Scene with OSMesa (Mesa's software GL, llvmpipe): no display,
// no GPU needed. A renderer owns one GL context; it must be used from one thread at a time,
// and each render() makes it current on the calling thread.
#include <memory>

#include "tissueguard/render/image.h"
#include "tissueguard/render/orbit_camera.h"
#include "tissueguard/render/scene.h"

namespace tissueguard::render {

class CloudRenderer {
 public:
  CloudRenderer();  ///< throws tissueguard::Error when no OSMesa context can be made
  ~CloudRenderer();
  CloudRenderer(const CloudRenderer&) = delete;
  CloudRenderer& operator=(const CloudRenderer&) = delete;

  /// Renders at width x height [px]; the returned image has row 0 at the top.
  Image render(const Scene& scene, const OrbitCamera& camera, int width, int height);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tissueguard::render
