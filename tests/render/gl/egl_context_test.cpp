// Headless EGL contexts: creation on each platform, the info, moves, sharing a display, handing
// the context to another thread, and the debug callback.

#include "vvr/render/gl/egl_context.hpp"

#include <memory>
#include <thread>

#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include "vvr/render/gl/gl.hpp"

namespace vvr::render {
namespace {

EglOptions options_with(EglPlatform platform) {
    EglOptions o;
    o.platform = platform;
    return o;
}

EglOptions options_with_debug(bool debug) {
    EglOptions o;
    o.debug = debug;
    return o;
}

std::string current_renderer() {
    const auto* s = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    return s != nullptr ? s : "";
}

TEST(EglContext, CreatesAContextAndDescribesIt) {
    auto ctx = EglContext::create();
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    const GlInfo& info = ctx->info();
    std::printf("%s\n", ctx->describe().c_str());  // what `vvr render --info` shows
    EXPECT_TRUE(ctx->valid());
    EXPECT_TRUE(ctx->is_current());
    EXPECT_FALSE(info.gl_renderer.empty());
    EXPECT_FALSE(info.gl_vendor.empty());
    EXPECT_FALSE(info.egl_version.empty());
    EXPECT_FALSE(info.glsl_version.empty());
    EXPECT_TRUE(info.platform == "device" || info.platform == "surfaceless") << info.platform;
    EXPECT_GE(info.gl_major * 10 + info.gl_minor, 43) << info.gl_version;
    EXPECT_GE(info.max_3d_texture_size, 256);
    EXPECT_GE(info.max_texture_size, 1024);
    EXPECT_GE(info.max_array_texture_layers, 256);
    EXPECT_EQ(current_renderer(), info.gl_renderer);
    GLint profile = 0;
    glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
    EXPECT_TRUE(profile & GL_CONTEXT_CORE_PROFILE_BIT);
    const std::string text = ctx->describe();
    EXPECT_NE(text.find(info.gl_renderer), std::string::npos) << text;
    EXPECT_NE(text.find("GL version: " + info.gl_version), std::string::npos) << text;
}

TEST(EglContext, EachPlatformCanBeForced) {
    // On Mesa both exist: the surfaceless platform and the software device.
    for (const EglPlatform platform : {EglPlatform::surfaceless, EglPlatform::device}) {
        auto ctx = EglContext::create(options_with(platform));
        ASSERT_TRUE(ctx.ok()) << to_string(platform) << ": " << ctx.error().message;
        EXPECT_EQ(ctx->info().platform, to_string(platform));
        EXPECT_TRUE(ctx->info().surfaceless);
        EXPECT_FALSE(current_renderer().empty());
    }
}

TEST(EglContext, PbufferWhenAskedFor) {
    EglOptions options;
    options.force_pbuffer = true;
    auto ctx = EglContext::create(options);
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    EXPECT_FALSE(ctx->info().surfaceless);
    EXPECT_NE(ctx->describe().find("1x1 pbuffer"), std::string::npos);
    EXPECT_FALSE(current_renderer().empty());
}

TEST(EglContext, ParsesPlatformNames) {
    EXPECT_EQ(parse_egl_platform("auto").value(), EglPlatform::automatic);
    EXPECT_EQ(parse_egl_platform("device").value(), EglPlatform::device);
    EXPECT_EQ(parse_egl_platform("surfaceless").value(), EglPlatform::surfaceless);
    const auto bad = parse_egl_platform("x11");
    ASSERT_FALSE(bad.ok());
    EXPECT_EQ(bad.error().kind, ErrorKind::usage);
    EXPECT_NE(bad.error().message.find("\"x11\": expected auto, device or surfaceless"),
              std::string::npos);
}

TEST(EglContext, MovesLeaveTheSourceEmpty) {
    auto made = EglContext::create();
    ASSERT_TRUE(made.ok()) << made.error().message;
    EglContext a = std::move(made).value();
    const EGLContext handle = a.handle();
    EglContext b = std::move(a);
    EXPECT_FALSE(a.valid());  // NOLINT(bugprone-use-after-move): checking the moved-from state
    EXPECT_EQ(a.handle(), EGL_NO_CONTEXT);
    EXPECT_TRUE(a.info().gl_renderer.empty());
    EXPECT_FALSE(a.make_current().ok());
    EXPECT_EQ(b.handle(), handle);
    EXPECT_TRUE(b.is_current());

    // Assigning over a live context destroys that one and keeps the moved one working.
    auto other = EglContext::create();  // now current instead of b
    ASSERT_TRUE(other.ok()) << other.error().message;
    b = std::move(other).value();
    EXPECT_TRUE(b.is_current());
    EXPECT_FALSE(current_renderer().empty());
}

TEST(EglContext, ContextsOnOneDisplayOutliveEachOther) {
    // One EGLDisplay per platform and device: destroying one context must not terminate the
    // display under the other.
    auto first = EglContext::create(options_with(EglPlatform::surfaceless));
    ASSERT_TRUE(first.ok()) << first.error().message;
    {
        auto second = EglContext::create(options_with(EglPlatform::surfaceless));
        ASSERT_TRUE(second.ok()) << second.error().message;
        EXPECT_EQ(first->display(), second->display());
    }
    ASSERT_TRUE(first->make_current().ok());
    EXPECT_FALSE(current_renderer().empty());
    auto texture = Texture::create(TextureTarget::tex_2d, GL_RGBA8, {4, 4, 1});
    EXPECT_TRUE(texture.ok()) << texture.error().message;
}

TEST(EglContext, MovesToAnotherThread) {
    auto ctx = EglContext::create();
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    ctx->release_current();
    EXPECT_FALSE(ctx->is_current());
    std::string renderer;
    bool made_current = false;
    std::thread render_thread([&] {
        made_current = ctx->make_current().ok();
        renderer = current_renderer();
        ctx->release_current();
    });
    render_thread.join();
    EXPECT_TRUE(made_current);
    EXPECT_EQ(renderer, ctx->info().gl_renderer);
    ASSERT_TRUE(ctx->make_current().ok());
}

// Captures what the default spdlog logger gets while it lives.
class LogCapture {
  public:
    LogCapture()
        : sink_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(64)),
          previous_(spdlog::default_logger()) {
        auto logger = std::make_shared<spdlog::logger>("capture", sink_);
        logger->set_level(spdlog::level::trace);
        spdlog::set_default_logger(logger);
    }
    ~LogCapture() { spdlog::set_default_logger(previous_); }
    LogCapture(const LogCapture&) = delete;
    LogCapture& operator=(const LogCapture&) = delete;

