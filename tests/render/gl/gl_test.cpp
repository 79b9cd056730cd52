// RAII GL wrappers: ownership through moves and destruction, storage checks, framebuffer
// completeness and checked readback.

#include "vvr/render/gl/gl.hpp"

#include <numeric>

#include <gtest/gtest.h>

#include "gl_test_support.hpp"

namespace vvr::render {
namespace {

using GlObjects = testing::GlTest;

// Moving leaves the source empty; the moved-to object owns the name until it is destroyed,
// after which GL no longer knows the name; move-assigning over a live object frees that one.
template <typename T, typename Make, typename IsAlive>
void check_ownership(Make make, IsAlive is_alive) {
    T a = make();
    const GLuint id = a.id();
    ASSERT_NE(id, 0u);
    EXPECT_TRUE(is_alive(id));
    T b = std::move(a);
    EXPECT_TRUE(a.empty());  // NOLINT(bugprone-use-after-move): checking the moved-from state
    EXPECT_EQ(a.id(), 0u);
    EXPECT_EQ(b.id(), id);
    EXPECT_TRUE(is_alive(id));
    {
        T c = std::move(b);
        EXPECT_TRUE(is_alive(id));
    }
    EXPECT_FALSE(is_alive(id)) << "destroyed name " << id << " still alive";

    T d = make();
    T e = make();
    const GLuint old = d.id();
    const GLuint kept = e.id();
    d = std::move(e);
    EXPECT_FALSE(is_alive(old)) << "overwritten name " << old << " still alive";
    EXPECT_EQ(d.id(), kept);
    EXPECT_TRUE(is_alive(kept));
    EXPECT_TRUE(check_gl_errors("ownership").ok());
}

TEST_F(GlObjects, TexturesFreeTheirNames) {
    check_ownership<Texture>(
        [] {
            return Texture::create(TextureTarget::tex_2d, GL_RGBA8, {4, 4, 1}).value();
        },
        [](GLuint id) { return glIsTexture(id) == GL_TRUE; });
    Texture t = Texture::create(TextureTarget::tex_3d, GL_R8, {8, 4, 2}).value();
    Texture u = std::move(t);
    EXPECT_EQ(t.size(), glm::ivec3(0));  // NOLINT(bugprone-use-after-move)
    EXPECT_EQ(t.internal_format(), 0u);  // NOLINT(bugprone-use-after-move)
    EXPECT_EQ(u.size(), glm::ivec3(8, 4, 2));
    EXPECT_EQ(u.internal_format(), static_cast<GLenum>(GL_R8));
}

TEST_F(GlObjects, OtherObjectsFreeTheirNames) {
    check_ownership<Buffer>([] { return Buffer::create(64).value(); },
                            [](GLuint id) { return glIsBuffer(id) == GL_TRUE; });
    check_ownership<Framebuffer>([] { return Framebuffer::create(); },
                                 [](GLuint id) { return glIsFramebuffer(id) == GL_TRUE; });
    check_ownership<Renderbuffer>(
        [] {
            return Renderbuffer::create(GL_DEPTH_COMPONENT24, {8, 8}).value();
        },
        [](GLuint id) { return glIsRenderbuffer(id) == GL_TRUE; });
    check_ownership<VertexArray>([] { return VertexArray::create(); },
                                 [](GLuint id) { return glIsVertexArray(id) == GL_TRUE; });
    check_ownership<Shader>([] { return Shader::create(GL_FRAGMENT_SHADER); },
                            [](GLuint id) { return glIsShader(id) == GL_TRUE; });
    check_ownership<Program>([] { return Program::create(); },
                             [](GLuint id) { return glIsProgram(id) == GL_TRUE; });
    check_ownership<TimerQuery>([] { return TimerQuery::create(); },
                                [](GLuint id) { return glIsQuery(id) == GL_TRUE; });
}

TEST_F(GlObjects, FencesFreeTheirSyncs) {
    Fence a = Fence::insert();
    const GLsync sync = a.get();
    EXPECT_TRUE(glIsSync(sync));
    Fence b = std::move(a);
    EXPECT_TRUE(a.empty());  // NOLINT(bugprone-use-after-move)
    EXPECT_TRUE(b.wait(std::chrono::seconds(5)));
    EXPECT_TRUE(b.signaled());
    { Fence c = std::move(b); }
    EXPECT_FALSE(glIsSync(sync));
}

TEST_F(GlObjects, TexturesOfEveryTargetTakeUploads) {
    const std::vector<std::uint8_t> bytes(383 * 288);
    for (const auto& [target, size] : std::vector<std::pair<TextureTarget, glm::ivec3>>{
             {TextureTarget::tex_1d, {256, 1, 1}},
             {TextureTarget::tex_2d, {383, 288, 1}},
             {TextureTarget::tex_2d_array, {383, 288, 4}},
             {TextureTarget::tex_3d, {383, 288, 75}}}) {
        auto t = Texture::create(target, GL_R8, size);
        ASSERT_TRUE(t.ok()) << t.error().message;
        EXPECT_EQ(t->target(), target);
        t->upload({0, 0, 0}, {size.x, size.y, 1}, GL_RED, GL_UNSIGNED_BYTE, bytes.data());
        EXPECT_TRUE(check_gl_errors(to_string(target)).ok()) << to_string(target);
    }
}

TEST_F(GlObjects, OneSliceOfAVolumeRoundTrips) {
    // An odd width: rows are tightly packed (unpack alignment 1).
    const glm::ivec3 size(383, 17, 5);
    std::vector<std::uint8_t> slice(static_cast<std::size_t>(size.x * size.y));
    std::iota(slice.begin(), slice.end(), std::uint8_t{3});
    Texture t = Texture::create(TextureTarget::tex_3d, GL_R8, size).value();
    t.upload({0, 0, 2}, {size.x, size.y, 1}, GL_RED, GL_UNSIGNED_BYTE, slice.data());
    std::vector<std::uint8_t> back(slice.size());
    glGetTextureSubImage(t.id(), 0, 0, 0, 2, size.x, size.y, 1, GL_RED, GL_UNSIGNED_BYTE,
                         static_cast<GLsizei>(back.size()), back.data());
    ASSERT_TRUE(check_gl_errors("glGetTextureSubImage").ok());
    EXPECT_EQ(back, slice);
}

TEST_F(GlObjects, TextureSizesAreChecked) {
    const GlInfo& info = context()->info();
    const auto too_deep =
        Texture::create(TextureTarget::tex_3d, GL_R8, {16, 16, info.max_3d_texture_size + 1});
    ASSERT_FALSE(too_deep.ok());
    EXPECT_NE(too_deep.error().message.find("GL_MAX_3D_TEXTURE_SIZE " +
                                            std::to_string(info.max_3d_texture_size)),
              std::string::npos)
        << too_deep.error().message;
    const auto too_many_layers = Texture::create(TextureTarget::tex_2d_array, GL_RGBA8,
                                                 {4, 4, info.max_array_texture_layers + 1});
    ASSERT_FALSE(too_many_layers.ok());
    EXPECT_NE(too_many_layers.error().message.find("GL_MAX_ARRAY_TEXTURE_LAYERS"),
              std::string::npos);

    const auto flat = Texture::create(TextureTarget::tex_2d, GL_RGBA8, {4, 4, 2});
    ASSERT_FALSE(flat.ok());
    EXPECT_EQ(flat.error().kind, ErrorKind::usage);
    const auto levels = Texture::create(TextureTarget::tex_2d, GL_RGBA8, {4, 4, 1}, 4);
    ASSERT_FALSE(levels.ok());
    EXPECT_NE(levels.error().message.find("4 mip levels (expected 1..3)"), std::string::npos)
        << levels.error().message;
    EXPECT_TRUE(Texture::create(TextureTarget::tex_2d, GL_RGBA8, {4, 4, 1}, 3).ok());
    EXPECT_FALSE(Buffer::create(0).ok());
    EXPECT_TRUE(check_gl_errors("checked sizes").ok());
}

TEST_F(GlObjects, BufferRoundTrip) {
    std::vector<std::uint32_t> data(100);
    std::iota(data.begin(), data.end(), 1u);
    Buffer b = Buffer::create(data.size() * 4, data.data()).value();
    EXPECT_EQ(b.size(), 400u);
    const std::uint32_t patch[2] = {7777, 8888};
    b.upload(8, sizeof patch, patch);
    std::vector<std::uint32_t> back(data.size());
    b.download(0, back.size() * 4, back.data());
    data[2] = 7777;
    data[3] = 8888;
    EXPECT_EQ(back, data);
}

TEST_F(GlObjects, IncompleteFramebufferNamesItsStatus) {
    const Framebuffer fb = Framebuffer::create();
    const Status s = fb.check_complete();
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.error().message.find("GL_FRAMEBUFFER_INCOMPLETE_MISSING_ATTACHMENT"),
              std::string::npos)
        << s.error().message;
}

TEST_F(GlObjects, ReadbackChecksWhatIsAttached) {
    Framebuffer fb = Framebuffer::create();
    const auto nothing = read_rgba8(fb);
    ASSERT_FALSE(nothing.ok());
    EXPECT_NE(nothing.error().message.find("nothing attached"), std::string::npos);

    const Texture r8 = Texture::create(TextureTarget::tex_2d, GL_R8, {4, 4, 1}).value();
    fb.attach_colour(0, r8);
    const auto wrong = read_rgba8(fb);
    ASSERT_FALSE(wrong.ok());
    EXPECT_NE(wrong.error().message.find("format is GL_R8, expected GL_RGBA8"), std::string::npos)
        << wrong.error().message;
}

TEST_F(GlObjects, ClearedColourReadsBackExactly) {
    const Texture colour = Texture::create(TextureTarget::tex_2d, GL_RGBA8, {5, 3, 1}).value();
    const Renderbuffer depth = Renderbuffer::create(GL_DEPTH_COMPONENT24, {5, 3}).value();
    Framebuffer fb = Framebuffer::create();
    fb.attach_colour(0, colour);
    fb.attach_depth(depth);
    ASSERT_TRUE(fb.check_complete().ok()) << fb.check_complete().error().message;
    EXPECT_EQ(fb.size(), glm::ivec2(5, 3));

    const float rgba[4] = {10 / 255.0f, 20 / 255.0f, 30 / 255.0f, 40 / 255.0f};
    glClearNamedFramebufferfv(fb.id(), GL_COLOR, 0, rgba);
    const auto pixels = read_rgba8(fb);
    ASSERT_TRUE(pixels.ok()) << pixels.error().message;
    ASSERT_EQ(pixels->size(), 5u * 3u * 4u);
    for (std::size_t i = 0; i < pixels->size(); i += 4) {
        EXPECT_EQ((*pixels)[i + 0], 10);
        EXPECT_EQ((*pixels)[i + 1], 20);
        EXPECT_EQ((*pixels)[i + 2], 30);
        EXPECT_EQ((*pixels)[i + 3], 40);
    }
    EXPECT_TRUE(check_gl_errors("clear and readback").ok());
}

TEST_F(GlObjects, TimerQueryMeasuresAClear) {
    const Texture colour = Texture::create(TextureTarget::tex_2d, GL_RGBA8, {64, 64, 1}).value();
    Framebuffer fb = Framebuffer::create();
    fb.attach_colour(0, colour);
    const TimerQuery q = TimerQuery::create();
    q.begin();
    const float black[4] = {0, 0, 0, 1};
    glClearNamedFramebufferfv(fb.id(), GL_COLOR, 0, black);
    q.end();
    glFinish();
    EXPECT_TRUE(q.available());
    (void)q.elapsed_ns();  // the value is llvmpipe's business (gl.hpp)
    EXPECT_TRUE(check_gl_errors("timer query").ok());
}

}  // namespace
}  // namespace vvr::render
