// vvr_shader_expand OUT_DIR [SHADER_DIR]
//
// Writes every stage of the shader library, expanded as the renderer expands it, for
// glslangValidator (CTest render_glslang.*): OUT_DIR/<stage file> with no defines, and
// OUT_DIR/programs/<program>.<vert|frag|comp>.glsl for each registered program with its
// defines. The library is the embedded one unless SHADER_DIR is given. Each file ends with its
// line map as comments (appended, so glslang's line numbers stay those of the expanded text).
// Exit status 1 if any stage fails to expand (the others are still written).

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include "vvr/render/gl/programs.hpp"
#include "vvr/render/gl/shader_source.hpp"

namespace {

namespace fs = std::filesystem;
using vvr::render::ExpandedShader;

std::string line_map(const ExpandedShader& s) {
    std::string out = "// ---- line map: expanded lines -> source ----\n";
    const int n = static_cast<int>(s.lines.size());
    for (int first = 1; first <= n;) {
        const auto start = s.origin(first);
        int last = first;
        while (last < n) {
            const auto next = s.origin(last + 1);
            if (next.file != start.file || next.line != start.line + (last + 1 - first)) break;
            ++last;
        }
        out += "// " + std::to_string(first) + (last > first ? "-" + std::to_string(last) : "") +
               ": " + start.file + ":" + std::to_string(start.line) +
               (last > first ? "-" + std::to_string(start.line + last - first) : "") + "\n";
        first = last + 1;
    }
    return out;
}

bool write(const fs::path& path, const ExpandedShader& s) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
    std::ofstream out(path, std::ios::binary);
    out << s.text << line_map(s);
    if (!out) {
        std::fprintf(stderr, "%s: cannot write\n", path.string().c_str());
        return false;
    }
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2 || argc > 3) {
        std::fprintf(stderr, "usage: %s OUT_DIR [SHADER_DIR]\n", argv[0]);
        return 2;
    }
    const fs::path out_dir = argv[1];
    std::optional<vvr::render::ShaderLibrary> from_dir;
    if (argc == 3) {
        auto lib = vvr::render::ShaderLibrary::from_directory(argv[2]);
        if (!lib) {
            std::fprintf(stderr, "%s\n", lib.error().message.c_str());
            return 1;
        }
        from_dir.emplace(std::move(lib).value());
    }
    const auto& library = from_dir ? *from_dir : vvr::render::ShaderLibrary::embedded();

    std::error_code ec;
    fs::remove_all(out_dir, ec);  // no stale stages of deleted files
    bool ok = true;
    int written = 0;
    for (const std::string& name : library.names()) {
        if (!vvr::render::stage_of(name)) continue;
        auto s = library.expand(name);
        if (!s) {
            std::fprintf(stderr, "%s\n", s.error().message.c_str());
            ok = false;
            continue;
        }
        ok = write(out_dir / name, *s) && ok;
        ++written;
    }
    for (const auto& p : vvr::render::registered_programs()) {
        for (const std::string* file : {&p.vertex, &p.fragment, &p.compute}) {
            if (file->empty()) continue;
            const auto stage = vvr::render::stage_of(*file);
            auto s = library.expand(*file, {"450 core", p.defines});
            if (!stage || !s) {
                std::fprintf(stderr, "program %s: %s\n", p.name.c_str(),
                             !stage ? ("\"" + *file + "\" is not a stage file").c_str()
                                    : s.error().message.c_str());
                ok = false;
                continue;
            }
            const std::string out_name =
                p.name + "." + std::string(vvr::render::short_name(*stage)) + ".glsl";
            ok = write(out_dir / "programs" / out_name, *s) && ok;
            ++written;
        }
    }
    std::printf("%d expanded stages in %s\n", written, out_dir.string().c_str());
    return ok ? 0 : 1;
}
