#include "vvr/render/illustration_renderer.hpp"

#include <algorithm>
#include <chrono>

#include <glm/gtc/matrix_transform.hpp>
#include <opencv2/imgproc.hpp>

#include "vvr/render/gl/program.hpp"

namespace vvr::render {
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

Result<IllustrationRenderer> IllustrationRenderer::create() {
    IllustrationRenderer r;
    r.vao_ = VertexArray::create();
    for (const char* name :
         {"stroke", "iso_plain", "iso_toon", "iso_silhouette", "iso_toon_silhouette"}) {
        auto p = build_registered_program(name);
        if (!p) return p.error();
        r.programs_.emplace(name, std::move(p).value());
    }
    return r;
}

Status IllustrationRenderer::set_volume(const pipeline::Volume& volume) {
    const glm::ivec3 dims(volume.dims[0], volume.dims[1], volume.dims[2]);
    auto t = Texture::create(TextureTarget::tex_3d, GL_R32F, dims);
    if (!t) return t.error();
    volume_ = std::move(t).value();
    volume_.upload({0, 0, 0}, dims, GL_RED, GL_FLOAT, volume.values.data());
    dims_ = dims;
    // The regions of the pyramid level that skipping uses (SPEC §4 "Pyramid").
    const pipeline::Pyramid pyramid = pipeline::build_pyramid(volume);
    const std::size_t level = std::min<std::size_t>(kSkipLevel, pyramid.levels.size() - 1);
    const pipeline::PyramidLevel& l = pyramid.levels[level];
    const glm::ivec3 skip_dims(l.dims[0], l.dims[1], l.dims[2]);
    std::vector<std::uint8_t> minmax(2 * l.min.size());
    for (std::size_t i = 0; i < l.min.size(); ++i) {
        minmax[2 * i] = l.min[i];
        minmax[2 * i + 1] = l.max[i];
    }
    auto skip = Texture::create(TextureTarget::tex_3d, GL_RG8, skip_dims);
    if (!skip) return skip.error();
    skip_ = std::move(skip).value();
    skip_.upload({0, 0, 0}, skip_dims, GL_RG, GL_UNSIGNED_BYTE, minmax.data());
    skip_.set_filter(GL_NEAREST, GL_NEAREST);
    skip_cells_ = 2 << level;
    skip_range_ = {pyramid.value_lo, pyramid.value_hi};
    // The longest side two units long.
    voxel_ = 2.0f / static_cast<float>(std::max(1, std::max({dims.x, dims.y, dims.z}) - 1));
    return check_gl_errors("illustration volume upload");
}

Status IllustrationRenderer::set_strokes(const pipeline::Strokes& strokes) {
    firsts_.clear();
    counts_.clear();
    if (strokes.strokes.empty()) return {};
    const pipeline::PackedStrokes packed = pipeline::pack_strokes(
        strokes, {std::max(dims_.x, 1), std::max(dims_.y, 1), std::max(dims_.z, 1)});
    for (const pipeline::Stroke& st : strokes.strokes) {
        firsts_.push_back(static_cast<GLint>(st.first));
        counts_.push_back(static_cast<GLsizei>(st.count));
    }
    auto points =
        Buffer::create(packed.points.size() * sizeof(std::uint32_t), packed.points.data(), 0);
    if (!points) return points.error();
    auto infos =
        Buffer::create(packed.strokes.size() * sizeof(std::uint32_t), packed.strokes.data(), 0);
    if (!infos) return infos.error();
    vertices_ = std::move(points).value();
    strokes_ = std::move(infos).value();
    stroke_bytes_ = packed.bytes();
    return check_gl_errors("stroke upload");
}

Status IllustrationRenderer::ensure_targets(int width, int height) {
    if (width == width_ && height == height_) return {};
    auto st = ColourDepthTarget::create({width, height});
    if (!st) return st.error();
    auto oc = Texture::create(TextureTarget::tex_2d, GL_RGBA8, {width, height, 1});
    if (!oc) return oc.error();
    stroke_ = std::move(st).value();
    out_colour_ = std::move(oc).value();
    out_fb_ = Framebuffer::create();
    out_fb_.attach_colour(0, out_colour_);
    if (Status s = out_fb_.check_complete(); !s) return s;
    width_ = width;
    height_ = height;
    return {};
}

void set_illustration_uniforms(const Program& p, const config::IllustrationSettings& s,
                               const glm::vec3& light) {
    const bool plain = s.mode == config::IllustrationMode::hatching_surface ||
                       s.mode == config::IllustrationMode::silhouette;
    p.set("u_light", light);
    p.set("u_tone_light", plain ? rgb(s.paper) : rgb(s.tone_light));
    p.set("u_tone_dark", rgb(s.tone_dark));
    p.set("u_toon_offset", s.toon_offset);
    p.set("u_silhouette", s.silhouette);
}

Result<cv::Mat> IllustrationRenderer::render(const config::IllustrationSettings& s,
                                             const config::CameraSettings& camera, int width,
                                             int height) {
    if (volume_.empty()) return usage_error("illustration: no volume to render");
    const auto t0 = Clock::now();
    if (Status st = ensure_targets(width, height); !st) return st.error();
    VolumeGeometry box;
    box.layout = config::Layout::box;
    const glm::vec3 extent = glm::vec3(dims_ - 1) * voxel_;
    box.width = extent.x;
    box.y_s = extent.y;
    box.depth = extent.z;
    camera_ = orbit_camera(camera, box, static_cast<float>(width) / static_cast<float>(height));
    const glm::mat4 view_proj = camera_.projection * camera_.view;
    const glm::vec3 light = headlight(camera_);
    const bool strokes = s.mode == config::IllustrationMode::hatching ||
                         s.mode == config::IllustrationMode::hatching_surface;

    // Pass 1: the strokes, with depth, over the paper.
    stroke_.framebuffer.bind();
    glViewport(0, 0, width, height);
    const glm::vec3 paper = rgb(s.paper);
    glClearColor(paper.r, paper.g, paper.b, 1.0f);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    stats_ = {};
    if (strokes && !counts_.empty()) {
        const Program& p = programs_.at("stroke");
        p.use();
        p.set("u_view_proj", view_proj);
        p.set("u_voxel", voxel_);
        p.set("u_span", glm::vec3(dims_ - 1));
        p.set("u_eye", camera_.eye);
        // Strokes facing wholly away are behind the (closed) surface: not drawn in either mode.
        p.set("u_cull", 1);
        p.set("u_light", light);
        p.set("u_ink_front", rgb(s.ink_front));
        p.set("u_ink_back", rgb(s.ink_back));
        p.set("u_paper", paper);
        p.set("u_cross_cos", std::cos(glm::radians(s.cross_hatch_deg)));
        vertices_.bind_base(GL_SHADER_STORAGE_BUFFER, 0);
        strokes_.bind_base(GL_SHADER_STORAGE_BUFFER, 1);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LESS);
        glLineWidth(std::max(1.0f, s.stroke_width));
        glBindVertexArray(vao_.id());
        glMultiDrawArrays(GL_LINE_STRIP, firsts_.data(), counts_.data(),
                          static_cast<GLsizei>(counts_.size()));
        glDisable(GL_DEPTH_TEST);
        glLineWidth(1.0f);
        stats_.strokes = static_cast<int>(counts_.size());
        stats_.points = static_cast<int>(firsts_.empty() ? 0 : firsts_.back() + counts_.back());
    }

