#include "vvr/render/brick_ring.hpp"

#include <atomic>

#include <algorithm>
#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>

namespace vvr::render {

RingSettings ring_settings_for(const config::RenderSettings& render, int frames_per_brick,
                               double fps) {
    RingSettings ring;
    ring.bricks = render.bricks;
    ring.frames_per_brick = frames_per_brick;
    ring.span_stride = span_stride_for(frames_per_brick,
                                       static_cast<int>(std::lround(render.span_interval_s * fps)));
    ring.field = render.field;
    ring.flow_max = render.flow_max;
    return ring;
}

std::uint64_t RingSettings::gpu_bytes(cv::Size size) const {
    const auto pixels = static_cast<std::uint64_t>(size.area());
    return pixels * static_cast<std::uint64_t>(field_channels(field)) *
               static_cast<std::uint64_t>(frames()) +
           pixels * 4u * static_cast<std::uint64_t>(colour_layers());
}

int field_channels(config::RenderField field) {
    return field == config::RenderField::object ? 2 : 1;
}

cv::Mat scalar_slice(const pipeline::FieldFrame& frame, config::RenderField field, float flow_max) {
    switch (field) {
        case config::RenderField::intensity:
            return frame.grey.unpack();
        case config::RenderField::object: {
            cv::Mat moving = frame.moving.unpack();
            if (frame.stationary.empty()) return moving;
            cv::max(moving, frame.stationary.unpack(), moving);
            return moving;
        }
        case config::RenderField::moving:
            return frame.moving.unpack();
        case config::RenderField::stationary:
            return frame.stationary.empty() ? cv::Mat::zeros(frame.size(), CV_8UC1)
                                            : frame.stationary.unpack();
        case config::RenderField::flow: {
            const cv::Mat flow = frame.flow.unpack();
            cv::Mat out(flow.size(), CV_8UC1);
            const float scale = 255.0f / flow_max;
            for (int y = 0; y < flow.rows; ++y) {
                const auto* f = flow.ptr<cv::Vec2f>(y);
                auto* o = out.ptr<std::uint8_t>(y);
                for (int x = 0; x < flow.cols; ++x) {
                    const float m = std::sqrt(f[x][0] * f[x][0] + f[x][1] * f[x][1]) * scale;
                    o[x] = static_cast<std::uint8_t>(std::min(255.0f, m + 0.5f));
                }
            }
            return out;
        }
    }
    return {};
}

cv::Mat volume_slice(const pipeline::FieldFrame& frame, config::RenderField field, float flow_max) {
    if (field != config::RenderField::object) return scalar_slice(frame, field, flow_max);
    const cv::Mat stationary = frame.stationary.empty() ? cv::Mat::zeros(frame.size(), CV_8UC1)
                                                        : frame.stationary.unpack();
    cv::Mat both;
    cv::merge(std::vector<cv::Mat>{frame.moving.unpack(), stationary}, both);
    return both;
}

namespace {

Result<Texture> make_volume(cv::Size size, const RingSettings& s) {
    auto volume =
        Texture::create(TextureTarget::tex_3d, field_channels(s.field) == 2 ? GL_RG8 : GL_R8,
                        {size.width, size.height, s.frames()});
    if (!volume) return Error{volume.error().kind, "brick ring: " + volume.error().message};
    // Frames wrap along z: linear filtering across the wrap joins time-adjacent frames.
    glTextureParameteri(volume->id(), GL_TEXTURE_WRAP_R, GL_REPEAT);
    return volume;
}

}  // namespace

Result<BrickRing> BrickRing::create(cv::Size size, const RingSettings& s) {
    VVR_CHECK(s.bricks >= 1 && s.frames_per_brick >= 1 && s.span_stride >= 1 &&
                  s.frames_per_brick % s.span_stride == 0,
              "ring settings: span_stride must divide the frames per brick");
    auto volume = make_volume(size, s);
    if (!volume) return volume.error();
    auto colours = Texture::create(TextureTarget::tex_2d_array, GL_RGBA8,
                                   {size.width, size.height, s.colour_layers()});
    if (!colours) return Error{colours.error().kind, "brick ring: " + colours.error().message};
    return BrickRing(size, s, std::move(volume).value(), std::move(colours).value());
}

BrickRing::BrickRing(cv::Size size, const RingSettings& settings, Texture volume, Texture colours)
    : settings_(settings),
      size_(size),
      colour_layers_(settings.colour_layers()),
      volume_(std::move(volume)),
      colours_(std::move(colours)),
      cells_(size.width, size.height, settings.frames(), cell_t_for(settings.frames_per_brick)) {
    static std::atomic<std::uint64_t> next_id{1};
    id_ = next_id.fetch_add(1);
}

std::int64_t BrickRing::first_frame() const {
    return resident_.empty() ? 0 : resident_.front()->first_frame;
}

std::int64_t BrickRing::end_frame() const {
    return resident_.empty() ? 0 : resident_.back()->first_frame + resident_.back()->frame_count;
}

std::uint64_t BrickRing::frame_bytes() const {
    std::uint64_t n = 0;
    for (const auto& brick : resident_) {
        for (const auto& f : brick->frames) n += f->bytes();
        n += brick->newest_colour.total() * brick->newest_colour.elemSize();
    }
    return n;
}

int BrickRing::colour_layer(std::int64_t frame) const {
    if (frame < first_frame() || frame >= end_frame()) return -1;
    if (frame == newest_frame()) return newest_layer();
    if (frame % settings_.span_stride != 0) return -1;
    return static_cast<int>((frame / settings_.span_stride) % (colour_layers_ - 1));
}

Status BrickRing::push(const pipeline::BrickPtr& brick) {
    VVR_CHECK(brick != nullptr && !brick->frames.empty());
    const int m = settings_.frames_per_brick;
    if (brick->frame_count > m || brick->first_frame != brick->index * m) {
        return runtime_error("brick " + std::to_string(brick->index) + ": frames [" +
                             std::to_string(brick->first_frame) + ", +" +
                             std::to_string(brick->frame_count) + ") do not fit bricks of " +
                             std::to_string(m) + " frames");
    }
    const cv::Size size = brick->frames.front()->size();
    if (size != size_) {
        return runtime_error("brick " + std::to_string(brick->index) + ": frames are " +
                             std::to_string(size.width) + "x" + std::to_string(size.height) +
                             ", the ring holds " + std::to_string(size_.width) + "x" +
                             std::to_string(size_.height));
    }
    if (!resident_.empty() && brick->index == resident_.back()->index) {
        // The newest brick grew (the live edge): upload the frames it gained.
        const int shown = resident_.back()->frame_count;
        if (brick->frame_count < shown) {
            return runtime_error("brick " + std::to_string(brick->index) + ": " +
                                 std::to_string(brick->frame_count) + " frames, fewer than the " +
                                 std::to_string(shown) + " already in the ring");
        }
        upload(*brick, shown);
        resident_.back() = brick;
        ++stats_.bricks_grown;
        return check_gl_errors("brick ring upload");
    }
    if (!resident_.empty() && brick->index != resident_.back()->index + 1) resident_.clear();
    upload(*brick, 0);
    resident_.push_back(brick);
    if (static_cast<int>(resident_.size()) > settings_.slots()) resident_.erase(resident_.begin());
    ++stats_.bricks_pushed;
    return check_gl_errors("brick ring upload");
}

Status BrickRing::set_field(config::RenderField field, float flow_max) {
    if (field == settings_.field && flow_max == settings_.flow_max) return {};
    const bool reformat = field_channels(field) != field_channels(settings_.field);
    settings_.field = field;
    settings_.flow_max = flow_max;
    if (reformat) {
        auto volume = make_volume(size_, settings_);
        if (!volume) return volume.error();
        volume_ = std::move(volume).value();
    }
    for (const auto& brick : resident_) upload(*brick, 0);
    return check_gl_errors("brick ring upload");
}

void BrickRing::upload(const pipeline::Brick& brick, int from) {
    const int m = settings_.frames_per_brick;
    const int slot = static_cast<int>(brick.index % settings_.slots());
    const auto w = static_cast<std::size_t>(size_.width);
    const auto h = static_cast<std::size_t>(size_.height);
    const auto count = static_cast<std::size_t>(brick.frame_count);
    const auto first = static_cast<std::size_t>(from);

    // The macro-cells the new frames touch: from the cell holding frame
    // `from` on. A new brick's cells cover the whole slot (what the slot's old
    // brick left there goes), its missing frames counting as zero; a growing
    // brick's cells past its frames are still zero from its first upload.
    const int cell_t = cells_.cell_t();
    const int cells_first = from - from % cell_t;
    const int cells_end = from == 0 ? m : (brick.frame_count + cell_t - 1) / cell_t * cell_t;

    // The slices; the new ones, packed, in one sub-image upload.
    const int channels = field_channels(settings_.field);
    const std::size_t row = w * static_cast<std::size_t>(channels);
    staging_.resize(row * h * (count - first));
    std::vector<cv::Mat> slices;
    slices.reserve(static_cast<std::size_t>(cells_end - cells_first));
    for (std::size_t i = static_cast<std::size_t>(cells_first); i < count; ++i) {
        cv::Mat slice = volume_slice(*brick.frames[i], settings_.field, settings_.flow_max);
        VVR_CHECK(slice.type() == CV_MAKETYPE(CV_8U, channels) && slice.size() == size_);
        if (i >= first) {
            for (std::size_t y = 0; y < h; ++y) {
                std::memcpy(staging_.data() + ((i - first) * h + y) * row,
                            slice.ptr(static_cast<int>(y)), row);
            }
        }
        slices.push_back(std::move(slice));
    }
    if (count > first) {
        volume_.upload({0, 0, slot * m + from},
                       {size_.width, size_.height, brick.frame_count - from},
                       channels == 2 ? GL_RG : GL_RED, GL_UNSIGNED_BYTE, staging_.data());
        stats_.bytes_uploaded += staging_.size();
    }
    if (from == 0) ++stats_.slot_uploads;
    stats_.frames_uploaded += count - first;

    while (static_cast<int>(slices.size()) < cells_end - cells_first) {
        slices.emplace_back(cv::Mat::zeros(size_, CV_MAKETYPE(CV_8U, channels)));
    }
    cells_.update(slot * m + cells_first, slices);

    // Colour frames for the video span: the stride's frames and the newest.
    cv::Mat rgba;
    auto upload_colour = [&](const cv::Mat& bgr, int layer) {
        if (bgr.empty()) return;  // a frame the bricks keep no colour of
        cv::cvtColor(bgr, rgba, cv::COLOR_BGR2RGBA);
        colours_.upload({0, 0, layer}, {size_.width, size_.height, 1}, GL_RGBA, GL_UNSIGNED_BYTE,
                        rgba.data);
        stats_.bytes_uploaded += rgba.total() * 4;
    };
    for (std::size_t i = first; i < count; ++i) {
        const std::int64_t frame = brick.first_frame + static_cast<std::int64_t>(i);
        if (frame % settings_.span_stride == 0) {
            upload_colour(brick.frames[i]->frame->colour,
                          static_cast<int>((frame / settings_.span_stride) % (colour_layers_ - 1)));
        }
    }
    upload_colour(
        brick.newest_colour.empty() ? brick.frames[count - 1]->frame->colour : brick.newest_colour,
        colour_layers_ - 1);
    ++version_;
}

}  // namespace vvr::render
