// Headless EGL context creation (egl_context.hpp).

#include "vvr/render/gl/egl_context.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <mutex>
#include <sstream>
#include <utility>
#include <vector>

#include <EGL/eglext.h>
#include <dlfcn.h>
#include <link.h>
#include <spdlog/spdlog.h>

#include "vvr/render/gl/gl_api.hpp"

#ifndef VVR_RENDER_DEBUG_DEFAULT
#define VVR_RENDER_DEBUG_DEFAULT 0
#endif

namespace vvr::render {
namespace {

#define VVR_EGL_NAME(e) \
    { e, #e }
constexpr struct {
    EGLint value;
    const char* name;
} kEglErrors[] = {
    VVR_EGL_NAME(EGL_SUCCESS),           VVR_EGL_NAME(EGL_NOT_INITIALIZED),
    VVR_EGL_NAME(EGL_BAD_ACCESS),        VVR_EGL_NAME(EGL_BAD_ALLOC),
    VVR_EGL_NAME(EGL_BAD_ATTRIBUTE),     VVR_EGL_NAME(EGL_BAD_CONFIG),
    VVR_EGL_NAME(EGL_BAD_CONTEXT),       VVR_EGL_NAME(EGL_BAD_CURRENT_SURFACE),
    VVR_EGL_NAME(EGL_BAD_DISPLAY),       VVR_EGL_NAME(EGL_BAD_MATCH),
    VVR_EGL_NAME(EGL_BAD_NATIVE_PIXMAP), VVR_EGL_NAME(EGL_BAD_NATIVE_WINDOW),
    VVR_EGL_NAME(EGL_BAD_PARAMETER),     VVR_EGL_NAME(EGL_BAD_SURFACE),
    VVR_EGL_NAME(EGL_CONTEXT_LOST),
};
#undef VVR_EGL_NAME

std::string egl_error_name(EGLint e) {
    for (const auto& n : kEglErrors) {
        if (n.value == e) return n.name;
    }
    char hex[16];
    std::snprintf(hex, sizeof hex, "0x%04X", static_cast<unsigned>(e));
    return hex;
}

std::string last_egl_error() { return egl_error_name(eglGetError()); }

bool has_extension(const char* list, std::string_view name) {
    if (list == nullptr) return false;
    std::string_view rest(list);
    while (!rest.empty()) {
        const auto end = rest.find(' ');
        if (rest.substr(0, end) == name) return true;
        if (end == std::string_view::npos) break;
        rest.remove_prefix(end + 1);
    }
    return false;
}

std::string or_empty(const char* s) { return s != nullptr ? s : ""; }

// Extension entry points. eglGetPlatformDisplayEXT, not the EGL 1.5 core eglGetPlatformDisplay:
// before any display exists GLVND can only dispatch the EXT one (PLATFORM.md).
struct EglApi {
    PFNEGLQUERYDEVICESEXTPROC query_devices = nullptr;
    PFNEGLQUERYDEVICESTRINGEXTPROC query_device_string = nullptr;
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_platform_display = nullptr;
    PFNEGLQUERYDISPLAYATTRIBEXTPROC query_display_attrib = nullptr;
    PFNEGLGETDISPLAYDRIVERNAMEPROC display_driver_name = nullptr;
    std::string client_extensions;

    static const EglApi& get() {
        static const EglApi api = [] {
            EglApi a;
            a.client_extensions = or_empty(eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS));
            const auto load = [](const char* name) { return eglGetProcAddress(name); };
            a.query_devices =
                reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(load("eglQueryDevicesEXT"));
            a.query_device_string =
                reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(load("eglQueryDeviceStringEXT"));
            a.get_platform_display =
                reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(load("eglGetPlatformDisplayEXT"));
            a.query_display_attrib =
                reinterpret_cast<PFNEGLQUERYDISPLAYATTRIBEXTPROC>(load("eglQueryDisplayAttribEXT"));
            a.display_driver_name =
                reinterpret_cast<PFNEGLGETDISPLAYDRIVERNAMEPROC>(load("eglGetDisplayDriverName"));
            return a;
        }();
        return api;
    }
    bool client_has(std::string_view ext) const {
        return has_extension(client_extensions.c_str(), ext);
    }
};

// eglInitialize/eglTerminate are not reference counted: there is one EGLDisplay per
// (platform, device) in a process, so two EglContexts on one display would otherwise end each
// other's display. Count here; terminate when the last user goes.
std::mutex& display_mutex() {
    static std::mutex mu;
    return mu;
}
std::map<EGLDisplay, int>& display_users() {  // guarded by display_mutex()
    static std::map<EGLDisplay, int> users;
    return users;
}

// Mesa loads its DRI driver on eglInitialize and unloads it on the last
// eglTerminate. Pin whatever driver is loaded for the rest of the process:
// a later display (a new context after the last one went) does not pay the
// driver's load again, and the blocks llvmpipe keeps in its static data stay
// reachable instead of showing up as leaks once the library is unmapped.
void pin_loaded_drivers() {
    dl_iterate_phdr(
        [](dl_phdr_info* info, std::size_t, void*) {
            const std::string_view name = info->dlpi_name ? info->dlpi_name : "";
            if (name.ends_with("_dri.so")) {
                if (void* h = dlopen(info->dlpi_name, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE))
                    dlclose(h);  // the NODELETE flag stays with the library
            }
            return 0;
        },
        nullptr);
}

bool acquire_display(EGLDisplay display) {
    std::lock_guard lock(display_mutex());
    int& users = display_users()[display];
    if (users == 0) {
        EGLint major = 0;
        EGLint minor = 0;
        if (eglInitialize(display, &major, &minor) != EGL_TRUE) {
            display_users().erase(display);
            return false;
        }
        pin_loaded_drivers();
    }
    ++users;
    return true;
}

void release_display(EGLDisplay display) noexcept {
    std::lock_guard lock(display_mutex());
    const auto it = display_users().find(display);
    if (it == display_users().end()) return;
    if (--it->second == 0) {
        eglTerminate(display);
        display_users().erase(it);
    }
}

// A display to try, initialised (and counted) while it is held.
struct Candidate {
    EGLDisplay display = EGL_NO_DISPLAY;
    EglPlatform platform = EglPlatform::device;
    std::string device;  // for GlInfo and errors
    int rank = 0;        // lower is better
};

// Rank of a device: NVIDIA 0, other hardware 1, software 3 (after surfaceless, 2).
int device_rank(const char* device_extensions, const std::string& name, EGLDisplay display) {
    const std::string vendor = or_empty(eglQueryString(display, EGL_VENDOR));
    if (has_extension(device_extensions, "EGL_NV_device_cuda") ||
        name.find("NVIDIA") != std::string::npos || vendor.find("NVIDIA") != std::string::npos) {
        return 0;
    }
    if (has_extension(device_extensions, "EGL_MESA_device_software")) return 3;
    return 1;
}

// What EGL tells about a device: its name where EGL_EXT_device_query_name exists, its DRM node,
// "software" for Mesa's software device.
std::string device_name(const EglApi& api, EGLDeviceEXT device) {
    const char* ext = api.query_device_string(device, EGL_EXTENSIONS);
    std::vector<std::string> parts;
#ifdef EGL_RENDERER_EXT
    if (has_extension(ext, "EGL_EXT_device_query_name")) {
        const std::string vendor = or_empty(api.query_device_string(device, EGL_VENDOR));
        const std::string renderer = or_empty(api.query_device_string(device, EGL_RENDERER_EXT));
        if (!vendor.empty() || !renderer.empty()) parts.push_back(vendor + " " + renderer);
    }
#endif
    if (has_extension(ext, "EGL_EXT_device_drm")) {
        const std::string file = or_empty(api.query_device_string(device, EGL_DRM_DEVICE_FILE_EXT));
        if (!file.empty()) parts.push_back(file);
    }
#ifdef EGL_DRM_RENDER_NODE_FILE_EXT
    if (has_extension(ext, "EGL_EXT_device_drm_render_node")) {
        const std::string node =
            or_empty(api.query_device_string(device, EGL_DRM_RENDER_NODE_FILE_EXT));
        if (!node.empty()) parts.push_back(node);
    }
#endif
    if (has_extension(ext, "EGL_NV_device_cuda")) parts.emplace_back("CUDA");
    if (has_extension(ext, "EGL_MESA_device_software")) parts.emplace_back("Mesa software device");
    std::string name;
    for (const std::string& p : parts) name += (name.empty() ? "" : ", ") + p;
    return name.empty() ? "unnamed device" : name;
}

void add_driver_name(const EglApi& api, EGLDisplay display, std::string& device) {
    if (api.display_driver_name == nullptr ||
        !has_extension(eglQueryString(display, EGL_EXTENSIONS), "EGL_MESA_query_driver")) {
        return;
    }
    if (const char* driver = api.display_driver_name(display)) {
        device += std::string(", driver ") + driver;
    }
}

// Initialised candidate displays, best first. Failures are appended to `tried`.
std::vector<Candidate> find_displays(EglPlatform platform, std::vector<std::string>& tried) {
    const EglApi& api = EglApi::get();
    std::vector<Candidate> found;
    if (api.get_platform_display == nullptr || !api.client_has("EGL_EXT_platform_base")) {
        tried.emplace_back("EGL_EXT_platform_base is missing: no headless platform");
        return found;
    }

    if (platform != EglPlatform::surfaceless) {
        const bool enumerable =
            api.query_devices != nullptr && api.query_device_string != nullptr &&
            api.client_has("EGL_EXT_platform_device") &&
            (api.client_has("EGL_EXT_device_enumeration") || api.client_has("EGL_EXT_device_base"));
        EGLint count = 0;
        std::vector<EGLDeviceEXT> devices;
        if (!enumerable) {
            tried.emplace_back(
                "device: EGL_EXT_device_enumeration/EGL_EXT_platform_device missing");
        } else if (api.query_devices(0, nullptr, &count) != EGL_TRUE || count <= 0) {
            tried.emplace_back("device: no EGL devices");
        } else {
            devices.resize(static_cast<std::size_t>(count));
            api.query_devices(count, devices.data(), &count);
            devices.resize(static_cast<std::size_t>(std::max(count, 0)));
        }
        for (std::size_t i = 0; i < devices.size(); ++i) {
            const std::string name = device_name(api, devices[i]);
            const std::string label = "device " + std::to_string(i) + " (" + name + ")";
            const EGLDisplay display =
                api.get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
            if (display == EGL_NO_DISPLAY) {
                tried.push_back(label + ": no display: " + last_egl_error());
                continue;
            }
            if (!acquire_display(display)) {
                tried.push_back(label + ": eglInitialize failed: " + last_egl_error());
                continue;
            }
            Candidate c{display, EglPlatform::device, name, 0};
            c.rank =
                device_rank(api.query_device_string(devices[i], EGL_EXTENSIONS), name, display);
            add_driver_name(api, display, c.device);
            found.push_back(std::move(c));
        }
    }

    if (platform != EglPlatform::device) {
        if (!api.client_has("EGL_MESA_platform_surfaceless")) {
            tried.emplace_back("surfaceless: EGL_MESA_platform_surfaceless missing");
        } else if (const EGLDisplay display = api.get_platform_display(
                       EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
                   display == EGL_NO_DISPLAY) {
            tried.push_back("surfaceless: no display: " + last_egl_error());
        } else if (!acquire_display(display)) {
            tried.push_back("surfaceless: eglInitialize failed: " + last_egl_error());
        } else {
            Candidate c{display, EglPlatform::surfaceless, "", 2};
            EGLAttrib device = 0;
            if (api.query_display_attrib != nullptr &&
                api.query_display_attrib(display, EGL_DEVICE_EXT, &device) == EGL_TRUE &&
                device != 0) {
                c.device = device_name(api, reinterpret_cast<EGLDeviceEXT>(device));
            } else {
                c.device = "no device";
            }
            add_driver_name(api, display, c.device);
            found.push_back(std::move(c));
        }
    }

    std::stable_sort(found.begin(), found.end(),
                     [](const Candidate& a, const Candidate& b) { return a.rank < b.rank; });
    return found;
}

void APIENTRY log_gl_message(GLenum source, GLenum type, GLuint id, GLenum severity, GLsizei length,
                             const GLchar* message, const void*) noexcept {
    const char* src = "other";
    switch (source) {
        case GL_DEBUG_SOURCE_API:
            src = "api";
            break;
        case GL_DEBUG_SOURCE_WINDOW_SYSTEM:
            src = "window system";
            break;
        case GL_DEBUG_SOURCE_SHADER_COMPILER:
            src = "shader compiler";
            break;
        case GL_DEBUG_SOURCE_THIRD_PARTY:
            src = "third party";
            break;
        case GL_DEBUG_SOURCE_APPLICATION:
            src = "application";
            break;
        default:
            break;
    }
    const std::string_view text(message, length >= 0 ? static_cast<std::size_t>(length)
                                                     : std::char_traits<char>::length(message));
    const auto log = [&](spdlog::level::level_enum level, const char* kind) {
        spdlog::log(level, "GL {} ({}, id {}): {}", kind, src, id, text);
    };
    // Compile and link logs come back from build_program() mapped to file and line; the raw
    // driver text here would only repeat them with the wrong line numbers.
    if (source == GL_DEBUG_SOURCE_SHADER_COMPILER) {
        log(spdlog::level::debug, "shader compiler");
        return;
    }
    switch (type) {
        case GL_DEBUG_TYPE_ERROR:
            log(spdlog::level::err, "error");
            return;
        case GL_DEBUG_TYPE_PERFORMANCE:
            log(spdlog::level::debug, "performance");
            return;
        case GL_DEBUG_TYPE_DEPRECATED_BEHAVIOR:
            log(spdlog::level::warn, "deprecated");
            return;
        case GL_DEBUG_TYPE_UNDEFINED_BEHAVIOR:
            log(spdlog::level::warn, "undefined behaviour");
            return;
        case GL_DEBUG_TYPE_PORTABILITY:
            log(spdlog::level::info, "portability");
            return;
        default:
            break;
    }
    log(severity == GL_DEBUG_SEVERITY_HIGH ? spdlog::level::warn : spdlog::level::debug, "message");
}

std::string gl_string(GLenum name) {
    const auto* s = reinterpret_cast<const char*>(glGetString(name));
    return s != nullptr ? s : "";
}

GLint gl_int(GLenum name) {
    GLint v = 0;
    glGetIntegerv(name, &v);
    return v;
}

bool gl_has_extension(std::string_view name) {
    const GLint n = gl_int(GL_NUM_EXTENSIONS);
    for (GLint i = 0; i < n; ++i) {
        const auto* e =
            reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
        if (e != nullptr && name == e) return true;
    }
    return false;
}

}  // namespace

std::string_view to_string(EglPlatform platform) {
    switch (platform) {
        case EglPlatform::automatic:
            return "auto";
        case EglPlatform::device:
            return "device";
        case EglPlatform::surfaceless:
            return "surfaceless";
    }
    return "?";
}

Result<EglPlatform> parse_egl_platform(std::string_view text) {
    for (const EglPlatform p :
         {EglPlatform::automatic, EglPlatform::device, EglPlatform::surfaceless}) {
        if (text == to_string(p)) return p;
    }
    return usage_error("EGL platform \"" + std::string(text) +
                       "\": expected auto, device or surfaceless");
}

std::string GlInfo::describe() const {
    std::ostringstream out;
    out << "EGL:        " << egl_version << " (" << egl_vendor << "), platform " << platform << "\n"
        << "device:     " << device << "\n"
        << "context:    OpenGL " << gl_major << "." << gl_minor << " core, "
        << (surfaceless ? "surfaceless" : "1x1 pbuffer") << ", debug output "
        << (debug_output ? "on" : "off") << "\n"
        << "GL vendor:  " << gl_vendor << "\n"
        << "renderer:   " << gl_renderer << "\n"
        << "GL version: " << gl_version << "\n"
        << "GLSL:       " << glsl_version << "\n"
        << "limits:     2D texture " << max_texture_size << ", 3D texture " << max_3d_texture_size
        << ", array layers " << max_array_texture_layers;
    return out.str();
}

Result<EglContext> EglContext::create(const EglOptions& options) {
    const bool debug = options.debug.value_or(VVR_RENDER_DEBUG_DEFAULT != 0);
    std::vector<std::string> tried;
    std::vector<Candidate> candidates = find_displays(options.platform, tried);
    const auto summary = [&tried] {
        std::string s;
        for (const std::string& t : tried) s += "; " + t;
        return s.empty() ? std::string() : " (" + s.substr(2) + ")";
    };
    if (candidates.empty()) {
        const char* which = options.platform == EglPlatform::device        ? "device"
                            : options.platform == EglPlatform::surfaceless ? "surfaceless"
                                                                           : "device, surfaceless";
        return runtime_error(std::string("EGL: no display could be created (tried ") + which + ")" +
                             summary());
    }

    // The first candidate that gives a context wins; the others are released.
    std::optional<EglContext> made;
    std::string failed_on;
    for (Candidate& c : candidates) {
        if (made) {
            release_display(c.display);
            continue;
        }
        const std::string label = std::string(to_string(c.platform)) + " (" + c.device + ")";
        EglContext ctx;
        ctx.display_ = c.display;  // the context owns the display reference from here on
        if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
            tried.push_back(label + ": eglBindAPI(EGL_OPENGL_API) failed: " + last_egl_error());
            continue;
        }
        const char* display_ext = eglQueryString(c.display, EGL_EXTENSIONS);
        const bool surfaceless =
            !options.force_pbuffer && has_extension(display_ext, "EGL_KHR_surfaceless_context");

        const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE,
                                         EGL_OPENGL_BIT,  //
                                         EGL_SURFACE_TYPE,
                                         surfaceless ? 0 : EGL_PBUFFER_BIT,  //
                                         EGL_RED_SIZE,
                                         8,
                                         EGL_GREEN_SIZE,
                                         8,
                                         EGL_BLUE_SIZE,
                                         8,  //
                                         EGL_NONE};
        EGLConfig config = nullptr;
        EGLint configs = 0;
        if (eglChooseConfig(c.display, config_attribs, &config, 1, &configs) != EGL_TRUE ||
            configs < 1) {
            tried.push_back(label + ": no EGL config for desktop OpenGL" +
                            (surfaceless ? "" : " with pbuffers") + ": " + last_egl_error());
            continue;
        }

