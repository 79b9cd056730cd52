#include "vvr/render/volume_renderer.hpp"

#include "vvr/render/illustration_renderer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "vvr/render/gl/program.hpp"

namespace vvr::render {
namespace {

constexpr float kPi = 3.14159265358979f;

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The transfer function as the ray caster reads it: premultiplied, with the
// per-voxel opacity corrected for a step of `steps_per_voxel` samples.
std::vector<std::uint8_t> tf_texels(const TransferFunction& tf, float samples_per_voxel) {
    std::vector<std::uint8_t> out(TransferFunction::kSize * 4);
    for (int i = 0; i < TransferFunction::kSize; ++i) {
        const auto& e = tf.rgba[static_cast<std::size_t>(i)];
        const float a =
            1.0f - std::pow(1.0f - std::clamp(e[3], 0.0f, 1.0f), 1.0f / samples_per_voxel);
        auto q = [](float v) {
            return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
        };
        std::uint8_t* texel = out.data() + 4 * i;
        texel[0] = q(e[0] * a);
        texel[1] = q(e[1] * a);
        texel[2] = q(e[2] * a);
        texel[3] = q(a);
    }
    return out;
}

void set_volume_space(const Program& p, const VolumeGeometry& g) {
    p.set("u_r_min", g.r_min);
    p.set("u_r_max", g.r_max);
    p.set("u_y_s", g.y_s);
    p.set("u_width", g.width);
    p.set("u_depth", g.depth);
}

// Pixels the volume can cover: the projected corners of its bounds.
cv::Rect screen_bounds(const Camera& cam, const VolumeGeometry& g, cv::Size size) {
    const glm::vec3 lo = g.bounds_min();
    const glm::vec3 hi = g.bounds_max();
    const glm::mat4 vp = cam.projection * cam.view;
    float x0 = 1.0f;
    float y0 = 1.0f;
    float x1 = -1.0f;
    float y1 = -1.0f;
    for (int corner = 0; corner < 8; ++corner) {
        const glm::vec4 c = vp * glm::vec4(corner & 1 ? hi.x : lo.x, corner & 2 ? hi.y : lo.y,
                                           corner & 4 ? hi.z : lo.z, 1.0f);
        if (c.w <= 1e-6f) return {0, 0, size.width, size.height};  // behind the eye
        x0 = std::min(x0, c.x / c.w);
        x1 = std::max(x1, c.x / c.w);
        y0 = std::min(y0, c.y / c.w);
        y1 = std::max(y1, c.y / c.w);
    }
    auto px = [](float ndc, int n) {
        return std::clamp(static_cast<int>(std::floor((ndc * 0.5f + 0.5f) * n)), 0, n);
    };
    const int left = px(x0, size.width);
    const int bottom = px(y0, size.height);
    const int right = std::min(size.width, px(x1, size.width) + 1);
    const int top = std::min(size.height, px(y1, size.height) + 1);
    return {left, bottom, std::max(0, right - left), std::max(0, top - bottom)};
}

}  // namespace

FrameWindow default_window(const BrickRing& ring) {
    const std::int64_t end = ring.end_frame();
    return {std::max(ring.first_frame(), end - ring.settings().window_frames()), end};
}

float frame_t(const FrameWindow& window, double frame) {
    return static_cast<float>((static_cast<double>(window.end) - frame - 0.5) /
                              static_cast<double>(window.frames()));
}

std::vector<SpanSlice> span_slices(const BrickRing& ring, const FrameWindow& window,
                                   config::SpanMode mode) {
    std::vector<SpanSlice> out;
    if (mode == config::SpanMode::none || window.end <= window.first) return out;
    // The newest frame caps the open end at t_C = 0.
    out.push_back({0.0f, ring.newest_frame() == window.end - 1
                             ? ring.newest_layer()
                             : ring.colour_layer(window.end - 1)});
    if (out.back().layer < 0) out.pop_back();
    const std::int64_t stride = mode == config::SpanMode::fixed ? ring.settings().frames_per_brick
                                                                : ring.settings().span_stride;
    const std::int64_t start = (window.end - 2) / stride * stride;
    for (std::int64_t f = start; f >= window.first && static_cast<int>(out.size()) < kMaxSpans;
         f -= stride) {
        const int layer = ring.colour_layer(f);
        if (layer < 0) continue;
        // At the frame's slice centre.
        out.push_back({frame_t(window, static_cast<double>(f)), layer});
    }
    return out;
}

Result<VolumeRenderer> VolumeRenderer::create() {
    VolumeRenderer r;
    r.vao_ = VertexArray::create();
    auto tf = Texture::create(TextureTarget::tex_1d, GL_RGBA8, {TransferFunction::kSize, 1, 1});
    if (!tf) return tf.error();
    r.tf_texture_ = std::move(tf).value();
    r.tf_texture_.set_filter(GL_NEAREST, GL_NEAREST);  // 14% faster than filtered on llvmpipe
    auto tf_stationary =
        Texture::create(TextureTarget::tex_1d, GL_RGBA8, {TransferFunction::kSize, 1, 1});
    if (!tf_stationary) return tf_stationary.error();
    r.tf_stationary_texture_ = std::move(tf_stationary).value();
    r.tf_stationary_texture_.set_filter(GL_NEAREST, GL_NEAREST);
    // Build every variant now, so a shader problem shows at start-up, not mid-stream.
    for (const char* name : {"raycast",
                             "raycast_skip",
                             "raycast_box",
                             "raycast_box_skip",
                             "raycast_two",
                             "raycast_two_skip",
                             "raycast_box_two",
                             "raycast_box_two_skip",
                             "raycast_iso_toon",
                             "raycast_iso_silhouette",
                             "raycast_iso_toon_silhouette",
                             "raycast_box_iso_toon",
                             "raycast_box_iso_silhouette",
                             "raycast_box_iso_toon_silhouette",
                             "raycast_iso_plain",
                             "raycast_box_iso_plain",
                             "stroke_video",
                             "stroke_video_box",
                             "span",
                             "span_box",
                             "glyph",
                             "glyph_box",
                             "trace",
                             "trace_box"}) {
        auto p = build_registered_program(name);
        if (!p) return p.error();
        r.programs_.emplace(name, std::move(p).value());
    }
    const ArrowMesh arrow = make_arrow_mesh();
    auto vertices =
        Buffer::create(arrow.vertices.size() * sizeof(glm::vec4), arrow.vertices.data(), 0);
    if (!vertices) return vertices.error();
    auto indices =
        Buffer::create(arrow.indices.size() * sizeof(std::uint32_t), arrow.indices.data(), 0);
    if (!indices) return indices.error();
    r.arrow_vertices_ = std::move(vertices).value();
    r.arrow_indices_ = std::move(indices).value();
    r.arrow_index_count_ = static_cast<GLsizei>(arrow.indices.size());
    r.glyph_vao_ = VertexArray::create();
    glVertexArrayElementBuffer(r.glyph_vao_.id(), r.arrow_indices_.id());
    // The trace texture: one zebra period, light then dark, smooth at the edges.
    constexpr int kZebra = 32;
    auto zebra = Texture::create(TextureTarget::tex_1d, GL_R8, {kZebra, 1, 1});
    if (!zebra) return zebra.error();
    r.zebra_ = std::move(zebra).value();
    std::vector<std::uint8_t> stripes(kZebra);
    for (int i = 0; i < kZebra; ++i)
        stripes[static_cast<std::size_t>(i)] = i < kZebra / 2 ? 255 : 64;
    r.zebra_.upload({0, 0, 0}, {kZebra, 1, 1}, GL_RED, GL_UNSIGNED_BYTE, stripes.data());
    r.zebra_.set_filter(GL_LINEAR, GL_LINEAR);
    glTextureParameteri(r.zebra_.id(), GL_TEXTURE_WRAP_S, GL_REPEAT);
    GLfloat widths[2] = {1.0f, 1.0f};
    glGetFloatv(GL_ALIASED_LINE_WIDTH_RANGE, widths);
    r.max_line_width_ = std::max(1.0f, widths[1]);
    if (Status st = check_gl_errors("flow geometry set-up"); !st) return st.error();
    return r;
}

namespace {

// Uploads `bytes` into `buffer`, growing it (to twice what it held, at least)
// when it is too small; nothing to upload leaves it as it is.
Status upload_grown(Buffer& buffer, const void* data, std::size_t bytes) {
    if (bytes == 0) return {};
    if (buffer.size() < bytes) {
        auto b = Buffer::create(std::max(bytes, buffer.size() * 2));
        if (!b) return b.error();
        buffer = std::move(b).value();
    }
    buffer.upload(0, bytes, data);
    return {};
}

template <typename T>
Status upload_grown(Buffer& buffer, const std::vector<T>& items) {
    return upload_grown(buffer, items.data(), items.size() * sizeof(T));
}

}  // namespace

void RingRenderState::bind(const BrickRing& ring) {
    if (ring_id_ == ring.id()) return;
    *this = RingRenderState{};
    ring_id_ = ring.id();
}

Status VolumeRenderer::upload_geometry(RingRenderState& state, const FlowGeometry& g) {
    for (Status st : {upload_grown(state.glyph_records_, g.glyphs),
                      upload_grown(state.seed_points_, g.seed_points),
                      upload_grown(state.trace_vertices_, g.vertices)}) {
        if (!st) return st;
    }
    return check_gl_errors("flow geometry upload");
}

Status VolumeRenderer::draw_strokes(const BrickRing& ring, RingRenderState& state,
                                    const config::RenderSettings& s, const FrameWindow& window,
                                    const glm::mat4& view_proj) {
    const auto t0 = Clock::now();
    const auto& bricks = stroke_cache_.update(ring.resident(), StrokeParams::from(s));
    // Upload what is new; forget what this ring does not show any more.
    auto& uploaded = state.uploaded_strokes_;
    std::erase_if(uploaded, [&](const auto& kv) {
        return std::none_of(bricks.begin(), bricks.end(),
                            [&](const auto& b) { return b->version == kv.first; });
    });
    for (const auto& b : bricks) {
        if (b->packed.points.empty() || uploaded.contains(b->version)) continue;
        auto points = Buffer::create(b->packed.points.size() * sizeof(std::uint32_t),
                                     b->packed.points.data(), 0);
        if (!points) return points.error();
        auto infos = Buffer::create(b->packed.strokes.size() * sizeof(std::uint32_t),
                                    b->packed.strokes.data(), 0);
        if (!infos) return infos.error();
        uploaded.emplace(b->version, RingRenderState::UploadedStrokes{std::move(points).value(),
                                                                      std::move(infos).value()});
    }
    stats_.strokes_ms = ms_since(t0);

    const Program& p =
        program(s.layout == config::Layout::box ? "stroke_video_box" : "stroke_video");
    p.use();
    set_volume_space(p, geometry_);
    p.set("u_view_proj", view_proj);
    p.set("u_eye", camera_.eye);
    p.set("u_cull", 0);
    p.set("u_frames", static_cast<float>(window.frames()));
    const config::IllustrationSettings& ill = s.illustration;
    // Ink that shows on the background: over a dark one the paper's colour.
    const glm::vec3 background = rgb(s.background);
    const bool dark = glm::dot(background, glm::vec3(0.299f, 0.587f, 0.114f)) < 0.5f;
    const bool over_surface = ill.mode == config::IllustrationMode::hatching_surface;
    p.set("u_light", headlight(camera_));
    p.set("u_ink_front", dark && !over_surface ? rgb(ill.paper) : rgb(ill.ink_front));
    p.set("u_ink_back", rgb(ill.ink_back));
    p.set("u_paper", over_surface ? rgb(ill.paper) : background);
    p.set("u_cross_cos", std::cos(glm::radians(ill.cross_hatch_deg)));
    const cv::Size frame = ring.frame_size();
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glLineWidth(std::clamp(ill.stroke_width, 1.0f, max_line_width_));
    glBindVertexArray(vao_.id());
    for (const auto& b : bricks) {
        auto it = uploaded.find(b->version);
        if (it == uploaded.end() || b->counts.empty()) continue;
        p.set("u_span", glm::vec3(b->dims[0] - 1, b->dims[1] - 1, b->dims[2] - 1));
        p.set("u_cell", glm::vec2(static_cast<float>(b->downsample) / frame.width,
                                  static_cast<float>(b->downsample) / frame.height));
        p.set("u_end", static_cast<float>(window.end - b->first_frame));
        it->second.points.bind_base(GL_SHADER_STORAGE_BUFFER, 0);
        it->second.strokes.bind_base(GL_SHADER_STORAGE_BUFFER, 1);
        glMultiDrawArrays(GL_LINE_STRIP, b->firsts.data(), b->counts.data(),
                          static_cast<GLsizei>(b->counts.size()));
        stats_.strokes += static_cast<int>(b->counts.size());
    }
    glLineWidth(1.0f);
    glDisable(GL_DEPTH_TEST);
    return check_gl_errors("hatching strokes");
}

Status VolumeRenderer::draw_geometry(const RingRenderState& state, const FlowGeometry& g,
                                     const config::RenderSettings& s, const FrameWindow& window,
                                     cv::Size frame, const glm::mat4& view_proj) {
    const std::string layout_key = s.layout == config::Layout::box ? "_box" : "";
    const auto set_flow_space = [&](const Program& p, config::GlyphColour colour) {
        p.use();
        set_volume_space(p, geometry_);
        p.set("u_view_proj", view_proj);
        p.set("u_end", static_cast<float>(window.end - g.base));
        p.set("u_frames", static_cast<float>(window.frames()));
        p.set("u_frame_size", glm::vec2(frame.width, frame.height));
        p.set("u_vt", s.vt);
        p.set("u_colour_mode", colour == config::GlyphColour::magnitude ? 1 : 0);
        p.set("u_flow_max", s.flow_max);
    };
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    if (!g.glyphs.empty()) {
        const Program& p = program("glyph" + layout_key);
        set_flow_space(p, s.glyphs.colour);
        p.set("u_eye", camera_.eye);
        p.set("u_length_per_flow",
              s.glyphs.scale * kGlyphGridPx * geometry_.width / static_cast<float>(frame.width));
        arrow_vertices_.bind_base(GL_SHADER_STORAGE_BUFFER, 0);
        state.glyph_records_.bind_base(GL_SHADER_STORAGE_BUFFER, 1);
        state.seed_points_.bind_base(GL_SHADER_STORAGE_BUFFER, 2);
        glyph_vao_.bind();
        glDrawElementsInstanced(GL_TRIANGLES, arrow_index_count_, GL_UNSIGNED_INT, nullptr,
                                static_cast<GLsizei>(g.glyphs.size()));
    }
    if (!g.line_first.empty()) {
        const Program& p = program("trace" + layout_key);
        set_flow_space(p, s.streamlines.colour);
        p.set("u_textured", s.streamlines.texture);
        p.set("u_stripes", s.streamlines.stripes);
        p.set("u_phase", s.streamlines.phase);
        p.set("u_zebra", 0);
        zebra_.bind(0);
        state.trace_vertices_.bind_base(GL_SHADER_STORAGE_BUFFER, 3);
        glLineWidth(std::clamp(s.streamlines.width * static_cast<float>(render_size_.width) /
                                   static_cast<float>(output_size_.width),
                               1.0f, max_line_width_));
        vao_.bind();
        glMultiDrawArrays(GL_LINE_STRIP, g.line_first.data(), g.line_count.data(),
                          static_cast<GLsizei>(g.line_first.size()));
        glLineWidth(1.0f);
    }
    glDisable(GL_DEPTH_TEST);
    return check_gl_errors("flow geometry");
}

const Program& VolumeRenderer::program(const std::string& name) const {
    return programs_.at(name);  // all built in create()
}

Status VolumeRenderer::ensure_targets(cv::Size render_size, cv::Size output_size) {
    if (render_size == render_size_ && output_size == output_size_) return {};
    auto geom = ColourDepthTarget::create({render_size.width, render_size.height});
    if (!geom) return geom.error();
    auto make = [](cv::Size s) {
        return Texture::create(TextureTarget::tex_2d, GL_RGBA8, {s.width, s.height, 1});
    };
    auto rc = make(render_size);
    auto oc = make(output_size);
    for (const auto* t : {&rc, &oc}) {
        if (!*t) return t->error();
    }
    geom_ = std::move(geom).value();
    ray_colour_ = std::move(rc).value();
    out_colour_ = std::move(oc).value();
    ray_fb_ = Framebuffer::create();
    ray_fb_.attach_colour(0, ray_colour_);
    out_fb_ = Framebuffer::create();
    out_fb_.attach_colour(0, out_colour_);
    for (const auto* fb : {&ray_fb_, &out_fb_}) {
        if (Status s = fb->check_complete(); !s) return s;
    }
    render_size_ = render_size;
    output_size_ = output_size;
    return {};
}

Status VolumeRenderer::update_skip(const BrickRing& ring, RingRenderState& state,
                                   const TransferFunction& tf) {
    Texture& skip_texture = state.skip_texture_;
    MacroCells::Distances& distances = state.distances_;
    std::vector<std::uint8_t> key = tf.rgba8();
    if (ring.version() == state.skip_version_ && key == state.skip_tf_) return {};
    const MacroCells& cells = ring.cells();
    distances = cells.distances(tf);
    const glm::ivec3 size(cells.cells_x(), cells.cells_y(), cells.cells_t());
    if (skip_texture.empty() || skip_texture.size() != size) {
        auto t = Texture::create(TextureTarget::tex_3d, GL_R8, size);
        if (!t) return t.error();
        skip_texture = std::move(t).value();
        skip_texture.set_filter(GL_NEAREST, GL_NEAREST);
        glTextureParameteri(skip_texture.id(), GL_TEXTURE_WRAP_R, GL_REPEAT);
    }
    skip_texture.upload({0, 0, 0}, size, GL_RED, GL_UNSIGNED_BYTE, distances.cells.data());
    state.skip_version_ = ring.version();
    state.skip_tf_ = std::move(key);
    return check_gl_errors("macro-cell upload");
}

Result<cv::Mat> VolumeRenderer::render(const BrickRing& ring, RingRenderState& state,
                                       const config::RenderSettings& s,
                                       std::optional<FrameWindow> requested, float scale,
                                       const FlowGeometry* given_geometry) {
    const auto t0 = Clock::now();
    state.bind(ring);
    const FrameWindow window = requested.value_or(default_window(ring));
    if (window.end <= window.first || window.first < ring.first_frame() ||
        window.end > ring.end_frame()) {
        return usage_error("frames [" + std::to_string(window.first) + ", " +
                           std::to_string(window.end) + ") are not in the ring, which holds [" +
                           std::to_string(ring.first_frame()) + ", " +
                           std::to_string(ring.end_frame()) + ")");
    }
    // The ring's field decides the functions: the object field's two
    // channels take one each; the stationary field alone takes its own.
    const config::RenderField field = ring.settings().field;
    const bool two = field_channels(field) == 2;
    auto tf = field == config::RenderField::stationary
                  ? make_stationary_transfer_function(s.transfer_function)
                  : make_transfer_function(s.transfer_function);
    if (!tf) return tf.error();
    auto tf_stationary = make_stationary_transfer_function(s.transfer_function);
    if (!tf_stationary) return tf_stationary.error();

    const cv::Size output(s.width, s.height);
    const float k = std::clamp(scale, 0.05f, 1.0f);
    const cv::Size size(std::max(16, static_cast<int>(std::lround(s.width * k))),
                        std::max(16, static_cast<int>(std::lround(s.height * k))));
    if (Status st = ensure_targets(size, output); !st) return st.error();

    const cv::Size frame = ring.frame_size();
    geometry_ = make_geometry(s, frame.width, frame.height);
    camera_ = orbit_camera(s.camera, geometry_, static_cast<float>(s.width) / s.height);
    window_ = window;
    const glm::mat4 view_proj = camera_.projection * camera_.view;
    const bool box = s.layout == config::Layout::box;
    const std::string layout_key = box ? "_box" : "";

    // Pass 1: the opaque video span, with depth.
    geom_.framebuffer.bind();
    glClearColor(s.background[0], s.background[1], s.background[2], 1.0f);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    const std::vector<SpanSlice> spans = span_slices(ring, window, s.span);
    if (!spans.empty()) {
        const Program& span = program("span" + layout_key);
        span.use();
        set_volume_space(span, geometry_);
        span.set("u_view_proj", view_proj);
        std::vector<float> ts;
        std::vector<int> layers;
        for (const SpanSlice& slice : spans) {
            ts.push_back(slice.t);
            layers.push_back(slice.layer);
        }
        const auto n = static_cast<GLsizei>(spans.size());
        glProgramUniform1fv(span.id(), span.uniform_location("u_span_t"), n, ts.data());
        glProgramUniform1iv(span.id(), span.uniform_location("u_span_layer"), n, layers.data());
        span.set("u_frames", 0);
        ring.colours().bind(0);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LESS);
        vao_.bind();
        glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, n);
        glDisable(GL_DEPTH_TEST);
    }

    // ... and the flow geometry, opaque, with depth.
    const auto t_geometry = Clock::now();
    const FlowGeometry* geometry = given_geometry;
    if (!geometry) {
        const FlowGeometryParams params = FlowGeometryParams::from(s);
        if (params.any()) geometry = &state.geometry_cache_.update(ring.resident(), params);
    }
    stats_.glyphs = geometry ? static_cast<int>(geometry->glyphs.size()) : 0;
    stats_.lines = geometry ? static_cast<int>(geometry->line_first.size()) : 0;
    stats_.line_vertices = geometry ? static_cast<int>(geometry->vertices.size()) : 0;
    if (geometry && (given_geometry || geometry->version != state.uploaded_version_)) {
        if (Status st = upload_geometry(state, *geometry); !st) return st.error();
        state.uploaded_version_ = given_geometry ? ~0ull : geometry->version;
    }
    stats_.geometry_ms = ms_since(t_geometry);
    if (stats_.glyphs > 0 || stats_.lines > 0) {
        if (Status st = draw_geometry(state, *geometry, s, window, frame, view_proj); !st)
            return st.error();
    }

    // ... and the hatching strokes.
    const config::IllustrationMode ill = s.illustration.mode;
    const bool hatching = ill == config::IllustrationMode::hatching ||
                          ill == config::IllustrationMode::hatching_surface;
    stats_.strokes = 0;
    stats_.strokes_ms = 0.0;
    if (hatching) {
        if (Status st = draw_strokes(ring, state, s, window, view_proj); !st) return st.error();
    }

    // Pass 2: rays through the shell, over the span's colour and depth.
    if (Status st = update_skip(ring, state, two ? with_max_opacity(*tf, *tf_stationary) : *tf);
        !st)
        return st.error();
    // The iso-surface (SPEC §4) instead of the transfer function's volume:
    // no macro-cell skipping there (its cells are empty by the function).
    // Strokes alone augment the transfer function's volume; over the surface
    // they go with its plain iso-surface.
    const bool iso = ill == config::IllustrationMode::toon ||
                     ill == config::IllustrationMode::silhouette ||
                     ill == config::IllustrationMode::toon_silhouette ||
                     ill == config::IllustrationMode::hatching_surface;
    const bool skip = !iso && s.empty_space_skipping && state.distances_.empty_fraction >= 0.5;
    const std::string variant = !iso                                    ? (skip ? "_skip" : "")
                                : ill == config::IllustrationMode::toon ? "_iso_toon"
                                : ill == config::IllustrationMode::silhouette ? "_iso_silhouette"
                                : ill == config::IllustrationMode::hatching_surface
                                    ? "_iso_plain"
                                    : "_iso_toon_silhouette";
    const Program& ray = program("raycast" + layout_key + (two && !iso ? "_two" : "") + variant);

    const std::vector<std::uint8_t> texels = tf_texels(*tf, s.samples_per_voxel);
    tf_texture_.upload({0, 0, 0}, {TransferFunction::kSize, 1, 1}, GL_RGBA, GL_UNSIGNED_BYTE,
                       texels.data());
    if (two) {
        const std::vector<std::uint8_t> second = tf_texels(*tf_stationary, s.samples_per_voxel);
        tf_stationary_texture_.upload({0, 0, 0}, {TransferFunction::kSize, 1, 1}, GL_RGBA,
                                      GL_UNSIGNED_BYTE, second.data());
    }

    glBlitNamedFramebuffer(geom_.framebuffer.id(), ray_fb_.id(), 0, 0, size.width, size.height, 0,
                           0, size.width, size.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    ray_fb_.bind();
    const cv::Rect scissor = screen_bounds(camera_, geometry_, size);
    glEnable(GL_SCISSOR_TEST);
    glScissor(scissor.x, scissor.y, scissor.width, scissor.height);

    ray.use();
    set_volume_space(ray, geometry_);
    ray.set("u_inv_view_proj", glm::inverse(view_proj));
    ray.set("u_eye", camera_.eye);
    ray.set("u_viewport", glm::vec4(0.0f, 0.0f, size.width, size.height));
    // Texture z = (φ + 0.5) / ring frames at t_C = frame_t(window, φ).
    const int ring_frames = ring.ring_frames();
    const auto n = static_cast<float>(window.frames());
    ray.set("u_z0", static_cast<float>(window.end % ring_frames) / ring_frames);
    ray.set("u_z_per_t", n / ring_frames);
    ray.set("u_t_range", glm::vec2(frame_t(window, static_cast<double>(window.end - 1)),
                                   frame_t(window, static_cast<double>(window.first))));
    const float voxel = std::min(geometry_.width / frame.width, geometry_.y_s / frame.height);
    const float step = voxel / s.samples_per_voxel;
    ray.set("u_step", step);
    if (iso) {
        ray.set("u_iso", s.illustration.iso);
        ray.set("u_voxel", voxel);
        set_illustration_uniforms(ray, s.illustration, headlight(camera_));
    }
    ray.set("u_early", s.early_termination);
    ray.set("u_volume", 0);
    ray.set("u_tf", 1);
    ray.set("u_geom_colour", 2);
    ray.set("u_geom_depth", 3);
    ring.volume().bind(0);
    tf_texture_.bind(1);
    if (two && !iso) {
        ray.set("u_tf_stationary", 5);
        tf_stationary_texture_.bind(5);
    }
    geom_.colour.bind(2);
    geom_.depth.bind(3);
    if (skip) {
        const MacroCells& cells = ring.cells();
        ray.set("u_skip", 4);
        ray.set(
            "u_skip_scale",
            glm::vec3(static_cast<float>(frame.width) / (MacroCells::kCellXY * cells.cells_x()),
                      static_cast<float>(frame.height) / (MacroCells::kCellXY * cells.cells_y()),
                      1.0f));
        const float t_length = box ? geometry_.depth : kPi * geometry_.r_min;
        ray.set("u_skip_length", std::min({geometry_.width * MacroCells::kCellXY / frame.width,
                                           geometry_.y_s * MacroCells::kCellXY / frame.height,
                                           t_length * static_cast<float>(cells.cell_t()) / n}));
        state.skip_texture_.bind(4);
    }
    draw_fullscreen_triangle(vao_);
    glDisable(GL_SCISSOR_TEST);

    // Pass 3: the preview's scale-up.
    const Framebuffer* result = &ray_fb_;
    if (size != output) {
        glBlitNamedFramebuffer(ray_fb_.id(), out_fb_.id(), 0, 0, size.width, size.height, 0, 0,
                               output.width, output.height, GL_COLOR_BUFFER_BIT, GL_LINEAR);
        result = &out_fb_;
    }
    if (Status st = check_gl_errors("volume render"); !st) return st.error();

    // llvmpipe draws asynchronously: finish first, so readback_ms is the read alone.
    glFinish();
    const auto t_read = Clock::now();
    auto rgba = read_rgba8_image(*result);
    if (!rgba) return rgba.error();
    cv::Mat bgr;
    cv::cvtColor(*rgba, bgr, cv::COLOR_RGBA2BGR);
    stats_.skipped_empty_space = skip;
    stats_.empty_fraction = state.distances_.empty_fraction;
    stats_.spans = static_cast<int>(spans.size());
    stats_.readback_ms = ms_since(t_read);
    stats_.render_ms = ms_since(t0);
    return bgr;
}

}  // namespace vvr::render
