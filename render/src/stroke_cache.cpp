#include "vvr/render/stroke_cache.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/illustration/curvature.hpp"
#include "vvr/render/brick_ring.hpp"

namespace vvr::render {

StrokeParams StrokeParams::from(const config::RenderSettings& s) {
    StrokeParams p;
    p.field = s.field;
    p.flow_max = s.flow_max;
    p.iso = s.illustration.iso;
    return p;
}

std::shared_ptr<const BrickStrokes> StrokeCache::build(const pipeline::Brick& brick,
                                                       const StrokeParams& params,
                                                       const std::atomic<bool>* cancel) {
    const auto cancelled = [cancel] { return cancel && cancel->load(); };
    auto out = std::make_shared<BrickStrokes>();
    out->first_frame = brick.first_frame;
    out->frames = static_cast<int>(brick.frames.size());
    if (brick.frames.empty()) return out;
    const cv::Size frame = brick.frames.front()->size();
    const cv::Size half(std::max(1, frame.width / out->downsample),
                        std::max(1, frame.height / out->downsample));
    pipeline::Volume volume({half.width, half.height, out->frames});
    for (int z = 0; z < out->frames; ++z) {
        if (cancelled()) return nullptr;
        cv::Mat slice;
        cv::resize(
            scalar_slice(*brick.frames[static_cast<std::size_t>(z)], params.field, params.flow_max),
            slice, half, 0, 0, cv::INTER_AREA);
        for (int y = 0; y < half.height; ++y) {
            const auto* row = slice.ptr<std::uint8_t>(y);
            for (int x = 0; x < half.width; ++x) volume.at(x, y, z) = row[x] / 255.0f;
        }
    }
    out->dims = volume.dims;
    if (cancelled()) return nullptr;
    pipeline::CurvatureSettings curvature;
    curvature.cancel = cancel;  // stops at the next row, not at the end of the stage
    const pipeline::CurvatureField field = pipeline::compute_curvature(volume, curvature);
    if (cancelled()) return nullptr;
    const pipeline::Pyramid pyramid = pipeline::build_pyramid(field);
    pipeline::SeedingSettings seeding;
    seeding.iso = params.iso;
    seeding.random_seed = static_cast<std::uint32_t>(brick.first_frame + 1);
    const auto seeds = pipeline::place_seeds(field, pyramid, seeding);
    if (cancelled()) return nullptr;
    pipeline::StrokeSettings strokes;
    strokes.iso = params.iso;
    strokes.max_length = 8.0f;
    strokes.cross_hatches = params.cross_hatches;
    strokes.cancel = cancel;
    // Around the time axis: a tube's strokes circle it the same way.
    strokes.reference = *pipeline::parse_reference_field("cylindrical:z", volume.dims);
    const pipeline::Strokes traced = pipeline::trace_strokes(field, seeds, strokes);
    if (cancelled()) return nullptr;
    out->packed = pipeline::pack_strokes(traced, volume.dims);
    for (const pipeline::Stroke& s : traced.strokes) {
        out->firsts.push_back(static_cast<int>(s.first));
        out->counts.push_back(static_cast<int>(s.count));
    }
    return out;
}

namespace {

// A build that fails (no memory, an OpenCV error) gives the brick no strokes
// and says why, rather than ending the render thread.
std::shared_ptr<const BrickStrokes> build_or_none(const pipeline::BrickPtr& brick,
                                                  const StrokeParams& params,
                                                  const std::atomic<bool>* cancel = nullptr) {
    try {
        return StrokeCache::build(*brick, params, cancel);
    } catch (const std::exception& e) {
        spdlog::error("hatching strokes of frames [{}, {}): {}", brick->first_frame,
                      brick->first_frame + brick->frame_count, e.what());
        auto none = std::make_shared<BrickStrokes>();
        none->first_frame = brick->first_frame;
        none->frames = brick->frame_count;
        return none;
    }
}

}  // namespace

struct StrokeCache::Build {
    pipeline::BrickPtr brick;  // kept alive while the build waits or runs
    StrokeParams params;
    int frames = 0;
    std::atomic<bool> cancel{false};
    std::atomic<bool> done{false};
    std::shared_ptr<const BrickStrokes> result;  // written before done, read after
};

// A fixed number of threads taking builds in order; a cancelled build that
// has not started is skipped.
class StrokeCache::Pool {
  public:
    explicit Pool(int threads) {
        for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { work(); });
    }
    ~Pool() {
        {
            std::lock_guard lock(mu_);
            stop_ = true;
            for (auto& b : queue_) b->cancel = true;
            queue_.clear();
        }
        wake_.notify_all();
        for (auto& t : threads_) t.join();
    }
    void submit(std::shared_ptr<Build> build) {
        {
            std::lock_guard lock(mu_);
            queue_.push_back(std::move(build));
        }
        wake_.notify_one();
    }
    int running() const {
        std::lock_guard lock(mu_);
        return static_cast<int>(running_.size());
    }
    int peak() const {
        std::lock_guard lock(mu_);
        return peak_;
    }
    int started() const {
        std::lock_guard lock(mu_);
        return started_;
    }

