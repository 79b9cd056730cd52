// The #include expander and the line map (shader_source.hpp).

#include "vvr/render/gl/shader_source.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <system_error>
#include <utility>

#include "embedded_shaders.hpp"

namespace vvr::render {
namespace {

namespace fs = std::filesystem;

// Lines without their terminator ("\n" or "\r\n"); a final newline ends the last line.
std::vector<std::string_view> split_lines(std::string_view text) {
    std::vector<std::string_view> lines;
    while (!text.empty()) {
        const auto end = text.find('\n');
        std::string_view line = text.substr(0, end);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        lines.push_back(line);
        if (end == std::string_view::npos) break;
        text.remove_prefix(end + 1);
    }
    return lines;
}

bool is_space(char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; }

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

bool is_identifier(std::string_view s) {
    if (s.empty() || std::isdigit(static_cast<unsigned char>(s.front())) != 0) return false;
    return std::all_of(s.begin(), s.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
    });
}

// The code of `line` with its comments replaced by a space, as the GLSL preprocessor sees it.
// `in_comment` carries an open /* */ comment from one line to the next. GLSL has no string
// literals, so no quoting to care about.
std::string code_of(std::string_view line, bool& in_comment) {
    std::string code;
    for (std::size_t i = 0; i < line.size(); ++i) {
        if (in_comment) {
            if (line.compare(i, 2, "*/") == 0) {
                in_comment = false;
                code += ' ';
                ++i;
            }
        } else if (line.compare(i, 2, "//") == 0) {
            break;
        } else if (line.compare(i, 2, "/*") == 0) {
            in_comment = true;
            ++i;
        } else {
            code += line[i];
        }
    }
    return code;
}

struct Directive {
    std::string_view keyword;  // "include", "version", ...
    std::string_view rest;
};

std::optional<Directive> directive_of(std::string_view code) {
    code = trim(code);
    if (code.empty() || code.front() != '#') return std::nullopt;
    code = trim(code.substr(1));
    std::size_t n = 0;
    while (n < code.size() && (std::isalnum(static_cast<unsigned char>(code[n])) != 0)) ++n;
    return Directive{code.substr(0, n), trim(code.substr(n))};
}

// A '/'-separated path inside the shader root, or "" if it would leave the root.
std::string normalise(std::string_view path) {
    const fs::path p = fs::path(std::string(path)).lexically_normal();
    if (p.empty() || p.is_absolute()) return {};
    const std::string s = p.generic_string();
    if (s == ".." || s.starts_with("../")) return {};
    return s;
}

// Reads a decimal number off the front of `s`.
bool read_int(std::string_view& s, int& value) {
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (ec != std::errc() || end == s.data()) return false;
    s.remove_prefix(static_cast<std::size_t>(end - s.data()));
    return true;
}

// Removes `token` from the front of `s` if it is there.
bool eat(std::string_view& s, std::string_view token) {
    if (!s.starts_with(token)) return false;
    s.remove_prefix(token.size());
    return true;
}

std::string location(std::string_view file, int line) {
    return std::string(file) + ":" + std::to_string(line);
}

// One stage's expansion: the files being expanded (innermost last) and those already in it.
class Expander {
  public:
    Expander(const ShaderLibrary& library, ExpandedShader& out) : library_(library), out_(out) {}

    // Appends `name` (text `text`) to the output; `skip_line` (1-based, 0: none) is the stage
    // file's #version line, already emitted.
    Status expand(const std::string& name, std::string_view text, int skip_line) {
        stack_.push_back(name);
        done_.insert(name);
        const int index = static_cast<int>(out_.files.size());
        out_.files.push_back(name);
        const bool stage_file = index == 0;

        bool in_comment = false;
        int line_no = 0;
        for (const std::string_view line : split_lines(text)) {
            ++line_no;
            const std::string code = code_of(line, in_comment);
            if (line_no == skip_line) continue;
            if (const auto d = directive_of(code)) {
                if (d->keyword == "include") {
                    Status s = include(name, line_no, d->rest);
                    if (!s) return s;
                    continue;
                }
                if (d->keyword == "version") {
                    return input_error(location(name, line_no) +
                                       (stage_file ? ": #version must come first in a stage file "
                                                     "(only comments may precede it)"
                                                   : ": #version in an include-only file (only "
                                                     "the stage file may have one)"));
                }
                if (d->keyword == "pragma" && d->rest == "once") continue;
            }
            out_.text.append(line);
            out_.text += '\n';
            out_.lines.push_back({index, line_no});
        }
        stack_.pop_back();
        return {};
    }

