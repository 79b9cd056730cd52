// The #include expander, its line map and the mapping of driver logs (no GL needed).

#include "vvr/render/gl/shader_source.hpp"

#include <set>
#include <string>

#include <gtest/gtest.h>

#include "vvr/render/gl/programs.hpp"

namespace vvr::render {
namespace {

using Files = std::map<std::string, std::string, std::less<>>;

// top.frag.glsl pulls lib/b.glsl, which pulls lib/c.glsl beside it; common.glsl includes
// lib/b.glsl again, which is dropped (once-only).
ShaderLibrary sample_library() {
    return ShaderLibrary(Files{
        {"top.frag.glsl",
         "// top\n"
         "#include \"lib/b.glsl\"\n"
         "out vec4 c;\n"
         "  #  include \"common.glsl\"  // trailing comment\n"
         "void main() { c = vec4(B + C); }\n"},
        {"lib/b.glsl", "#include \"c.glsl\"\nconst float B = 1.0;\n"},
        {"lib/c.glsl", "#pragma once\r\nconst float LC = 0.0;\r\n"},
        {"common.glsl", "#include \"lib/b.glsl\"\nconst float C = 2.0;\n"},
    });
}

std::string origin_text(const ExpandedShader& s, int line) {
    const SourceLocation loc = s.origin(line);
    return loc.file + ":" + std::to_string(loc.line);
}

TEST(ShaderSource, StageFromFileName) {
    EXPECT_EQ(stage_of("a.vert.glsl"), ShaderStage::vertex);
    EXPECT_EQ(stage_of("dir/a.frag.glsl"), ShaderStage::fragment);
    EXPECT_EQ(stage_of("a.comp.glsl"), ShaderStage::compute);
    EXPECT_EQ(stage_of("common.glsl"), std::nullopt);
    EXPECT_EQ(stage_of("a.vert"), std::nullopt);
}

TEST(ShaderSource, ExpandsIncludesOnceWithALineMap) {
    const auto s = sample_library().expand("top.frag.glsl", {"450 core", {{"X", "1"}, {"Y", ""}}});
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_EQ(s->text,
              "#version 450 core\n"
              "#define X 1\n"
              "#define Y\n"
              "// top\n"
              "const float LC = 0.0;\n"
              "const float B = 1.0;\n"
              "out vec4 c;\n"
              "const float C = 2.0;\n"
              "void main() { c = vec4(B + C); }\n");
    const std::vector<std::string> expected = {
        "<version>:1",  "<defines>:1",     "<defines>:2",   "top.frag.glsl:1", "lib/c.glsl:2",
        "lib/b.glsl:2", "top.frag.glsl:3", "common.glsl:2", "top.frag.glsl:5"};
    ASSERT_EQ(s->lines.size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i) {
        EXPECT_EQ(origin_text(*s, static_cast<int>(i) + 1), expected[i]) << "line " << i + 1;
    }
    EXPECT_EQ(s->files, (std::vector<std::string>{"top.frag.glsl", "lib/b.glsl", "lib/c.glsl",
                                                  "common.glsl"}));
    EXPECT_EQ(s->origin(0).line, 0);
    EXPECT_EQ(s->origin(10).line, 0);
}

TEST(ShaderSource, KeepsTheStageFilesOwnVersion) {
    const ShaderLibrary lib(
        Files{{"a.comp.glsl",
               "// about a\n/* more\n   about a */\n#version 430 core\nvoid main() {}\n"}});
    const auto s = lib.expand("a.comp.glsl", {"450 core", {{"N", "4"}}});
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_EQ(
        s->text,
        "#version 430 core\n#define N 4\n// about a\n/* more\n   about a */\nvoid main() {}\n");
    EXPECT_EQ(origin_text(*s, 1), "a.comp.glsl:4");
    EXPECT_EQ(origin_text(*s, 3), "a.comp.glsl:1");
    EXPECT_EQ(origin_text(*s, 6), "a.comp.glsl:5");
}

TEST(ShaderSource, VersionOutOfPlaceIsAnError) {
    const ShaderLibrary lib(Files{
        {"late.frag.glsl", "void f();\n#version 450 core\n"},
        {"inc.frag.glsl", "#include \"v.glsl\"\n"},
        {"v.glsl", "\n#version 450 core\n"},
    });
    const auto late = lib.expand("late.frag.glsl");
    ASSERT_FALSE(late.ok());
    EXPECT_NE(late.error().message.find("late.frag.glsl:2: #version must come first"),
              std::string::npos)
        << late.error().message;
    const auto inc = lib.expand("inc.frag.glsl");
    ASSERT_FALSE(inc.ok());
    EXPECT_NE(inc.error().message.find("v.glsl:2: #version in an include-only file"),
              std::string::npos)
        << inc.error().message;
}

TEST(ShaderSource, MissingIncludeNamesFileAndLine) {
    const ShaderLibrary lib(Files{
        {"a.frag.glsl", "// x\n#include \"nope.glsl\"\n"},
        {"up.frag.glsl", "#include \"../a.frag.glsl\"\n"},
    });
    const auto s = lib.expand("a.frag.glsl");
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().kind, ErrorKind::input);
    EXPECT_EQ(s.error().message, "a.frag.glsl:2: #include \"nope.glsl\": no such shader file");
    // Paths cannot leave the shader root.
    const auto up = lib.expand("up.frag.glsl");
    ASSERT_FALSE(up.ok());
    EXPECT_NE(up.error().message.find("up.frag.glsl:1: #include \"../a.frag.glsl\": no such"),
              std::string::npos)
        << up.error().message;
}

TEST(ShaderSource, IncludeCycleNamesTheChain) {
    const ShaderLibrary lib(Files{
        {"a.frag.glsl", "#include \"b.glsl\"\n"},
        {"b.glsl", "float b;\n#include \"c.glsl\"\n"},
        {"c.glsl", "\n\n#include \"b.glsl\"\n"},
        {"self.frag.glsl", "#include \"self.frag.glsl\"\n"},
    });
    const auto s = lib.expand("a.frag.glsl");
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().message,
              "c.glsl:3: include cycle: a.frag.glsl -> b.glsl -> c.glsl -> b.glsl");
    const auto self = lib.expand("self.frag.glsl");
    ASSERT_FALSE(self.ok());
    EXPECT_EQ(self.error().message,
              "self.frag.glsl:1: include cycle: self.frag.glsl -> self.frag.glsl");
}