    // Messages at `level`, formatted.
    std::vector<std::string> at(spdlog::level::level_enum level) const {
        std::vector<std::string> out;
        for (const auto& m : sink_->last_raw()) {
            if (m.level == level) out.emplace_back(m.payload.data(), m.payload.size());
        }
        return out;
    }

  private:
    std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
    std::shared_ptr<spdlog::logger> previous_;
};

TEST(EglContext, DebugContextLogsGlErrors) {
    auto ctx = EglContext::create(options_with_debug(true));
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    EXPECT_TRUE(ctx->info().debug_output);
    GLint flags = 0;
    glGetIntegerv(GL_CONTEXT_FLAGS, &flags);
    EXPECT_TRUE(flags & GL_CONTEXT_FLAG_DEBUG_BIT);
    {
        LogCapture capture;
        glBindTexture(GL_TEXTURE_2D, 0xdead);  // never generated: GL_INVALID_OPERATION in core
        const auto errors = capture.at(spdlog::level::err);
        ASSERT_EQ(errors.size(), 1u);
        EXPECT_NE(errors[0].find("GL error (api"), std::string::npos) << errors[0];
    }
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_INVALID_OPERATION));
}

TEST(EglContext, NoDebugOutputWhenOff) {
    auto ctx = EglContext::create(options_with_debug(false));
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    EXPECT_FALSE(ctx->info().debug_output);
    EXPECT_NE(ctx->describe().find("debug output off"), std::string::npos) << ctx->describe();
    LogCapture capture;
    glBindTexture(GL_TEXTURE_2D, 0xdead);
    EXPECT_TRUE(capture.at(spdlog::level::err).empty());
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_INVALID_OPERATION));
}

}  // namespace
}  // namespace vvr::render
