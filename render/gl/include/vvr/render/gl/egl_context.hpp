#pragma once

// A headless OpenGL context through EGL: no display server, no window. All rendering goes into
// framebuffer objects.
//
// Which display: with platform `automatic`, an NVIDIA device (EGL_EXT_device_enumeration) first,
// then any other hardware device, then Mesa's surfaceless platform, then a software device.
// `device` and `surfaceless` force one platform. The context is desktop OpenGL 4.5 core, or 4.3
// core with GL_ARB_direct_state_access; surfaceless where EGL_KHR_surfaceless_context allows it,
// else bound to a 1×1 pbuffer.
//
// Thread: create() makes the context current on the calling thread, and every GL call (GL
// wrappers, programs) must happen on the thread where it is current: one render thread. To hand
// it to another thread, release_current() here, then make_current() there. Destroy it on the
// thread where it is current (or after release_current()), after the GL objects made in it.

#include <optional>
#include <string>
#include <string_view>

#include <EGL/egl.h>

#include "vvr/config/result.hpp"

namespace vvr::render {

enum class EglPlatform {
    automatic,    // "auto": the order above
    device,       // "device": EGL_PLATFORM_DEVICE_EXT only (software devices included)
    surfaceless,  // "surfaceless": EGL_PLATFORM_SURFACELESS_MESA only
};

std::string_view to_string(EglPlatform platform);
// "auto", "device" or "surfaceless"; anything else is a usage error naming the choices.
Result<EglPlatform> parse_egl_platform(std::string_view text);

struct EglOptions {
    EglPlatform platform = EglPlatform::automatic;
    // A debug context whose GL messages are logged through spdlog (errors as errors,
    // performance as debug). Unset: on in Debug and RelWithDebInfo builds, off in Release.
    std::optional<bool> debug;
    // Bind a 1×1 pbuffer even where surfaceless contexts work (to test that path).
    bool force_pbuffer = false;
};

struct GlInfo {
    std::string egl_vendor;   // "Mesa Project", "NVIDIA"
    std::string egl_version;  // "1.5"
    std::string platform;     // "device" or "surfaceless"
    std::string device;       // what EGL says about the device (name, DRM node, driver)
    std::string gl_vendor;
    std::string gl_renderer;  // "llvmpipe (LLVM 15.0.6, 256 bits)"
    std::string gl_version;   // the full GL_VERSION string
    std::string glsl_version;
    int gl_major = 0;
    int gl_minor = 0;
    int max_texture_size = 0;  // 1D and 2D
    int max_3d_texture_size = 0;
    int max_array_texture_layers = 0;
    bool surfaceless = false;   // false: a 1×1 pbuffer is bound
    bool debug_output = false;  // the spdlog debug callback is installed

    // Several "key: value" lines for logs and `vvr render --info`.
    std::string describe() const;
};

class EglContext {
  public:
    // Picks a display, creates the context and makes it current on this thread. The error
    // names every display tried and why each failed.
    static Result<EglContext> create(const EglOptions& options = {});

    EglContext(const EglContext&) = delete;
    EglContext& operator=(const EglContext&) = delete;
    EglContext(EglContext&& other) noexcept;
    EglContext& operator=(EglContext&& other) noexcept;
    ~EglContext();

    bool valid() const { return context_ != EGL_NO_CONTEXT; }
    const GlInfo& info() const { return info_; }
    std::string describe() const { return info_.describe(); }

    // Binds the context to the calling thread (it must not be current on another one).
    Status make_current() const;
    // Unbinds it from the calling thread.
    void release_current() const;
    bool is_current() const;

    EGLDisplay display() const { return display_; }
    EGLContext handle() const { return context_; }

  private:
    EglContext() = default;
    void destroy() noexcept;

    EGLDisplay display_ = EGL_NO_DISPLAY;  // counted: see acquire_display() in the .cpp
    EGLContext context_ = EGL_NO_CONTEXT;
    EGLSurface surface_ = EGL_NO_SURFACE;  // the 1×1 pbuffer, if any
    GlInfo info_;
};

}  // namespace vvr::render