        // 4.5 core, else 4.3 core; a debug context if asked for, else (and as a last resort) not.
        struct Attempt {
            int major;
            int minor;
            bool debug;
        };
        std::vector<Attempt> attempts = {{4, 5, debug}, {4, 3, debug}};
        if (debug) attempts.insert(attempts.end(), {{4, 5, false}, {4, 3, false}});
        std::string context_errors;
        bool debug_context = false;
        for (const Attempt& a : attempts) {
            const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION_KHR,
                                      a.major,
                                      EGL_CONTEXT_MINOR_VERSION_KHR,
                                      a.minor,
                                      EGL_CONTEXT_OPENGL_PROFILE_MASK_KHR,
                                      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT_KHR,
                                      EGL_CONTEXT_FLAGS_KHR,
                                      a.debug ? EGL_CONTEXT_OPENGL_DEBUG_BIT_KHR : 0,
                                      EGL_NONE};
            ctx.context_ = eglCreateContext(c.display, config, EGL_NO_CONTEXT, attribs);
            if (ctx.context_ != EGL_NO_CONTEXT) {
                debug_context = a.debug;
                break;
            }
            context_errors += (context_errors.empty() ? "" : ", ") + std::to_string(a.major) + "." +
                              std::to_string(a.minor) + (a.debug ? " debug: " : ": ") +
                              last_egl_error();
        }
        if (ctx.context_ == EGL_NO_CONTEXT) {
            failed_on = c.device;
            tried.push_back(label + ": eglCreateContext failed (" + context_errors + ")");
            continue;
        }
        if (debug && !debug_context) {
            spdlog::warn("EGL: {}: no debug context ({}); GL messages are not logged", label,
                         context_errors);
        }

