#pragma once
// OffscreenRenderer: MuJoCo's own renderer (mjr_*) drawing into its offscreen buffer, on an EGL
// context that needs no window or display server: Mesa's surfaceless platform, which is
// llvmpipe (software GL) on a headless box. Debian: libegl1, libegl-mesa0, libgl1-mesa-dri.
// What is drawn is the model as MuJoCo sees it, goal markers (the tasks' mocap bodies) included.
// Frames are RGB, 3 bytes per pixel, top row first, width x height as created.
//
// Threading: one thread per renderer (its context is made current on that thread at each
// Render). Errors: Unavailable with what to install when no EGL display or context can be
// made; InvalidArgument for sizes outside what the model's offscreen buffer holds.

#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "common/status.h"

namespace tdm::actor {

struct RenderOptions {
  int width = 480;   // pixels, even (a video's chroma needs it), at most the model's offwidth
  int height = 360;  // pixels, even, at most the model's offheight
  // body whose position the camera follows (the cheetah's torso, the ant's); -1 = a fixed
  // camera on the model's centre
  int track_body = -1;
  double distance_scale = 1.6;  // camera distance in units of the model's extent
  double distance_m = 0;        // > 0: the camera distance in metres instead
  double elevation_deg = -45;   // looking down
  double azimuth_deg = 90;
};

class OffscreenRenderer {
 public:
  // `model` must outlive the renderer.
  static Result<std::unique_ptr<OffscreenRenderer>> Create(const mjModel* model, const RenderOptions& options);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  // One frame of `data` (its kinematics current, as after a step). height x width x 3 bytes.
  Result<std::vector<uint8_t>> Render(const mjData* data);

  int width() const { return options_.width; }
  int height() const { return options_.height; }

 private:
  OffscreenRenderer(const mjModel* model, const RenderOptions& options);
  struct Gl;
  const mjModel* model_;
  RenderOptions options_;
  std::unique_ptr<Gl> gl_;
  mjvScene scene_;
  mjvCamera camera_;
  mjvOption option_;
  mjrContext context_;
};

// The camera that shows `task` best: locomotion tasks follow their torso.
RenderOptions RenderOptionsForTask(const std::string& task, const mjModel* model);

}  // namespace tdm::actor