  private:
    void work() {
        for (;;) {
            std::shared_ptr<Build> b;
            {
                std::unique_lock lock(mu_);
                wake_.wait(lock, [this] { return stop_ || !queue_.empty(); });
                if (stop_) return;
                b = std::move(queue_.front());
                queue_.pop_front();
                if (b->cancel) continue;
                running_.push_back(b.get());
                ++started_;
                peak_ = std::max(peak_, static_cast<int>(running_.size()));
            }
            b->result = build_or_none(b->brick, b->params, &b->cancel);
            b->brick.reset();
            b->done = true;
            std::lock_guard lock(mu_);
            std::erase(running_, b.get());
        }
    }

    mutable std::mutex mu_;
    std::condition_variable wake_;
    std::deque<std::shared_ptr<Build>> queue_;  // guarded by mu_
    std::vector<Build*> running_;               // guarded by mu_
    int peak_ = 0;                              // guarded by mu_
    int started_ = 0;                           // guarded by mu_
    bool stop_ = false;                         // guarded by mu_
    std::vector<std::thread> threads_;
};

StrokeCache::StrokeCache(bool asynchronous, int max_builds)
    : asynchronous_(asynchronous), max_builds_(std::max(1, max_builds)) {}

StrokeCache::StrokeCache(StrokeCache&&) noexcept = default;
StrokeCache& StrokeCache::operator=(StrokeCache&&) noexcept = default;

StrokeCache::~StrokeCache() {
    for (auto& [key, e] : entries_) {
        if (e.building) e.building->cancel = true;
    }
    pool_.reset();  // joins: a running build stops at its next stage
}

void StrokeCache::set_asynchronous(bool asynchronous, int max_builds) {
    asynchronous_ = asynchronous;
    max_builds_ = std::max(1, max_builds);
}

int StrokeCache::pending() const {
    int n = 0;
    for (const auto& [key, e] : entries_) n += e.building != nullptr;
    return n;
}

int StrokeCache::running() const { return pool_ ? pool_->running() : 0; }
int StrokeCache::peak_running() const { return pool_ ? pool_->peak() : 0; }
int StrokeCache::builds_started() const { return pool_ ? pool_->started() : 0; }

const std::vector<std::shared_ptr<const BrickStrokes>>& StrokeCache::update(
    const std::vector<pipeline::BrickPtr>& resident, const StrokeParams& params) {
    const auto t0 = std::chrono::steady_clock::now();
    stats_ = {};
    const auto stamp = [&](const std::shared_ptr<const BrickStrokes>& built) {
        auto versioned = std::make_shared<BrickStrokes>(*built);
        versioned->version = next_version_++;
        ++stats_.built;
        return std::shared_ptr<const BrickStrokes>(std::move(versioned));
    };
    // Finished builds are taken, whoever's brick they are.
    for (auto& [key, e] : entries_) {
        if (e.building && e.building->done) {
            if (e.building->result) {
                e.strokes = stamp(e.building->result);
                e.params = e.building->params;
                e.frames = e.building->frames;
            }
            e.building.reset();
        }
    }
    // Entries of freed bricks go; their builds are cancelled.
    std::erase_if(entries_, [](const auto& kv) {
        if (!kv.second.brick.expired()) return false;
        if (kv.second.building) kv.second.building->cancel = true;
        return true;
    });

    current_.clear();
    for (const pipeline::BrickPtr& brick : resident) {
        if (brick->growing) continue;  // built once it completes
        auto it = entries_.find(brick.get());
        if (it != entries_.end() && it->second.brick.lock() != brick) {
            if (it->second.building) it->second.building->cancel = true;
            entries_.erase(it);  // another brick at a freed one's address
            it = entries_.end();
        }
        if (it == entries_.end()) {
            Entry fresh;
            fresh.brick = brick;
            it = entries_.emplace(brick.get(), std::move(fresh)).first;
        }
        Entry& e = it->second;
        const bool current = e.strokes && e.params == params && e.frames == brick->frame_count;
        if (!current) {
            if (!asynchronous_) {
                e.strokes = stamp(build_or_none(brick, params));
                e.params = params;
                e.frames = brick->frame_count;
            } else if (!e.building || e.building->params != params ||
                       e.building->frames != brick->frame_count) {
                // Supersedes the brick's stale build: waiting, it is skipped;
                // running, it stops at its next stage. No thread is added.
                if (e.building) e.building->cancel = true;
                auto b = std::make_shared<Build>();
                b->brick = brick;  // shared and immutable: read on the pool's thread
                b->params = params;
                b->frames = brick->frame_count;
                e.building = b;
                if (!pool_) pool_ = std::make_unique<Pool>(max_builds_);
                pool_->submit(std::move(b));
            }
        }
        // What the brick had before, until its new strokes are ready.
        if (e.strokes && e.params == params) current_.push_back(e.strokes);
    }
    stats_.build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return current_;
}

}  // namespace vvr::render
