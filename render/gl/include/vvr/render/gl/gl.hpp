#pragma once

// Move-only owners of OpenGL objects (STYLE.md "GPU resources"): copies are deleted, a move
// leaves the source empty (id 0), the destructor deletes a non-zero name and never throws.
// Creation that can fail is a factory returning Result. Everything here uses direct state
// access (GL 4.5, or 4.3 with GL_ARB_direct_state_access; EglContext checks for it).
//
// Thread: every function here, destructors included, must run on the thread where the owning
// EglContext is current, and before that context is destroyed.

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <glm/glm.hpp>
#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/render/gl/gl_api.hpp"

namespace vvr::render {

// "GL_INVALID_OPERATION", "GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT", "GL_RGBA8", ... for errors,
// framebuffer statuses and common texture formats; the hex value for anything else.
std::string gl_enum_name(GLenum value);

// Drains glGetError(); an error naming `what` and every pending error, if there was one.
Status check_gl_errors(std::string_view what);

namespace detail {

// Owns one GL object name; Delete frees it. The base of the wrappers below.
template <void (*Delete)(GLuint)>
class GlName {
  public:
    GlName() = default;
    explicit GlName(GLuint id) : id_(id) {}
    GlName(const GlName&) = delete;
    GlName& operator=(const GlName&) = delete;
    GlName(GlName&& other) noexcept : id_(std::exchange(other.id_, 0)) {}
    GlName& operator=(GlName&& other) noexcept {
        if (this != &other) {
            reset();
            id_ = std::exchange(other.id_, 0);
        }
        return *this;
    }
    ~GlName() { reset(); }

    GLuint get() const { return id_; }
    void reset() noexcept {
        if (id_ != 0) Delete(std::exchange(id_, 0));
    }

  private:
    GLuint id_ = 0;
};

void delete_texture(GLuint id) noexcept;
void delete_buffer(GLuint id) noexcept;
void delete_framebuffer(GLuint id) noexcept;
void delete_renderbuffer(GLuint id) noexcept;
void delete_vertex_array(GLuint id) noexcept;
void delete_shader(GLuint id) noexcept;
void delete_program(GLuint id) noexcept;
void delete_query(GLuint id) noexcept;

}  // namespace detail

enum class TextureTarget : GLenum {
    tex_1d = GL_TEXTURE_1D,
    tex_2d = GL_TEXTURE_2D,
    tex_2d_array = GL_TEXTURE_2D_ARRAY,
    tex_3d = GL_TEXTURE_3D,
};

std::string_view to_string(TextureTarget target);  // "1D", "2D", "2D array", "3D"

// Immutable-storage texture. Size is (width, 1, 1) for 1D, (width, height, 1) for 2D,
// (width, height, layers) for a 2D array and (width, height, depth) for 3D.
class Texture {
  public:
    // Allocates `levels` mip levels of `internal_format` (GL_R8, GL_R16F, GL_RGBA8, ...).
    // Sizes beyond the context's limits, a wrong level count or GL_OUT_OF_MEMORY are errors
    // naming the texture and the limit. Filtering starts linear (nearest for integer formats is
    // the caller's business), wrapping clamp-to-edge.
    static Result<Texture> create(TextureTarget target, GLenum internal_format, glm::ivec3 size,
                                  int levels = 1);

    Texture() = default;
    Texture(Texture&& other) noexcept;
    Texture& operator=(Texture&& other) noexcept;

    GLuint id() const { return name_.get(); }
    bool empty() const { return id() == 0; }
    TextureTarget target() const { return target_; }
    GLenum internal_format() const { return format_; }
    glm::ivec3 size() const { return size_; }
    int levels() const { return levels_; }

    // Uploads a box of texels: `offset` and `extent` as `size` above, `pixels` tightly packed
    // (EglContext sets GL_UNPACK_ALIGNMENT to 1) in `format`/`type` (GL_RED/GL_UNSIGNED_BYTE ...).
    void upload(glm::ivec3 offset, glm::ivec3 extent, GLenum format, GLenum type,
                const void* pixels, int level = 0);