TEST(ShaderSource, IncludesInsideBlockCommentsAreText) {
    const ShaderLibrary lib(
        Files{{"a.frag.glsl", "/* commented out:\n#include \"nope.glsl\"\n*/\n"}});
    const auto s = lib.expand("a.frag.glsl");
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_NE(s->text.find("#include \"nope.glsl\""), std::string::npos);
}

TEST(ShaderSource, MalformedDirectivesAndDefinesAreErrors) {
    const ShaderLibrary lib(Files{
        {"angle.frag.glsl", "#include <x.glsl>\n"},
        {"junk.frag.glsl", "#include \"x.glsl\" junk\n"},
        {"x.glsl", "\n"},
    });
    for (const char* file : {"angle.frag.glsl", "junk.frag.glsl"}) {
        const auto s = lib.expand(file);
        ASSERT_FALSE(s.ok()) << file;
        EXPECT_NE(s.error().message.find(std::string(file) + ":1: malformed #include"),
                  std::string::npos)
            << s.error().message;
    }
    const auto bad_define = lib.expand("angle.frag.glsl", {"450 core", {{"1X", ""}}});
    ASSERT_FALSE(bad_define.ok());
    EXPECT_EQ(bad_define.error().kind, ErrorKind::usage);
    EXPECT_NE(bad_define.error().message.find("\"1X\" is not a GLSL identifier"),
              std::string::npos);

    const auto unknown = lib.expand("none.frag.glsl");
    ASSERT_FALSE(unknown.ok());
    EXPECT_NE(unknown.error().message.find("\"none.frag.glsl\" not found (known: angle.frag.glsl"),
              std::string::npos)
        << unknown.error().message;
}