    // Pass 2: the surface (not for strokes alone).
    const Framebuffer* result = &stroke_.framebuffer;
    if (s.mode != config::IllustrationMode::hatching) {
        const char* name = s.mode == config::IllustrationMode::toon         ? "iso_toon"
                           : s.mode == config::IllustrationMode::silhouette ? "iso_silhouette"
                           : s.mode == config::IllustrationMode::toon_silhouette
                               ? "iso_toon_silhouette"
                               : "iso_plain";
        const Program& p = programs_.at(name);
        out_fb_.bind();
        glViewport(0, 0, width, height);
        p.use();
        p.set("u_inv_view_proj", glm::inverse(view_proj));
        p.set("u_eye", camera_.eye);
        p.set("u_viewport", glm::vec4(0.0f, 0.0f, width, height));
        p.set("u_dims", glm::vec3(dims_));
        p.set("u_voxel", voxel_);
        p.set("u_iso", s.iso);
        p.set("u_step", 0.75f * voxel_);  // bisection refines the crossing
        set_illustration_uniforms(p, s, light);
        p.set("u_volume", 0);
        p.set("u_stroke_colour", 1);
        p.set("u_stroke_depth", 2);
        p.set("u_skip", 3);
        p.set("u_skip_dims", glm::vec3(skip_.size()));
        p.set("u_skip_cells", static_cast<float>(skip_cells_));
        p.set("u_skip_range", skip_range_);
        volume_.bind(0);
        stroke_.colour.bind(1);
        stroke_.depth.bind(2);
        skip_.bind(3);
        draw_fullscreen_triangle(vao_);
        result = &out_fb_;
    }
    if (Status st = check_gl_errors("illustration render"); !st) return st.error();
    glFinish();
    auto rgba = read_rgba8_image(*result);
    if (!rgba) return rgba.error();
    cv::Mat bgr;
    cv::cvtColor(*rgba, bgr, cv::COLOR_RGBA2BGR);
    stats_.render_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    return bgr;
}

}  // namespace vvr::render