    void set_filter(GLenum min_filter, GLenum mag_filter);
    void set_wrap(GLenum wrap);  // all axes
    void bind(GLuint unit) const;

  private:
    detail::GlName<detail::delete_texture> name_;
    TextureTarget target_ = TextureTarget::tex_2d;
    GLenum format_ = 0;
    glm::ivec3 size_{0};
    int levels_ = 0;
};

// Immutable-storage buffer (glNamedBufferStorage).
class Buffer {
  public:
    // `bytes` > 0; `data` may be null. The default flags allow upload().
    static Result<Buffer> create(std::size_t bytes, const void* data = nullptr,
                                 GLbitfield flags = GL_DYNAMIC_STORAGE_BIT);

    Buffer() = default;
    Buffer(Buffer&& other) noexcept;
    Buffer& operator=(Buffer&& other) noexcept;

    GLuint id() const { return name_.get(); }
    bool empty() const { return id() == 0; }
    std::size_t size() const { return size_; }

    void upload(std::size_t offset, std::size_t bytes, const void* data);   // needs DYNAMIC_STORAGE
    void download(std::size_t offset, std::size_t bytes, void* out) const;  // waits for the GPU
    void bind_base(GLenum target,
                   GLuint index) const;  // GL_SHADER_STORAGE_BUFFER, GL_UNIFORM_BUFFER

  private:
    detail::GlName<detail::delete_buffer> name_;
    std::size_t size_ = 0;
};

class Renderbuffer {
  public:
    static Result<Renderbuffer> create(GLenum internal_format, glm::ivec2 size, int samples = 0);

    Renderbuffer() = default;
    Renderbuffer(Renderbuffer&& other) noexcept;
    Renderbuffer& operator=(Renderbuffer&& other) noexcept;

    GLuint id() const { return name_.get(); }
    bool empty() const { return id() == 0; }
    GLenum internal_format() const { return format_; }
    glm::ivec2 size() const { return size_; }

  private:
    detail::GlName<detail::delete_renderbuffer> name_;
    GLenum format_ = 0;
    glm::ivec2 size_{0};
};

// A framebuffer object; all rendering goes into these (the context may have no default
// framebuffer at all). It remembers what is attached so that readback can check it.
class Framebuffer {
  public:
    static constexpr int kMaxColour = 8;

    static Framebuffer create();

    Framebuffer() = default;
    Framebuffer(Framebuffer&& other) noexcept;
    Framebuffer& operator=(Framebuffer&& other) noexcept;

    GLuint id() const { return name_.get(); }
    bool empty() const { return id() == 0; }

    // Attaching colour `index` also makes it one of the draw buffers. `layer` picks the slice
    // of a 3D or array texture (-1: all layers, a layered attachment).
    void attach_colour(int index, const Texture& texture, int level = 0, int layer = -1);
    void attach_colour(int index, const Renderbuffer& renderbuffer);
    void attach_depth(const Texture& texture, int level = 0);
    void attach_depth(const Renderbuffer& renderbuffer);

    // glCheckNamedFramebufferStatus; the error names the status (..._INCOMPLETE_ATTACHMENT ...).
    Status check_complete() const;

    // Binds for drawing and reading and sets the viewport to the attachments' size.
    void bind() const;
    glm::ivec2 size() const { return size_; }

    struct Attachment {
        GLenum internal_format = 0;  // 0: nothing attached
        glm::ivec2 size{0};
    };
    const Attachment& colour(int index) const;

  private:
    void attached(int index, GLenum format, glm::ivec2 size);

    detail::GlName<detail::delete_framebuffer> name_;
    std::array<Attachment, kMaxColour> colour_{};
    glm::ivec2 size_{0};
};

// The target of a pass whose colour and depth a later pass samples: GL_RGBA8 colour and
// GL_DEPTH_COMPONENT24 depth textures of one size, both filtered nearest so that the later pass
// reads each pixel's own texel, attached to one framebuffer.
struct ColourDepthTarget {
    // Errors are Texture::create's, or the framebuffer's being incomplete.
    static Result<ColourDepthTarget> create(glm::ivec2 size);

