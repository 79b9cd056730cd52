// RAII wrappers of GL objects and the small helpers around them (gl.hpp).

#include "vvr/render/gl/gl.hpp"

#include <algorithm>
#include <bit>
#include <cstdio>
#include <cstring>

#include <glm/gtc/type_ptr.hpp>
#include <opencv2/core.hpp>

namespace vvr::render {
namespace {

GLint get_int(GLenum pname) {
    GLint v = 0;
    glGetIntegerv(pname, &v);
    return v;
}

std::string size_text(TextureTarget target, glm::ivec3 s) {
    switch (target) {
        case TextureTarget::tex_1d:
            return std::to_string(s.x);
        case TextureTarget::tex_2d:
            return std::to_string(s.x) + "x" + std::to_string(s.y);
        case TextureTarget::tex_2d_array:
            return std::to_string(s.x) + "x" + std::to_string(s.y) + "x" + std::to_string(s.z) +
                   " layers";
        case TextureTarget::tex_3d:
            return std::to_string(s.x) + "x" + std::to_string(s.y) + "x" + std::to_string(s.z);
    }
    return "?";
}

// Names for errors, framebuffer statuses and the common formats.
#define VVR_GL_NAME(e) \
    { e, #e }
constexpr struct {
    GLenum value;
    const char* name;
} kGlNames[] = {
    VVR_GL_NAME(GL_NO_ERROR),
    VVR_GL_NAME(GL_INVALID_ENUM),
    VVR_GL_NAME(GL_INVALID_VALUE),
    VVR_GL_NAME(GL_INVALID_OPERATION),
    VVR_GL_NAME(GL_INVALID_FRAMEBUFFER_OPERATION),
    VVR_GL_NAME(GL_OUT_OF_MEMORY),
    VVR_GL_NAME(GL_STACK_UNDERFLOW),
    VVR_GL_NAME(GL_STACK_OVERFLOW),
    VVR_GL_NAME(GL_CONTEXT_LOST),
    VVR_GL_NAME(GL_FRAMEBUFFER_COMPLETE),
    VVR_GL_NAME(GL_FRAMEBUFFER_UNDEFINED),
    VVR_GL_NAME(GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT),
    VVR_GL_NAME(GL_FRAMEBUFFER_INCOMPLETE_MISSING_ATTACHMENT),
    VVR_GL_NAME(GL_FRAMEBUFFER_INCOMPLETE_DRAW_BUFFER),
    VVR_GL_NAME(GL_FRAMEBUFFER_INCOMPLETE_READ_BUFFER),
    VVR_GL_NAME(GL_FRAMEBUFFER_UNSUPPORTED),
    VVR_GL_NAME(GL_FRAMEBUFFER_INCOMPLETE_MULTISAMPLE),
    VVR_GL_NAME(GL_FRAMEBUFFER_INCOMPLETE_LAYER_TARGETS),
    VVR_GL_NAME(GL_R8),
    VVR_GL_NAME(GL_RG8),
    VVR_GL_NAME(GL_RGB8),
    VVR_GL_NAME(GL_RGBA8),
    VVR_GL_NAME(GL_SRGB8_ALPHA8),
    VVR_GL_NAME(GL_R16),
    VVR_GL_NAME(GL_R16F),
    VVR_GL_NAME(GL_RG16F),
    VVR_GL_NAME(GL_RGBA16F),
    VVR_GL_NAME(GL_R32F),
    VVR_GL_NAME(GL_RG32F),
    VVR_GL_NAME(GL_RGBA32F),
    VVR_GL_NAME(GL_R8UI),
    VVR_GL_NAME(GL_R32UI),
    VVR_GL_NAME(GL_DEPTH_COMPONENT16),
    VVR_GL_NAME(GL_DEPTH_COMPONENT24),
    VVR_GL_NAME(GL_DEPTH_COMPONENT32F),
    VVR_GL_NAME(GL_DEPTH24_STENCIL8),
};
#undef VVR_GL_NAME

}  // namespace

std::string gl_enum_name(GLenum value) {
    for (const auto& n : kGlNames) {
        if (n.value == value) return n.name;
    }
    char hex[16];
    std::snprintf(hex, sizeof hex, "0x%04X", value);
    return hex;
}

Status check_gl_errors(std::string_view what) {
    std::string errors;
    // Bounded: a lost context may report errors forever.
    for (int i = 0; i < 16; ++i) {
        const GLenum e = glGetError();
        if (e == GL_NO_ERROR) break;
        errors += (errors.empty() ? "" : ", ") + gl_enum_name(e);
    }
    if (errors.empty()) return {};
    return runtime_error(std::string(what) + ": " + errors);
}

namespace detail {

void delete_texture(GLuint id) noexcept { glDeleteTextures(1, &id); }
void delete_buffer(GLuint id) noexcept { glDeleteBuffers(1, &id); }
void delete_framebuffer(GLuint id) noexcept { glDeleteFramebuffers(1, &id); }
void delete_renderbuffer(GLuint id) noexcept { glDeleteRenderbuffers(1, &id); }
void delete_vertex_array(GLuint id) noexcept { glDeleteVertexArrays(1, &id); }
void delete_shader(GLuint id) noexcept { glDeleteShader(id); }
void delete_program(GLuint id) noexcept { glDeleteProgram(id); }
void delete_query(GLuint id) noexcept { glDeleteQueries(1, &id); }

}  // namespace detail

// --- Texture ---------------------------------------------------------------------------------

std::string_view to_string(TextureTarget target) {
    switch (target) {
        case TextureTarget::tex_1d:
            return "1D";
        case TextureTarget::tex_2d:
            return "2D";
        case TextureTarget::tex_2d_array:
            return "2D array";
        case TextureTarget::tex_3d:
            return "3D";
    }
    return "?";
}

Result<Texture> Texture::create(TextureTarget target, GLenum internal_format, glm::ivec3 size,
                                int levels) {
    const std::string what = std::string("texture ") + std::string(to_string(target)) + " " +
                             size_text(target, size) + " (format " + gl_enum_name(internal_format) +
                             ")";
    const bool has_y = target != TextureTarget::tex_1d;
    const bool has_z = target == TextureTarget::tex_2d_array || target == TextureTarget::tex_3d;
    if (size.x < 1 || size.y < 1 || size.z < 1 || (!has_y && size.y != 1) ||
        (!has_z && size.z != 1)) {
        return usage_error(what + ": sizes must be >= 1, and 1 on the axes the target lacks");
    }
    const GLint max_side =
        get_int(target == TextureTarget::tex_3d ? GL_MAX_3D_TEXTURE_SIZE : GL_MAX_TEXTURE_SIZE);
    const int largest =
        std::max({size.x, has_y ? size.y : 1, target == TextureTarget::tex_3d ? size.z : 1});
    if (largest > max_side) {
        return runtime_error(
            what + ": larger than this context allows (" +
            (target == TextureTarget::tex_3d ? "GL_MAX_3D_TEXTURE_SIZE " : "GL_MAX_TEXTURE_SIZE ") +
            std::to_string(max_side) + ")");
    }
    if (target == TextureTarget::tex_2d_array) {
        const GLint max_layers = get_int(GL_MAX_ARRAY_TEXTURE_LAYERS);
        if (size.z > max_layers) {
            return runtime_error(what + ": more layers than GL_MAX_ARRAY_TEXTURE_LAYERS " +
                                 std::to_string(max_layers));
        }
    }
    const int max_levels = std::bit_width(static_cast<unsigned>(largest));
    if (levels < 1 || levels > max_levels) {
        return usage_error(what + ": " + std::to_string(levels) + " mip levels (expected 1.." +
                           std::to_string(max_levels) + ")");
    }

    (void)glGetError();  // report only what the calls below cause
    GLuint id = 0;
    glCreateTextures(static_cast<GLenum>(target), 1, &id);
    Texture t;
    t.name_ = detail::GlName<detail::delete_texture>(id);
    switch (target) {
        case TextureTarget::tex_1d:
            glTextureStorage1D(id, levels, internal_format, size.x);
            break;
        case TextureTarget::tex_2d:
            glTextureStorage2D(id, levels, internal_format, size.x, size.y);
            break;
        case TextureTarget::tex_2d_array:
        case TextureTarget::tex_3d:
            glTextureStorage3D(id, levels, internal_format, size.x, size.y, size.z);
            break;
    }
    if (Status s = check_gl_errors(what); !s) return s.error();
    t.target_ = target;
    t.format_ = internal_format;
    t.size_ = size;
    t.levels_ = levels;
    t.set_filter(GL_LINEAR, GL_LINEAR);
    t.set_wrap(GL_CLAMP_TO_EDGE);
    return t;
}

Texture::Texture(Texture&& other) noexcept
    : name_(std::move(other.name_)),
      target_(std::exchange(other.target_, TextureTarget::tex_2d)),
      format_(std::exchange(other.format_, 0)),
      size_(std::exchange(other.size_, glm::ivec3(0))),
      levels_(std::exchange(other.levels_, 0)) {}

Texture& Texture::operator=(Texture&& other) noexcept {
    if (this != &other) {
        name_ = std::move(other.name_);
        target_ = std::exchange(other.target_, TextureTarget::tex_2d);
        format_ = std::exchange(other.format_, 0);
        size_ = std::exchange(other.size_, glm::ivec3(0));
        levels_ = std::exchange(other.levels_, 0);
    }
    return *this;
}

void Texture::upload(glm::ivec3 offset, glm::ivec3 extent, GLenum format, GLenum type,
                     const void* pixels, int level) {
    VVR_CHECK(!empty());
    switch (target_) {
        case TextureTarget::tex_1d:
            glTextureSubImage1D(id(), level, offset.x, extent.x, format, type, pixels);
            break;
        case TextureTarget::tex_2d:
            glTextureSubImage2D(id(), level, offset.x, offset.y, extent.x, extent.y, format, type,
                                pixels);
            break;
        case TextureTarget::tex_2d_array:
        case TextureTarget::tex_3d:
            glTextureSubImage3D(id(), level, offset.x, offset.y, offset.z, extent.x, extent.y,
                                extent.z, format, type, pixels);
            break;
    }
}

void Texture::set_filter(GLenum min_filter, GLenum mag_filter) {
    glTextureParameteri(id(), GL_TEXTURE_MIN_FILTER, static_cast<GLint>(min_filter));
    glTextureParameteri(id(), GL_TEXTURE_MAG_FILTER, static_cast<GLint>(mag_filter));
}

void Texture::set_wrap(GLenum wrap) {
    glTextureParameteri(id(), GL_TEXTURE_WRAP_S, static_cast<GLint>(wrap));
    glTextureParameteri(id(), GL_TEXTURE_WRAP_T, static_cast<GLint>(wrap));
    glTextureParameteri(id(), GL_TEXTURE_WRAP_R, static_cast<GLint>(wrap));
}

void Texture::bind(GLuint unit) const { glBindTextureUnit(unit, id()); }

// --- Buffer ----------------------------------------------------------------------------------

Result<Buffer> Buffer::create(std::size_t bytes, const void* data, GLbitfield flags) {
    const std::string what = "buffer of " + std::to_string(bytes) + " bytes";
    if (bytes == 0) return usage_error(what + ": a buffer needs at least one byte");
    (void)glGetError();
    GLuint id = 0;
    glCreateBuffers(1, &id);
    Buffer b;
    b.name_ = detail::GlName<detail::delete_buffer>(id);
    glNamedBufferStorage(id, static_cast<GLsizeiptr>(bytes), data, flags);
    if (Status s = check_gl_errors(what); !s) return s.error();
    b.size_ = bytes;
    return b;
}

Buffer::Buffer(Buffer&& other) noexcept
    : name_(std::move(other.name_)), size_(std::exchange(other.size_, 0)) {}

Buffer& Buffer::operator=(Buffer&& other) noexcept {
    if (this != &other) {
        name_ = std::move(other.name_);
        size_ = std::exchange(other.size_, 0);
    }
    return *this;
}

void Buffer::upload(std::size_t offset, std::size_t bytes, const void* data) {
    VVR_CHECK(offset + bytes <= size_, "upload past the end of the buffer");
    glNamedBufferSubData(id(), static_cast<GLintptr>(offset), static_cast<GLsizeiptr>(bytes), data);
}

void Buffer::download(std::size_t offset, std::size_t bytes, void* out) const {
    VVR_CHECK(offset + bytes <= size_, "download past the end of the buffer");
    glGetNamedBufferSubData(id(), static_cast<GLintptr>(offset), static_cast<GLsizeiptr>(bytes),
                            out);
}

void Buffer::bind_base(GLenum target, GLuint index) const { glBindBufferBase(target, index, id()); }

// --- Renderbuffer ----------------------------------------------------------------------------

Result<Renderbuffer> Renderbuffer::create(GLenum internal_format, glm::ivec2 size, int samples) {
    const std::string what = "renderbuffer " + std::to_string(size.x) + "x" +
                             std::to_string(size.y) + " (format " + gl_enum_name(internal_format) +
                             ")";
    const GLint max_side = get_int(GL_MAX_RENDERBUFFER_SIZE);
    if (size.x < 1 || size.y < 1 || size.x > max_side || size.y > max_side) {
        return runtime_error(what + ": sides must be 1..GL_MAX_RENDERBUFFER_SIZE " +
                             std::to_string(max_side));
    }
    (void)glGetError();
    GLuint id = 0;
    glCreateRenderbuffers(1, &id);
    Renderbuffer r;
    r.name_ = detail::GlName<detail::delete_renderbuffer>(id);
    glNamedRenderbufferStorageMultisample(id, samples, internal_format, size.x, size.y);
    if (Status s = check_gl_errors(what); !s) return s.error();
    r.format_ = internal_format;
    r.size_ = size;
    return r;
}

Renderbuffer::Renderbuffer(Renderbuffer&& other) noexcept
    : name_(std::move(other.name_)),
      format_(std::exchange(other.format_, 0)),
      size_(std::exchange(other.size_, glm::ivec2(0))) {}

Renderbuffer& Renderbuffer::operator=(Renderbuffer&& other) noexcept {
    if (this != &other) {
        name_ = std::move(other.name_);
        format_ = std::exchange(other.format_, 0);
        size_ = std::exchange(other.size_, glm::ivec2(0));
    }
    return *this;
}

// --- Framebuffer -----------------------------------------------------------------------------

Framebuffer Framebuffer::create() {
    GLuint id = 0;
    glCreateFramebuffers(1, &id);
    VVR_CHECK(id != 0, "glCreateFramebuffers gave no name: is a GL context current?");
    Framebuffer f;
    f.name_ = detail::GlName<detail::delete_framebuffer>(id);
    return f;
}

Framebuffer::Framebuffer(Framebuffer&& other) noexcept
    : name_(std::move(other.name_)),
      colour_(std::exchange(other.colour_, {})),
      size_(std::exchange(other.size_, glm::ivec2(0))) {}

Framebuffer& Framebuffer::operator=(Framebuffer&& other) noexcept {
    if (this != &other) {
        name_ = std::move(other.name_);
        colour_ = std::exchange(other.colour_, {});
        size_ = std::exchange(other.size_, glm::ivec2(0));
    }
    return *this;
}

void Framebuffer::attached(int index, GLenum format, glm::ivec2 size) {
    colour_[static_cast<std::size_t>(index)] = {format, size};
    std::array<GLenum, kMaxColour> buffers{};
    int count = 0;
    for (int i = 0; i < kMaxColour; ++i) {
        buffers[static_cast<std::size_t>(i)] =
            colour_[static_cast<std::size_t>(i)].internal_format != 0 ? GL_COLOR_ATTACHMENT0 + i
                                                                      : GL_NONE;
        if (buffers[static_cast<std::size_t>(i)] != GL_NONE) count = i + 1;
    }
    glNamedFramebufferDrawBuffers(id(), count, buffers.data());
}

void Framebuffer::attach_colour(int index, const Texture& texture, int level, int layer) {
    VVR_CHECK(index >= 0 && index < kMaxColour);
    const GLenum point = GL_COLOR_ATTACHMENT0 + static_cast<GLenum>(index);
    if (layer >= 0) {
        glNamedFramebufferTextureLayer(id(), point, texture.id(), level, layer);
    } else {
        glNamedFramebufferTexture(id(), point, texture.id(), level);
    }
    const glm::ivec2 s = glm::max(glm::ivec2(texture.size()) >> level, glm::ivec2(1));
    attached(index, texture.internal_format(), s);
    if (index == 0 || size_ == glm::ivec2(0)) size_ = s;
}

void Framebuffer::attach_colour(int index, const Renderbuffer& renderbuffer) {
    VVR_CHECK(index >= 0 && index < kMaxColour);
    glNamedFramebufferRenderbuffer(id(), GL_COLOR_ATTACHMENT0 + static_cast<GLenum>(index),
                                   GL_RENDERBUFFER, renderbuffer.id());
    attached(index, renderbuffer.internal_format(), renderbuffer.size());
    if (index == 0 || size_ == glm::ivec2(0)) size_ = renderbuffer.size();
}

void Framebuffer::attach_depth(const Texture& texture, int level) {
    glNamedFramebufferTexture(id(), GL_DEPTH_ATTACHMENT, texture.id(), level);
    if (size_ == glm::ivec2(0))
        size_ = glm::max(glm::ivec2(texture.size()) >> level, glm::ivec2(1));
}

void Framebuffer::attach_depth(const Renderbuffer& renderbuffer) {
    glNamedFramebufferRenderbuffer(id(), GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, renderbuffer.id());
    if (size_ == glm::ivec2(0)) size_ = renderbuffer.size();
}

Status Framebuffer::check_complete() const {
    const GLenum status = glCheckNamedFramebufferStatus(id(), GL_FRAMEBUFFER);
    if (status == GL_FRAMEBUFFER_COMPLETE) return {};
    return runtime_error("framebuffer " + std::to_string(id()) +
                         " is not complete: " + gl_enum_name(status));
}

void Framebuffer::bind() const {
    glBindFramebuffer(GL_FRAMEBUFFER, id());
    glViewport(0, 0, size_.x, size_.y);
}

const Framebuffer::Attachment& Framebuffer::colour(int index) const {
    VVR_CHECK(index >= 0 && index < kMaxColour);
    return colour_[static_cast<std::size_t>(index)];
}

Result<ColourDepthTarget> ColourDepthTarget::create(glm::ivec2 size) {
    auto colour = Texture::create(TextureTarget::tex_2d, GL_RGBA8, {size, 1});
    if (!colour) return colour.error();
    auto depth = Texture::create(TextureTarget::tex_2d, GL_DEPTH_COMPONENT24, {size, 1});
    if (!depth) return depth.error();
    ColourDepthTarget t{std::move(colour).value(), std::move(depth).value(), Framebuffer::create()};
    t.colour.set_filter(GL_NEAREST, GL_NEAREST);
    t.depth.set_filter(GL_NEAREST, GL_NEAREST);
    t.framebuffer.attach_colour(0, t.colour);
    t.framebuffer.attach_depth(t.depth);
    if (Status s = t.framebuffer.check_complete(); !s) return s.error();
    return t;
}

// --- VertexArray, Shader, Program, TimerQuery --------------------------------------------------

VertexArray VertexArray::create() {
    GLuint id = 0;
    glCreateVertexArrays(1, &id);
    VVR_CHECK(id != 0, "glCreateVertexArrays gave no name: is a GL context current?");
    VertexArray v;
    v.name_ = detail::GlName<detail::delete_vertex_array>(id);
    return v;
}

void VertexArray::bind() const { glBindVertexArray(id()); }

Shader Shader::create(GLenum stage) {
    const GLuint id = glCreateShader(stage);
    VVR_CHECK(id != 0, "glCreateShader gave no name: is a GL context current?");
    Shader s;
    s.name_ = detail::GlName<detail::delete_shader>(id);
    return s;
}

Program Program::create() {
    const GLuint id = glCreateProgram();
    VVR_CHECK(id != 0, "glCreateProgram gave no name: is a GL context current?");
    Program p;
    p.name_ = detail::GlName<detail::delete_program>(id);
    return p;
}

void Program::use() const { glUseProgram(id()); }
GLint Program::uniform_location(const char* name) const { return glGetUniformLocation(id(), name); }

void Program::set(const char* name, int v) const {
    glProgramUniform1i(id(), uniform_location(name), v);
}
void Program::set(const char* name, unsigned v) const {
    glProgramUniform1ui(id(), uniform_location(name), v);
}
void Program::set(const char* name, float v) const {
    glProgramUniform1f(id(), uniform_location(name), v);
}
void Program::set(const char* name, const glm::vec2& v) const {
    glProgramUniform2fv(id(), uniform_location(name), 1, glm::value_ptr(v));
}
void Program::set(const char* name, const glm::vec3& v) const {
    glProgramUniform3fv(id(), uniform_location(name), 1, glm::value_ptr(v));
}
void Program::set(const char* name, const glm::vec4& v) const {
    glProgramUniform4fv(id(), uniform_location(name), 1, glm::value_ptr(v));
}
void Program::set(const char* name, const glm::ivec2& v) const {
    glProgramUniform2iv(id(), uniform_location(name), 1, glm::value_ptr(v));
}
void Program::set(const char* name, const glm::ivec3& v) const {
    glProgramUniform3iv(id(), uniform_location(name), 1, glm::value_ptr(v));
}
void Program::set(const char* name, const glm::mat3& v) const {
    glProgramUniformMatrix3fv(id(), uniform_location(name), 1, GL_FALSE, glm::value_ptr(v));
}
void Program::set(const char* name, const glm::mat4& v) const {
    glProgramUniformMatrix4fv(id(), uniform_location(name), 1, GL_FALSE, glm::value_ptr(v));
}

TimerQuery TimerQuery::create() {
    GLuint id = 0;
    glCreateQueries(GL_TIME_ELAPSED, 1, &id);
    VVR_CHECK(id != 0, "glCreateQueries gave no name: is a GL context current?");
    TimerQuery q;
    q.name_ = detail::GlName<detail::delete_query>(id);
    return q;
}

void TimerQuery::begin() const { glBeginQuery(GL_TIME_ELAPSED, id()); }
void TimerQuery::end() const { glEndQuery(GL_TIME_ELAPSED); }

bool TimerQuery::available() const {
    GLint ready = GL_FALSE;
    glGetQueryObjectiv(id(), GL_QUERY_RESULT_AVAILABLE, &ready);
    return ready == GL_TRUE;
}

std::uint64_t TimerQuery::elapsed_ns() const {
    GLuint64 ns = 0;
    glGetQueryObjectui64v(id(), GL_QUERY_RESULT, &ns);
    return ns;
}

// --- Fence -----------------------------------------------------------------------------------

Fence Fence::insert() {
    Fence f;
    f.sync_ = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
    VVR_CHECK(f.sync_ != nullptr, "glFenceSync failed: is a GL context current?");
    return f;
}

Fence& Fence::operator=(Fence&& other) noexcept {
    if (this != &other) {
        if (sync_ != nullptr) glDeleteSync(sync_);
        sync_ = std::exchange(other.sync_, nullptr);
    }
    return *this;
}

Fence::~Fence() {
    if (sync_ != nullptr) glDeleteSync(sync_);
}

bool Fence::wait(std::chrono::nanoseconds timeout) const {
    VVR_CHECK(!empty());
    const auto ns = static_cast<GLuint64>(std::max<std::int64_t>(timeout.count(), 0));
    const GLenum r = glClientWaitSync(sync_, GL_SYNC_FLUSH_COMMANDS_BIT, ns);
    VVR_CHECK(r != GL_WAIT_FAILED, "glClientWaitSync failed");
    return r == GL_ALREADY_SIGNALED || r == GL_CONDITION_SATISFIED;
}

bool Fence::signaled() const {
    VVR_CHECK(!empty());
    GLint status = GL_UNSIGNALED;
    glGetSynciv(sync_, GL_SYNC_STATUS, 1, nullptr, &status);
    return status == GL_SIGNALED;
}

// --- Drawing and readback --------------------------------------------------------------------

void draw_fullscreen_triangle(const VertexArray& vao) {
    vao.bind();
    glDrawArrays(GL_TRIANGLES, 0, 3);
}

Result<std::vector<std::uint8_t>> read_rgba8(const Framebuffer& fb, int index) {
    const std::string what = "readback of framebuffer " + std::to_string(fb.id()) +
                             " colour attachment " + std::to_string(index);
    if (fb.empty()) return usage_error(what + ": no framebuffer");
    if (index < 0 || index >= Framebuffer::kMaxColour) {
        return usage_error(what + ": attachment index out of range");
    }
    const Framebuffer::Attachment& a = fb.colour(index);
    if (a.internal_format == 0) return usage_error(what + ": nothing attached");
    if (a.internal_format != GL_RGBA8) {
        return usage_error(what + ": format is " + gl_enum_name(a.internal_format) +
                           ", expected GL_RGBA8");
    }
    if (Status s = fb.check_complete(); !s)
        return Error{s.error().kind, what + ": " + s.error().message};

    (void)glGetError();
    // Read into client memory: no pixel pack buffer, tight rows; restore what was there.
    const GLint pack_buffer = get_int(GL_PIXEL_PACK_BUFFER_BINDING);
    const GLint alignment = get_int(GL_PACK_ALIGNMENT);
    const GLint read_fb = get_int(GL_READ_FRAMEBUFFER_BINDING);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glNamedFramebufferReadBuffer(fb.id(), GL_COLOR_ATTACHMENT0 + static_cast<GLenum>(index));
    glBindFramebuffer(GL_READ_FRAMEBUFFER, fb.id());

    std::vector<std::uint8_t> pixels(static_cast<std::size_t>(a.size.x) *
                                     static_cast<std::size_t>(a.size.y) * 4);
    glReadnPixels(0, 0, a.size.x, a.size.y, GL_RGBA, GL_UNSIGNED_BYTE,
                  static_cast<GLsizei>(pixels.size()), pixels.data());

    glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(read_fb));
    glPixelStorei(GL_PACK_ALIGNMENT, alignment);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, static_cast<GLuint>(pack_buffer));
    if (Status s = check_gl_errors(what); !s) return s.error();
    return pixels;
}

Result<cv::Mat> read_rgba8_image(const Framebuffer& fb, int index) {
    auto pixels = read_rgba8(fb, index);
    if (!pixels) return pixels.error();
    const glm::ivec2 size = fb.colour(index).size;
    cv::Mat image(size.y, size.x, CV_8UC4);
    const std::size_t row = static_cast<std::size_t>(size.x) * 4;
    for (int y = 0; y < size.y; ++y) {
        std::memcpy(image.ptr(size.y - 1 - y), pixels->data() + row * static_cast<std::size_t>(y),
                    row);
    }
    return image;
}

}  // namespace vvr::render