TEST(ShaderSource, MapsDriverLogsBackToFiles) {
    const auto s = sample_library().expand("top.frag.glsl");
    ASSERT_TRUE(s.ok()) << s.error().message;
    // Expanded line 4 is lib/b.glsl:2, line 7 is top.frag.glsl:5 (no defines here).
    EXPECT_EQ(s->map_log("0:4(12): error: `x' undeclared\n"),
              "lib/b.glsl:2(12): error: `x' undeclared");
    EXPECT_EQ(s->map_log("0(7) : error C1008: undefined variable \"x\""),
              "top.frag.glsl:5: error C1008: undefined variable \"x\"");
    EXPECT_EQ(s->map_log("ERROR: 0:4: 'x' : undeclared identifier"),
              "ERROR: lib/b.glsl:2: 'x' : undeclared identifier");
    // Lines without a known location stay as they are.
    EXPECT_EQ(s->map_log("error: linking failed\n0:99(1): error: beyond the text"),
              "error: linking failed\n0:99(1): error: beyond the text");
    EXPECT_EQ(s->map_log("0:1(1): warning: a\n0:7(3): error: b"),
              "<version>:1(1): warning: a\ntop.frag.glsl:5(3): error: b");
}

TEST(ShaderSource, EmbeddedFilesMatchTheSourceTree) {
    const ShaderLibrary& embedded = ShaderLibrary::embedded();
    EXPECT_TRUE(embedded.contains("common/fullscreen.vert.glsl"));
    EXPECT_TRUE(embedded.contains("common/common.glsl"));
    const auto on_disk = ShaderLibrary::from_directory(VVR_SOURCE_DIR "/shaders");
    ASSERT_TRUE(on_disk.ok()) << on_disk.error().message;
    ASSERT_EQ(embedded.names(), on_disk->names());
    for (const std::string& name : embedded.names()) {
        EXPECT_EQ(*embedded.find(name), *on_disk->find(name)) << name << " differs from shaders/";
    }
}

TEST(ShaderSource, EveryEmbeddedStageExpands) {
    const ShaderLibrary& embedded = ShaderLibrary::embedded();
    int stages = 0;
    for (const std::string& name : embedded.names()) {
        if (!stage_of(name)) continue;
        ++stages;
        const auto s = embedded.expand(name);
        EXPECT_TRUE(s.ok()) << s.error().message;
    }
    EXPECT_GE(stages, 3);
}

TEST(ShaderSource, RegisteredProgramsAreWellFormed) {
    const ShaderLibrary& embedded = ShaderLibrary::embedded();
    std::set<std::string> names;
    ASSERT_FALSE(registered_programs().empty());
    for (const ProgramSpec& p : registered_programs()) {
        EXPECT_TRUE(names.insert(p.name).second) << "duplicate program " << p.name;
        EXPECT_FALSE(p.name.empty());
        for (const char c : p.name) {
            EXPECT_TRUE((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_') << p.name;
        }
        if (p.compute.empty()) {
            EXPECT_EQ(stage_of(p.vertex), ShaderStage::vertex) << p.name;
            EXPECT_EQ(stage_of(p.fragment), ShaderStage::fragment) << p.name;
        } else {
            EXPECT_TRUE(p.vertex.empty() && p.fragment.empty()) << p.name;
            EXPECT_EQ(stage_of(p.compute), ShaderStage::compute) << p.name;
        }
        for (const std::string* f : {&p.vertex, &p.fragment, &p.compute}) {
            if (!f->empty()) {
                EXPECT_TRUE(embedded.contains(*f)) << p.name << ": " << *f;
            }
        }
        EXPECT_EQ(find_program_spec(p.name), &p);
    }
    EXPECT_EQ(find_program_spec("no_such_program"), nullptr);
}

}  // namespace
}  // namespace vvr::render