    Texture colour;
    Texture depth;
    Framebuffer framebuffer;
};

// Binds nothing but is required for any draw call in a core profile, e.g. the full-screen
// triangle of shaders/common/fullscreen.vert.glsl.
class VertexArray {
  public:
    static VertexArray create();

    GLuint id() const { return name_.get(); }
    bool empty() const { return id() == 0; }
    void bind() const;

  private:
    detail::GlName<detail::delete_vertex_array> name_;
};

class Shader {
  public:
    // An empty shader object of `stage` (GL_VERTEX_SHADER, ...); compiling is program.hpp's job.
    static Shader create(GLenum stage);

    GLuint id() const { return name_.get(); }
    bool empty() const { return id() == 0; }

  private:
    detail::GlName<detail::delete_shader> name_;
};

// A linked program; build one with build_program() (program.hpp). Uniform setters go through
// glProgramUniform*, so the program need not be in use; an unknown name is ignored, as in GL.
class Program {
  public:
    static Program create();

    GLuint id() const { return name_.get(); }
    bool empty() const { return id() == 0; }
    void use() const;
    GLint uniform_location(const char* name) const;

    void set(const char* name, int v) const;
    void set(const char* name, unsigned v) const;
    void set(const char* name, float v) const;
    void set(const char* name, const glm::vec2& v) const;
    void set(const char* name, const glm::vec3& v) const;
    void set(const char* name, const glm::vec4& v) const;
    void set(const char* name, const glm::ivec2& v) const;
    void set(const char* name, const glm::ivec3& v) const;
    void set(const char* name, const glm::mat3& v) const;
    void set(const char* name, const glm::mat4& v) const;

  private:
    detail::GlName<detail::delete_program> name_;
};

// GPU time of the commands between begin() and end() (GL_TIME_ELAPSED). On llvmpipe it is not
// worth much: the first query of a context reads as an absolute time (~10^13 ns), later ones
// time the queueing of commands, not their rasterisation; time glFinish() on the CPU there.
class TimerQuery {
  public:
    static TimerQuery create();

    GLuint id() const { return name_.get(); }
    bool empty() const { return id() == 0; }
    void begin() const;
    void end() const;
    bool available() const;            // the result is ready
    std::uint64_t elapsed_ns() const;  // waits for the result

  private:
    detail::GlName<detail::delete_query> name_;
};

// A fence after the commands issued so far (glFenceSync).
class Fence {
  public:
    static Fence insert();

    Fence() = default;
    Fence(const Fence&) = delete;
    Fence& operator=(const Fence&) = delete;
    Fence(Fence&& other) noexcept : sync_(std::exchange(other.sync_, nullptr)) {}
    Fence& operator=(Fence&& other) noexcept;
    ~Fence();

    GLsync get() const { return sync_; }
    bool empty() const { return sync_ == nullptr; }
    // Flushes and waits up to `timeout`; true once the fence has signalled.
    bool wait(std::chrono::nanoseconds timeout) const;
    bool signaled() const;

  private:
    GLsync sync_ = nullptr;
};

// Draws the full-screen triangle (3 vertices from gl_VertexID) with `vao` bound.
void draw_fullscreen_triangle(const VertexArray& vao);

// The GL_RGBA8 colour attachment `index` of `fb`, read back whole. Errors name what does not
// fit: no attachment, another format, an incomplete framebuffer, a GL error.
// As GL stores it: rows bottom-up (row 0 is y = 0), 4 bytes a pixel, tightly packed.
Result<std::vector<std::uint8_t>> read_rgba8(const Framebuffer& fb, int index = 0);
// As a picture: CV_8UC4 in RGBA order, rows top-down (row 0 is the top of the image).
Result<cv::Mat> read_rgba8_image(const Framebuffer& fb, int index = 0);

}  // namespace vvr::render
