#pragma once
// What a picture of the session shows, from one snapshot of it: the scene (clouds, grasp
// point, tool tips) in a style, the episode plots' series and the caption. Pure conversions,
// shared by the console and the headless run's final pictures.
#include <string>

#include "tissueguard/loop/session.h"
#include "tissueguard/render/figures.h"
#include "tissueguard/render/scene.h"

namespace tissueguard::render {

/// The scene of a snapshot of the session, in `style`'s colours and point sizes.
Scene scene_from(const loop::SessionSnapshot& s, const SceneStyle& style);
/// The episode plots of a snapshot.
EpisodeSeries series_from(const loop::SessionSnapshot& s);
/// "t 12.3 s  step 4  REQUESTED  ..." for captions.
std::string caption_from(const loop::SessionSnapshot& s);

}  // namespace tissueguard::render
