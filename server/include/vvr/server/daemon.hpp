#pragma once

// vvrd's parts wired together: a SourceRunner per source, the RenderService,
// the EventHub and the HttpServer (README "vvrd"). Stop order: sources,
// renderer, server, events, so that nothing calls into a part that is gone.

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vvr/config/daemon.hpp"
#include "vvr/config/result.hpp"
#include "vvr/pipeline/record/recorder.hpp"
#include "vvr/pipeline/source/source.hpp"
#include "vvr/render/gl/egl_context.hpp"
#include "vvr/server/event_hub.hpp"
#include "vvr/server/http_server.hpp"
#include "vvr/server/render_service.hpp"
#include "vvr/server/source_runner.hpp"
#include "vvr/server/status.hpp"

namespace vvr::server {

// The config as a whole against the GPU (at start): every source's ring
// within the context's texture limits (`gl`), all together within
// /server/memory_budget_mb; an error names the keys to change. `infos`: what
// each input reported when opened (nullopt: not open yet).
Status check_gpu_memory(const config::DaemonConfig& config,
                        const std::vector<std::optional<pipeline::SourceInfo>>& infos,
                        const render::GlInfo& gl);

class Daemon final : public StreamBackend {
  public:
    // Checks the sources' inputs (a malformed one is an error naming its key;
    // a file or device that is missing now is retried), starts the renderer,
    // listens, and starts the sources.
    static Result<std::unique_ptr<Daemon>> start(const config::DaemonConfig& config,
                                                 const render::EglOptions& egl = {});
    ~Daemon() override;

    int port() const { return http_->port(); }
    std::string url() const;
    void stop();

    DaemonSnapshot snapshot() const;

    // StreamBackend (the server's thread).
    const std::vector<std::string>& source_ids() const override { return ids_; }
    std::size_t slot_count() const override { return slots_; }
    std::optional<std::size_t> review_slot(std::size_t source) const override;
    StreamImagePtr latest(std::size_t source) const override;
    bool image_current(std::size_t source) const override;
    void request_image(std::size_t source) override;
    void watch(std::size_t source, int delta) override;
    void watch_tiles(int delta) override;
    StreamImagePtr latest_tile(std::size_t source) const override;
    std::string wall_hello() const override;
    std::string wall_status(std::size_t source) const override;
    std::string control(std::size_t source, const ControlMessage& message) override;
    std::string hello(std::size_t source) const override;
    std::string source_status(std::size_t source) const override;
    std::string api_status() const override;
    std::string api_sources() const override;
    std::optional<std::vector<std::uint8_t>> mask_view(std::size_t source) const override;
    std::string metrics() const override;
    Result<std::string> api_events(const EventQuery& query) const override;
    std::optional<std::vector<std::uint8_t>> event_thumbnail(const std::string& id) const override;
    std::uint64_t event_seq() const override;
    std::vector<std::string> event_messages(std::size_t source,
                                            std::uint64_t& after) const override;
    std::string api_recordings(std::optional<std::size_t> source) const override;
    Result<ClipResponse> open_clip(std::size_t source, std::int64_t from, std::int64_t to) override;

    // The events' store and publisher (any thread).
    EventHub& events() { return *events_; }

  private:
    Status start_recorders();
    // The source a slot shows: itself, or the source a review slot reviews.
    std::size_t home_of(std::size_t slot) const;
    SourceSnapshot source_snapshot(std::size_t source) const;
    std::optional<RecordingStatus> recording_status(std::size_t source) const;
    // A source's segments: its recorder's, or what its folder holds.
    std::vector<pipeline::Segment> segments_of(std::size_t source) const;
    explicit Daemon(const config::DaemonConfig& config);

    config::DaemonConfig config_;
    std::vector<std::string> ids_;
    std::chrono::steady_clock::time_point started_;
    std::unique_ptr<RenderService> render_;
    std::unique_ptr<EventHub> events_;  // before the runners, which feed it
    std::vector<std::unique_ptr<SourceRunner>> runners_;
    // Recordings (README "Recordings"): a folder per source under the
    // recordings' folder; a recorder per recorded source (null for the
    // others), fed by its runner, so stopped after the runners.
    std::filesystem::path recordings_dir_;
    std::shared_ptr<pipeline::RecordingBudget> recording_budget_;
    std::vector<std::unique_ptr<pipeline::Recorder>> recorders_;
    // Slots (render service, runners_): the sources, then one review per
    // recorded source; review_slots_[source] is its slot (0: none).
    std::size_t slots_ = 0;
    std::vector<std::size_t> review_slots_;
    std::unique_ptr<HttpServer> http_;
    std::atomic<HttpServer*> notify_{nullptr};
    bool stopped_ = false;
};

}  // namespace vvr::server