  private:
    Status include(const std::string& from, int line_no, std::string_view rest) {
        const auto malformed = [&] {
            return input_error(location(from, line_no) + ": malformed #include " +
                               std::string(rest) + " (expected #include \"file.glsl\")");
        };
        if (rest.size() < 2 || rest.front() != '"') return malformed();
        const auto close = rest.find('"', 1);
        if (close == std::string_view::npos || !trim(rest.substr(close + 1)).empty()) {
            return malformed();
        }
        const std::string_view wanted = rest.substr(1, close - 1);

        // Beside the including file first, then from the root.
        std::string resolved;
        const std::string dir = fs::path(from).parent_path().generic_string();
        for (const std::string& candidate :
             {dir.empty() ? std::string() : normalise(dir + "/" + std::string(wanted)),
              normalise(wanted)}) {
            if (!candidate.empty() && library_.contains(candidate)) {
                resolved = candidate;
                break;
            }
        }
        if (resolved.empty()) {
            return input_error(location(from, line_no) + ": #include \"" + std::string(wanted) +
                               "\": no such shader file");
        }
        if (std::find(stack_.begin(), stack_.end(), resolved) != stack_.end()) {
            std::string chain;
            for (const std::string& f : stack_) chain += f + " -> ";
            return input_error(location(from, line_no) + ": include cycle: " + chain + resolved);
        }
        if (done_.contains(resolved)) return {};  // once-only
        return expand(resolved, *library_.find(resolved), 0);
    }

    const ShaderLibrary& library_;
    ExpandedShader& out_;
    std::vector<std::string> stack_;
    std::set<std::string, std::less<>> done_;
};

std::string read_file(const fs::path& path, std::error_code& ec) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        ec = std::make_error_code(std::errc::no_such_file_or_directory);
        return {};
    }
    return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

std::optional<ShaderStage> stage_of(std::string_view file) {
    if (file.ends_with(".vert.glsl")) return ShaderStage::vertex;
    if (file.ends_with(".frag.glsl")) return ShaderStage::fragment;
    if (file.ends_with(".comp.glsl")) return ShaderStage::compute;
    return std::nullopt;
}

std::string_view to_string(ShaderStage stage) {
    switch (stage) {
        case ShaderStage::vertex:
            return "vertex";
        case ShaderStage::fragment:
            return "fragment";
        case ShaderStage::compute:
            return "compute";
    }
    return "?";
}

std::string_view short_name(ShaderStage stage) {
    switch (stage) {
        case ShaderStage::vertex:
            return "vert";
        case ShaderStage::fragment:
            return "frag";
        case ShaderStage::compute:
            return "comp";
    }
    return "?";
}

SourceLocation ExpandedShader::origin(int line) const {
    if (line < 1 || line > static_cast<int>(lines.size())) return {};
    const LineOrigin& o = lines[static_cast<std::size_t>(line - 1)];
    if (o.file == kVersion) return {"<version>", o.line};
    if (o.file == kDefines) return {"<defines>", o.line};
    return {files[static_cast<std::size_t>(o.file)], o.line};
}

std::string ExpandedShader::map_log(std::string_view log) const {
    std::string out;
    for (const std::string_view line : split_lines(log)) {
        if (!out.empty()) out += '\n';
        // Only source string 0: the driver gets the stage as one string.
        std::string_view rest = line;
        std::string kind;  // "ERROR: " / "WARNING: " of the glslang form
        for (const std::string_view tag : {"ERROR: ", "WARNING: "}) {
            if (rest.starts_with(tag)) {
                kind = tag;
                rest.remove_prefix(tag.size());
            }
        }
        int number = 0;
        int column = -1;
        bool parsed = false;
        if (kind.empty() && rest.starts_with("0:")) {  // Mesa: 0:LINE(COL): text
            rest.remove_prefix(2);
            parsed = read_int(rest, number) && eat(rest, "(") && read_int(rest, column) &&
                     eat(rest, "):");
        } else if (kind.empty() && rest.starts_with("0(")) {  // NVIDIA: 0(LINE) : text
            rest.remove_prefix(2);
            parsed =
                read_int(rest, number) && eat(rest, ")") && (eat(rest, " :") || eat(rest, ":"));
        } else if (!kind.empty() && rest.starts_with("0:")) {  // glslang: ERROR: 0:LINE: text
            rest.remove_prefix(2);
            parsed = read_int(rest, number) && eat(rest, ":");
        }
        const SourceLocation loc = parsed ? origin(number) : SourceLocation{};
        if (loc.line == 0) {
            out.append(line);
            continue;
        }
        if (rest.starts_with(' ')) rest.remove_prefix(1);
        out += kind;
        out += location(loc.file, loc.line);
        if (column >= 0) {
            out += '(';
            out += std::to_string(column);
            out += ')';
        }
        out += ": ";
        out.append(rest);
    }
    while (!out.empty() && is_space(out.back())) out.pop_back();
    return out;
}