        if (!surfaceless) {
            const EGLint pbuffer_attribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
            ctx.surface_ = eglCreatePbufferSurface(c.display, config, pbuffer_attribs);
            if (ctx.surface_ == EGL_NO_SURFACE) {
                tried.push_back(label + ": eglCreatePbufferSurface failed: " + last_egl_error());
                continue;
            }
        }
        if (Status s = ctx.make_current(); !s) {
            tried.push_back(label + ": " + s.error().message);
            continue;
        }

        GlInfo& info = ctx.info_;
        info.egl_vendor = or_empty(eglQueryString(c.display, EGL_VENDOR));
        info.egl_version = or_empty(eglQueryString(c.display, EGL_VERSION));
        info.platform = std::string(to_string(c.platform));
        info.device = c.device;
        info.gl_vendor = gl_string(GL_VENDOR);
        info.gl_renderer = gl_string(GL_RENDERER);
        info.gl_version = gl_string(GL_VERSION);
        info.glsl_version = gl_string(GL_SHADING_LANGUAGE_VERSION);
        info.gl_major = gl_int(GL_MAJOR_VERSION);
        info.gl_minor = gl_int(GL_MINOR_VERSION);
        info.max_texture_size = gl_int(GL_MAX_TEXTURE_SIZE);
        info.max_3d_texture_size = gl_int(GL_MAX_3D_TEXTURE_SIZE);
        info.max_array_texture_layers = gl_int(GL_MAX_ARRAY_TEXTURE_LAYERS);
        info.surfaceless = surfaceless;

