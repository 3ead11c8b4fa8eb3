#include "actor/mujoco/renderer.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstring>
#include <mutex>
#include <string>

#include <fmt/format.h>

namespace tdm::actor {
namespace {

constexpr const char* kInstall =
    "offscreen rendering needs EGL with Mesa (Debian: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri)";

// One EGL display per process, initialised on first use: the surfaceless platform when Mesa
// offers it (no window system at all), else the default display.
Result<EGLDisplay> Display() {
  static std::once_flag once;
  static EGLDisplay display = EGL_NO_DISPLAY;
  static std::string error;
  std::call_once(once, [] {
    auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (get_platform_display != nullptr) {
      display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    }
    if (display == EGL_NO_DISPLAY) display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    EGLint major = 0, minor = 0;
    if (display == EGL_NO_DISPLAY || eglInitialize(display, &major, &minor) != EGL_TRUE) {
      error = fmt::format("no EGL display (eglInitialize error 0x{:x}); {}", eglGetError(), kInstall);
      display = EGL_NO_DISPLAY;
    }
  });
  if (display == EGL_NO_DISPLAY) return UnavailableError(error);
  return display;
}

}  // namespace

struct OffscreenRenderer::Gl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  ~Gl() {
    if (context != EGL_NO_CONTEXT) {
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(display, context);
    }
  }
  Status MakeCurrent() const {
    if (eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context) != EGL_TRUE) {
      return UnavailableError(fmt::format("eglMakeCurrent failed (0x{:x}); {}", eglGetError(), kInstall));
    }
    return OkStatus();
  }
};

OffscreenRenderer::OffscreenRenderer(const mjModel* model, const RenderOptions& options)
    : model_(model), options_(options), gl_(std::make_unique<Gl>()) {
  mjv_defaultScene(&scene_);
  mjv_defaultCamera(&camera_);
  mjv_defaultOption(&option_);
  mjr_defaultContext(&context_);
}

OffscreenRenderer::~OffscreenRenderer() {
  if (gl_->context != EGL_NO_CONTEXT && gl_->MakeCurrent().ok()) mjr_freeContext(&context_);
  mjv_freeScene(&scene_);
}

Result<std::unique_ptr<OffscreenRenderer>> OffscreenRenderer::Create(const mjModel* model,
                                                                     const RenderOptions& options) {
  if (model == nullptr) return InvalidArgumentError("OffscreenRenderer: no model");
  const int max_w = model->vis.global.offwidth, max_h = model->vis.global.offheight;
  if (options.width < 2 || options.height < 2 || options.width % 2 != 0 || options.height % 2 != 0 ||
      options.width > max_w || options.height > max_h) {
    return InvalidArgumentError(fmt::format(
        "OffscreenRenderer: frame {}x{}, expected even sizes of at most {}x{} (the model's visual/global offwidth "
        "and offheight)",
        options.width, options.height, max_w, max_h));
  }
  if (options.track_body >= model->nbody) {
    return InvalidArgumentError(
        fmt::format("OffscreenRenderer: track_body {} (the model has {} bodies)", options.track_body, model->nbody));
  }
  TDM_ASSIGN_OR_RETURN(EGLDisplay display, Display());
  std::unique_ptr<OffscreenRenderer> renderer(new OffscreenRenderer(model, options));
  Gl& gl = *renderer->gl_;
  gl.display = display;
  const EGLint attributes[] = {EGL_RED_SIZE,
                               8,
                               EGL_GREEN_SIZE,
                               8,
                               EGL_BLUE_SIZE,
                               8,
                               EGL_DEPTH_SIZE,
                               24,
                               EGL_STENCIL_SIZE,
                               8,
                               EGL_SURFACE_TYPE,
                               EGL_PBUFFER_BIT,
                               EGL_RENDERABLE_TYPE,
                               EGL_OPENGL_BIT,
                               EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  if (eglChooseConfig(display, attributes, &config, 1, &configs) != EGL_TRUE || configs < 1) {
    const EGLint any_gl[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};  // surfaceless: no pbuffer configs
    if (eglChooseConfig(display, any_gl, &config, 1, &configs) != EGL_TRUE || configs < 1) {
      return UnavailableError(fmt::format("no EGL config for desktop OpenGL; {}", kInstall));
    }
  }
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) return UnavailableError(fmt::format("no OpenGL API; {}", kInstall));
  gl.context = eglCreateContext(display, config, EGL_NO_CONTEXT, nullptr);
  if (gl.context == EGL_NO_CONTEXT) {
    return UnavailableError(fmt::format("eglCreateContext failed (0x{:x}); {}", eglGetError(), kInstall));
  }
  TDM_RETURN_IF_ERROR(gl.MakeCurrent());
  OffscreenRenderer& r = *renderer;
  mjv_makeScene(model, &r.scene_, 2000);
  mjr_makeContext(model, &r.context_, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &r.context_);
  if (r.context_.currentBuffer != mjFB_OFFSCREEN) {
    return UnavailableError(fmt::format("MuJoCo could not make its offscreen buffer; {}", kInstall));
  }
  // the camera: a free one on the model's centre, or one that follows a body
  r.camera_.type = options.track_body >= 0 ? mjCAMERA_TRACKING : mjCAMERA_FREE;
  r.camera_.trackbodyid = options.track_body;
  for (int i = 0; i < 3; ++i) r.camera_.lookat[i] = model->stat.center[i];
  r.camera_.distance = options.distance_m > 0 ? options.distance_m : options.distance_scale * model->stat.extent;
  r.camera_.elevation = options.elevation_deg;
  r.camera_.azimuth = options.azimuth_deg;
  return renderer;
}

Result<std::vector<uint8_t>> OffscreenRenderer::Render(const mjData* data) {
  if (data == nullptr) return InvalidArgumentError("OffscreenRenderer::Render: no data");
  TDM_RETURN_IF_ERROR(gl_->MakeCurrent());
  mjv_updateScene(model_, const_cast<mjData*>(data), &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  const mjrRect viewport = {0, 0, options_.width, options_.height};
  mjr_render(viewport, &scene_, &context_);
  const size_t row = static_cast<size_t>(options_.width) * 3;
  std::vector<uint8_t> flipped(row * options_.height);
  mjr_readPixels(flipped.data(), nullptr, viewport, &context_);
  // GL's first row is the bottom one
  std::vector<uint8_t> frame(flipped.size());
  for (int y = 0; y < options_.height; ++y) {
    std::memcpy(frame.data() + row * y, flipped.data() + row * (options_.height - 1 - y), row);
  }
  return frame;
}

RenderOptions RenderOptionsForTask(const std::string& task, const mjModel* model) {
  RenderOptions options;
  const bool locomotion = task.rfind("half_cheetah", 0) == 0 || task.rfind("ant", 0) == 0;
  if (locomotion && model != nullptr && model->nbody > 1) {
    options.track_body = 1;                                      // the torso: the first body under the world
    options.distance_m = task.rfind("ant", 0) == 0 ? 4.5 : 3.5;  // the floor makes the extent useless
    options.elevation_deg = -20;
  } else if (task == "point2d") {
    options.elevation_deg = -90;  // planar tasks: from above
    options.distance_scale = 0.5;
  } else if (task.rfind("pusher", 0) == 0) {
    options.elevation_deg = -90;
    options.distance_scale = 1.5;
  }
  return options;
}

}  // namespace tdm::actor