ShaderLibrary::ShaderLibrary(std::map<std::string, std::string, std::less<>> files)
    : files_(std::move(files)) {}

const ShaderLibrary& ShaderLibrary::embedded() {
    static const ShaderLibrary library = [] {
        std::map<std::string, std::string, std::less<>> files;
        for (const auto& f : detail::embedded_shader_files()) {
            files.emplace(std::string(f.name), std::string(f.text));
        }
        return ShaderLibrary(std::move(files));
    }();
    return library;
}

Result<ShaderLibrary> ShaderLibrary::from_directory(const std::string& dir) {
    std::map<std::string, std::string, std::less<>> files;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
         it.increment(ec)) {
        if (!it->is_regular_file() || it->path().extension() != ".glsl") continue;
        std::string text = read_file(it->path(), ec);
        if (ec) return input_error(it->path().string() + ": cannot read: " + ec.message());
        files.emplace(fs::relative(it->path(), dir).generic_string(), std::move(text));
    }
    if (ec) return input_error(dir + ": cannot list shader files: " + ec.message());
    return ShaderLibrary(std::move(files));
}

bool ShaderLibrary::contains(std::string_view name) const { return files_.contains(name); }

const std::string* ShaderLibrary::find(std::string_view name) const {
    const auto it = files_.find(name);
    return it == files_.end() ? nullptr : &it->second;
}

std::vector<std::string> ShaderLibrary::names() const {
    std::vector<std::string> names;
    names.reserve(files_.size());
    for (const auto& [name, text] : files_) names.push_back(name);
    return names;
}

Result<ExpandedShader> ShaderLibrary::expand(std::string_view file,
                                             const ExpandOptions& options) const {
    const std::string name = normalise(file);
    const std::string* text = find(name);
    if (text == nullptr) {
        std::string known;
        for (const auto& [n, t] : files_) known += (known.empty() ? "" : ", ") + n;
        return input_error("shader file \"" + std::string(file) + "\" not found (known: " + known +
                           ")");
    }

    ExpandedShader out;
    out.file = name;
    const std::vector<std::string_view> lines = split_lines(*text);

    // The stage file's own #version: the first line with code, if it is one.
    int version_line = 0;
    bool in_comment = false;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const std::string code = code_of(lines[i], in_comment);
        if (trim(code).empty()) continue;
        const auto d = directive_of(code);
        if (d && d->keyword == "version") version_line = static_cast<int>(i) + 1;
        break;
    }
    if (version_line > 0) {
        out.text.append(lines[static_cast<std::size_t>(version_line - 1)]);
        out.lines.push_back({0, version_line});
    } else {
        out.text += "#version " + options.default_version;
        out.lines.push_back({ExpandedShader::kVersion, 1});
    }
    out.text += '\n';

    int define_no = 0;
    for (const Define& d : options.defines) {
        ++define_no;
        if (!is_identifier(d.name)) {
            return usage_error(name + ": define \"" + d.name + "\" is not a GLSL identifier");
        }
        if (d.value.find_first_of("\r\n") != std::string::npos) {
            return usage_error(name + ": define " + d.name + " has a line break in its value");
        }
        out.text += "#define " + d.name + (d.value.empty() ? "" : " " + d.value) + "\n";
        out.lines.push_back({ExpandedShader::kDefines, define_no});
    }

    Expander expander(*this, out);
    Status s = expander.expand(name, *text, version_line);
    if (!s) return s.error();
    return out;
}

}  // namespace vvr::render
