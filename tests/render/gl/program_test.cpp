// Programs from the .glsl files: every registered program builds on this driver, the test
// pattern renders exactly, and compile and link errors name the original file and line.

#include "vvr/render/gl/program.hpp"

#include <gtest/gtest.h>

#include "gl_test_support.hpp"

namespace vvr::render {
namespace {

using Programs = testing::GlTest;

// The embedded common/fullscreen.vert.glsl plus `files`: for shaders with deliberate errors, which
// must not live in shaders/ (glslangValidator checks every file there).
ShaderLibrary with_fullscreen(std::map<std::string, std::string, std::less<>> files) {
    files.emplace("fullscreen.vert.glsl",
                  *ShaderLibrary::embedded().find("common/fullscreen.vert.glsl"));
    return ShaderLibrary(std::move(files));
}

class RegisteredProgram : public testing::GlTest,
                          public ::testing::WithParamInterface<std::string> {};

TEST_P(RegisteredProgram, CompilesAndLinks) {
    auto program = build_registered_program(GetParam());
    ASSERT_TRUE(program.ok()) << program.error().message;
    EXPECT_TRUE(glIsProgram(program->id()));
    GLint linked = GL_FALSE;
    glGetProgramiv(program->id(), GL_LINK_STATUS, &linked);
    EXPECT_EQ(linked, GL_TRUE);
}

std::vector<std::string> registered_names() {
    std::vector<std::string> names;
    for (const ProgramSpec& p : registered_programs()) names.push_back(p.name);
    return names;
}

INSTANTIATE_TEST_SUITE_P(All, RegisteredProgram, ::testing::ValuesIn(registered_names()),
                         [](const auto& param_info) { return param_info.param; });

// Renders `program` with the full-screen triangle into a fresh RGBA8 target of `size`.
Framebuffer render_fullscreen(const Program& program, glm::ivec2 size, Texture& target) {
    target = Texture::create(TextureTarget::tex_2d, GL_RGBA8, {size, 1}).value();
    Framebuffer fb = Framebuffer::create();
    fb.attach_colour(0, target);
    EXPECT_TRUE(fb.check_complete().ok());
    fb.bind();
    program.use();
    const VertexArray vao = VertexArray::create();
    draw_fullscreen_triangle(vao);
    return fb;
}

TEST_F(Programs, TestPatternRendersExactly) {
    const Program program = build_registered_program("test_pattern").value();
    program.set("u_colour", glm::vec4(0.0f, 0.0f, 77 / 255.0f, 1.0f));
    const glm::ivec2 size(300, 40);  // wider than 256: red wraps
    Texture target;
    const Framebuffer fb = render_fullscreen(program, size, target);

    // As GL stores it: row 0 is the bottom row (y = 0).
    const auto raw = read_rgba8(fb);
    ASSERT_TRUE(raw.ok()) << raw.error().message;
    ASSERT_EQ(raw->size(), static_cast<std::size_t>(size.x * size.y * 4));
    EXPECT_EQ((*raw)[0], 0);
    EXPECT_EQ((*raw)[1], 0);
    const std::size_t top_right = (static_cast<std::size_t>(size.y - 1) * size.x + size.x - 1) * 4;
    EXPECT_EQ((*raw)[top_right + 0], (size.x - 1) % 256);
    EXPECT_EQ((*raw)[top_right + 1], size.y - 1);

    // As a picture: row 0 is the top, y = size.y − 1.
    const auto image = read_rgba8_image(fb);
    ASSERT_TRUE(image.ok()) << image.error().message;
    cv::Mat expected(size.y, size.x, CV_8UC4);
    for (int row = 0; row < size.y; ++row) {
        for (int x = 0; x < size.x; ++x) {
            const int y = size.y - 1 - row;
            expected.at<cv::Vec4b>(row, x) =
                cv::Vec4b(static_cast<uchar>(x % 256), static_cast<uchar>(y), 77, 255);
        }
    }
    EXPECT_TRUE(testing::images_equal(*image, expected, "test_pattern"));
    EXPECT_TRUE(check_gl_errors("test pattern").ok());
}

TEST_F(Programs, DefinesSelectTheVariant) {
    const Program program = build_registered_program("test_solid").value();
    program.set("u_colour", glm::vec4(0.2f, 0.4f, 0.6f, 1.0f));
    Texture target;
    const Framebuffer fb = render_fullscreen(program, {7, 5}, target);
    const auto image = read_rgba8_image(fb);
    ASSERT_TRUE(image.ok()) << image.error().message;
    const cv::Mat expected(5, 7, CV_8UC4, cv::Scalar(51, 102, 153, 255));
    EXPECT_TRUE(testing::images_equal(*image, expected, "test_solid"));
}

TEST_F(Programs, ComputeFillsABuffer) {
    const Program program = build_registered_program("test_fill").value();
    constexpr std::size_t n = 1000;
    Buffer values = Buffer::create(n * sizeof(std::uint32_t)).value();
    values.bind_base(GL_SHADER_STORAGE_BUFFER, 0);
    program.use();
    program.set("u_scale", 3u);
    glDispatchCompute((n + 63) / 64, 1, 1);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    std::vector<std::uint32_t> back(n);
    values.download(0, n * sizeof(std::uint32_t), back.data());
    for (std::size_t i = 0; i < n; ++i) {
        ASSERT_EQ(back[i], i * 3 + 7) << "value " << i;  // OFFSET = 7u from the registry
    }
}

TEST_F(Programs, CompileErrorNamesFileAndLine) {
    const ShaderLibrary lib = with_fullscreen({{"bad.frag.glsl",
                                                "// A deliberate error on line 5.\n"
                                                "out vec4 c;\n"
                                                "void main() {\n"
                                                "    c = vec4(1.0);\n"
                                                "    c += undefined_value;\n"
                                                "}\n"}});
    // Two defines and the injected #version put line 5 at line 8 of what the driver sees.
    const auto program =
        build_program("fullscreen.vert.glsl", "bad.frag.glsl", {{"A", "1"}, {"B", "2"}}, lib);
    ASSERT_FALSE(program.ok());
    const std::string& message = program.error().message;
    EXPECT_NE(message.find("fragment shader bad.frag.glsl failed to compile"), std::string::npos)
        << message;
    EXPECT_NE(message.find("bad.frag.glsl:5"), std::string::npos) << message;
    EXPECT_NE(message.find("undefined_value"), std::string::npos) << message;
}

TEST_F(Programs, ErrorInAnIncludedFileNamesThatFile) {
    const ShaderLibrary lib = with_fullscreen({
        {"uses.frag.glsl",
         "#include \"lib/helpers.glsl\"\n"
         "out vec4 c;\n"
         "void main() { c = vec4(f()); }\n"},
        {"lib/helpers.glsl",
         "// Helpers with a bug on line 4.\n"
         "float g() { return 1.0; }\n"
         "\n"
         "float f() { return g() + missing_name; }\n"},
    });
    const auto program = build_program("fullscreen.vert.glsl", "uses.frag.glsl", {}, lib);
    ASSERT_FALSE(program.ok());
    const std::string& message = program.error().message;
    EXPECT_NE(message.find("fragment shader uses.frag.glsl failed to compile"), std::string::npos)
        << message;
    EXPECT_NE(message.find("lib/helpers.glsl:4"), std::string::npos) << message;
}

TEST_F(Programs, LinkErrorNamesTheFiles) {
    const ShaderLibrary lib = with_fullscreen({{"unfed.frag.glsl",
                                                "in vec3 v_nowhere;  // no stage writes it\n"
                                                "out vec4 c;\n"
                                                "void main() { c = vec4(v_nowhere, 1.0); }\n"}});
    const auto program = build_program("fullscreen.vert.glsl", "unfed.frag.glsl", {}, lib);
    ASSERT_FALSE(program.ok());
    const std::string& message = program.error().message;
    EXPECT_NE(message.find("program fullscreen.vert.glsl + unfed.frag.glsl failed to link"),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("v_nowhere"), std::string::npos) << message;
}

TEST_F(Programs, ExpansionErrorsComeThrough) {
    const ShaderLibrary lib = with_fullscreen({
        {"loop.frag.glsl", "#include \"a.glsl\"\nvoid main() {}\n"},
        {"a.glsl", "#include \"loop.frag.glsl\"\n"},
    });
    const auto cycle = build_program("fullscreen.vert.glsl", "loop.frag.glsl", {}, lib);
    ASSERT_FALSE(cycle.ok());
    EXPECT_EQ(cycle.error().message,
              "a.glsl:1: include cycle: loop.frag.glsl -> a.glsl -> loop.frag.glsl");

    const auto swapped = build_program("loop.frag.glsl", "fullscreen.vert.glsl", {}, lib);
    ASSERT_FALSE(swapped.ok());
    EXPECT_EQ(swapped.error().kind, ErrorKind::usage);
    EXPECT_NE(swapped.error().message.find("is not a vertex shader"), std::string::npos);

    const auto unknown = build_registered_program("no_such_program");
    ASSERT_FALSE(unknown.ok());
    EXPECT_NE(unknown.error().message.find("registered: test_pattern"), std::string::npos)
        << unknown.error().message;
}

}  // namespace
}  // namespace vvr::render