        // Everything uses direct state access: core in 4.5, an extension on 4.3 drivers.
        const int version = info.gl_major * 10 + info.gl_minor;
        if (version < 43 || (version < 45 && !gl_has_extension("GL_ARB_direct_state_access"))) {
            failed_on = info.gl_renderer;
            tried.push_back(label + ": OpenGL " + info.gl_version + " on " + info.gl_renderer +
                            " (vvr needs 4.5, or 4.3 with GL_ARB_direct_state_access)");
            continue;
        }

        if (debug_context) {
            glEnable(GL_DEBUG_OUTPUT);
            glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);  // messages on the calling stack: debuggable
            glDebugMessageCallback(log_gl_message, nullptr);
            // Notifications are chatter (NVIDIA reports every buffer placement).
            glDebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DEBUG_SEVERITY_NOTIFICATION, 0,
                                  nullptr, GL_FALSE);
            info.debug_output = true;
        }
        // Tight rows for uploads and readbacks of any width (R8 frames of odd widths).
        glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
        glPixelStorei(GL_PACK_ALIGNMENT, 1);

        made.emplace(std::move(ctx));
    }
    if (made) return std::move(*made);

    if (!failed_on.empty()) {
        return runtime_error("EGL: OpenGL 4.3 core context not available on " + failed_on +
                             summary());
    }
    return runtime_error("EGL: no OpenGL context could be created" + summary());
}

