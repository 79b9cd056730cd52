#pragma once

// GLSL sources with #include (STYLE.md "GPU resources"): the .glsl files below shaders/ embedded at
// build time, expanded into one string per stage with a line map back to the original files,
// so that a driver's compile log can name the file and line where the error really is.
//
// Rules of the expander:
// - `#include "name.glsl"` is looked up beside the including file, then from the shader root.
//   It is unconditional (also inside #if) except inside a /* */ comment.
// - Each file goes into a stage once; later includes of it are dropped (once-only, like
//   `#pragma once`, which is accepted and dropped). Including a file that is still being
//   expanded is a cycle, an error naming the chain.
// - The stage file may start with its own `#version` (only comments and blank lines before
//   it); otherwise `#version <default_version>` is injected. `#define`s from the options
//   follow the #version line. An included file must not have a #version.
//
// No GL here: the build-time tool vvr_shader_expand uses the same code.

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vvr/config/result.hpp"

namespace vvr::render {

enum class ShaderStage { vertex, fragment, compute };

// From the file name: "*.vert.glsl", "*.frag.glsl", "*.comp.glsl"; nullopt for include-only files.
std::optional<ShaderStage> stage_of(std::string_view file);
std::string_view to_string(ShaderStage stage);   // "vertex", "fragment", "compute"
std::string_view short_name(ShaderStage stage);  // "vert", "frag", "comp"

struct Define {
    std::string name;
    std::string value;  // may be empty: `#define NAME`
    bool operator==(const Define&) const = default;
};
using Defines = std::vector<Define>;

struct SourceLocation {
    std::string file;  // a shader file, or "<version>" / "<defines>" for injected lines
    int line = 0;      // 1-based; 0: unknown
};

struct ExpandOptions {
    std::string default_version = "450 core";  // used when the stage file has no #version
    Defines defines;
};

// One stage's source after expansion.
struct ExpandedShader {
    std::string file;                // the stage file
    std::string text;                // what goes to the driver
    std::vector<std::string> files;  // every file in it, the stage file first

    // Where line `line` (1-based) of `text` came from; {"", 0} outside the text.
    SourceLocation origin(int line) const;

    // Rewrites the locations in a driver's info log into "file:line": Mesa's
    // "0:LINE(COL): error: ...", NVIDIA's "0(LINE) : error C...: ..." and the
    // "ERROR: 0:LINE: ..." of glslang and others. Other lines are kept as they are.
    std::string map_log(std::string_view log) const;

    struct LineOrigin {
        int file = 0;  // index into files, or kVersion / kDefines
        int line = 0;
    };
    static constexpr int kVersion = -1;
    static constexpr int kDefines = -2;
    std::vector<LineOrigin> lines;  // one per line of text
};

class ShaderLibrary {
  public:
    // Files by name (a path relative to the shader root, '/'-separated) → text.
    explicit ShaderLibrary(std::map<std::string, std::string, std::less<>> files);

    // The shaders/ folder as embedded at build time.
    static const ShaderLibrary& embedded();
    // Every *.glsl below `dir` (for tools and for editing shaders without a rebuild).
    static Result<ShaderLibrary> from_directory(const std::string& dir);

    bool contains(std::string_view name) const;
    const std::string* find(std::string_view name) const;
    std::vector<std::string> names() const;  // sorted

    // Expands stage file `file` (see the rules above). Errors name the file and line of the
    // offending #include / #version, or the include chain of a cycle.
    Result<ExpandedShader> expand(std::string_view file, const ExpandOptions& options = {}) const;

  private:
    std::map<std::string, std::string, std::less<>> files_;
};

}  // namespace vvr::render