EglContext::EglContext(EglContext&& other) noexcept
    : display_(std::exchange(other.display_, EGL_NO_DISPLAY)),
      context_(std::exchange(other.context_, EGL_NO_CONTEXT)),
      surface_(std::exchange(other.surface_, EGL_NO_SURFACE)),
      info_(std::exchange(other.info_, {})) {}

EglContext& EglContext::operator=(EglContext&& other) noexcept {
    if (this != &other) {
        destroy();
        display_ = std::exchange(other.display_, EGL_NO_DISPLAY);
        context_ = std::exchange(other.context_, EGL_NO_CONTEXT);
        surface_ = std::exchange(other.surface_, EGL_NO_SURFACE);
        info_ = std::exchange(other.info_, {});
    }
    return *this;
}

EglContext::~EglContext() { destroy(); }

void EglContext::destroy() noexcept {
    if (display_ == EGL_NO_DISPLAY) return;
    if (context_ != EGL_NO_CONTEXT && eglGetCurrentContext() == context_) {
        eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
    if (surface_ != EGL_NO_SURFACE) eglDestroySurface(display_, surface_);
    if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
    release_display(display_);
    // Frees EGL's per-thread state, unless another context is still bound on this thread.
    if (eglGetCurrentContext() == EGL_NO_CONTEXT) eglReleaseThread();
    display_ = EGL_NO_DISPLAY;
    context_ = EGL_NO_CONTEXT;
    surface_ = EGL_NO_SURFACE;
}

Status EglContext::make_current() const {
    if (!valid()) return usage_error("EGL: make_current on an empty context");
    if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE ||
        eglMakeCurrent(display_, surface_, surface_, context_) != EGL_TRUE) {
        return runtime_error("EGL: eglMakeCurrent failed: " + last_egl_error());
    }
    return {};
}

void EglContext::release_current() const {
    if (is_current()) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

bool EglContext::is_current() const { return valid() && eglGetCurrentContext() == context_; }

}  // namespace vvr::render
