#include "vvr/pipeline/analysis/events.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <tuple>

#include <spdlog/spdlog.h>

#include <opencv2/imgproc.hpp>
#include "vvr/pipeline/analysis/background_model.hpp"
#include "vvr/pipeline/analysis/event_score.hpp"

namespace vvr::pipeline {
namespace {

constexpr double kEndAfterS = 0.5;         // a track unseen this long has ended
constexpr double kOccludedS = 5.0;         // ... or this long while another covers it
constexpr double kStartSpan = 2.0;         // ... as are those away from the border this early
constexpr double kStillWindowS = 1.0;      // stillness: where the centre was this long ago
constexpr double kLowForS = 1.0;           // fell: low this long
constexpr double kThingSettleS = 0.3;      // a stationary component judged after this long
constexpr double kHistoryS = 20.0;         // box history kept per track
constexpr double kBeforeS = 60.0;          // the views from before, one a second
constexpr double kMaxBlobFraction = 0.5;   // larger: the camera moved, no object
constexpr std::size_t kClutterBlobs = 12;  // more at once: the camera moved
constexpr double kClutterS = 2.0;          // ... and for this long after
constexpr double kUpdateIou = 0.5;
constexpr double kSwapSpanS =
    1.0;  // one leaves as another comes: the inner edge's turn within this
constexpr double kSwapTurnS = 0.2;     // ... at least this long ago
constexpr double kSwapJitterPx = 2.0;  // ... steadily: steps back no larger than this
constexpr double kSwapSteady = 0.9;    // ... in this share of the frames
constexpr double kSwapMinPx = 8.0;  // ... by at least this much each way (or a quarter of its size)
                                    // // an open event's box moved: told as an update

double overlap(const cv::Rect& a, const cv::Rect& b) {
    const double inter = (a & b).area();
    const double smaller = std::min(a.area(), b.area());
    return smaller > 0 ? inter / smaller : 0.0;
}

cv::Point2d centre_of(const cv::Rect& r) { return {r.x + r.width / 2.0, r.y + r.height / 2.0}; }

cv::Rect shifted(const cv::Rect& r, cv::Point2d by) {
    return {r.x + static_cast<int>(std::lround(by.x)), r.y + static_cast<int>(std::lround(by.y)),
            r.width, r.height};
}

double aspect(const cv::Rect& r) { return r.width > 0 ? double(r.height) / r.width : 0.0; }

}  // namespace

EventDetector::EventDetector(const config::EventRuleSettings& rules, double stationary_after_s,
                             cv::Size working, cv::Size input, double fps, std::string source)
    : rules_(rules),
      stationary_after_s_(stationary_after_s),
      working_(working),
      input_(input),
      fps_(fps > 0.0 ? fps : 25.0),
      source_(std::move(source)) {}

std::vector<EventDetector::Blob> EventDetector::blobs(const cv::Mat& mask,
                                                      const cv::Mat& flow) const {
    std::vector<Blob> out;
    if (mask.empty()) return out;
    const int on = cv::countNonZero(mask);
    // Nothing, or so much that the camera moved or the whole view changed.
    if (on < rules_.min_area || on > kMaxBlobFraction * 0.6 * mask.total()) return out;
    // Parts of one body (limbs, a carried bag, a gap from a shadow) a few
    // pixels apart are one object: components of the mask grown by 4 px, each
    // with the box and area of its own pixels.
    static const cv::Mat grow = cv::getStructuringElement(cv::MORPH_ELLIPSE, {9, 9});
    cv::Mat grown;
    cv::dilate(mask, grown, grow);
    cv::Mat labels;
    const int n = cv::connectedComponents(grown, labels, 8, CV_32S);
    labels.setTo(0, mask == 0);
    std::vector<Blob> found(static_cast<std::size_t>(n));
    std::vector<int> x0(found.size(), mask.cols), y0(found.size(), mask.rows), x1(found.size(), -1),
        y1(found.size(), -1);
    std::vector<double> sx(found.size(), 0.0), sy(found.size(), 0.0);
    for (int y = 0; y < mask.rows; ++y) {
        const int* l = labels.ptr<int>(y);
        for (int x = 0; x < mask.cols; ++x) {
            const auto i = static_cast<std::size_t>(l[x]);
            if (i == 0) continue;
            ++found[i].area;
            x0[i] = std::min(x0[i], x);
            x1[i] = std::max(x1[i], x);
            y0[i] = std::min(y0[i], y);
            y1[i] = std::max(y1[i], y);
            sx[i] += x;
            sy[i] += y;
        }
    }
    for (std::size_t i = 1; i < found.size(); ++i) {
        Blob& b = found[i];
        if (b.area == 0) continue;
        b.box = {x0[i], y0[i], x1[i] - x0[i] + 1, y1[i] - y0[i] + 1};
        b.centre = {sx[i] / b.area, sy[i] / b.area};
        if (!flow.empty()) {
            const cv::Scalar m = cv::mean(flow(b.box), labels(b.box) == static_cast<int>(i));
            b.flow = {m[0], m[1]};
        }
        out.push_back(b);
    }
    // A body cut across (a belt of background colour, the ghost of a start
    // place over it) is one object: parts stacked over each other, sharing
    // most of their width, with a gap under a third of their height, merge.
    for (bool merged = true; merged;) {
        merged = false;
        for (std::size_t i = 0; i < out.size() && !merged; ++i) {
            for (std::size_t j = i + 1; j < out.size() && !merged; ++j) {
                const cv::Rect& a = out[i].box;
                const cv::Rect& b = out[j].box;
                const int shared = std::min(a.x + a.width, b.x + b.width) - std::max(a.x, b.x);
                const int gap = std::max(a.y, b.y) - std::min(a.y + a.height, b.y + b.height);
                if (shared < 0.5 * std::min(a.width, b.width) ||
                    gap > std::max(a.height, b.height) / 3) {
                    continue;
                }
                Blob& into = out[i];
                const Blob& from = out[j];
                const double total = into.area + from.area;
                into.centre = (into.centre * into.area + from.centre * from.area) / total;
                into.flow = (into.flow * into.area + from.flow * from.area) / total;
                into.area += from.area;
                into.box |= from.box;
                out.erase(out.begin() + static_cast<std::ptrdiff_t>(j));
                merged = true;
            }
        }
    }
    out.erase(std::remove_if(out.begin(), out.end(),
                             [&](const Blob& b) { return b.area < rules_.min_area; }),
              out.end());
    return out;
}

cv::Rect EventDetector::to_input(cv::Rect r) const {
    const double sx = double(input_.width) / working_.width;
    const double sy = double(input_.height) / working_.height;
    const cv::Rect out(
        static_cast<int>(std::lround(r.x * sx)), static_cast<int>(std::lround(r.y * sy)),
        static_cast<int>(std::lround(r.width * sx)), static_cast<int>(std::lround(r.height * sy)));
    return out & cv::Rect({}, input_);
}

bool EventDetector::near_border(cv::Rect b) const {
    const int m = std::max(1, static_cast<int>(std::lround(rules_.border * working_.width)));
    return b.x <= m || b.y <= m || b.x + b.width >= working_.width - m ||
           b.y + b.height >= working_.height - m;
}

EventDetector::Track EventDetector::new_track(const EventFrame& f, cv::Rect box, cv::Point2d centre,
                                              cv::Point2d velocity, const cv::Mat& colour) {
    Track t;
    t.id = next_track_++;
    t.first_frame = f.index;
    t.first_t = f.t;
    t.first_wall = f.wall;
    t.first_box = t.box = t.body = box;
    t.centre = centre;
    t.velocity = velocity;
    t.last_seen = f.index;
    t.last_t = f.t;
    t.last_colour = colour;
    t.history.emplace_back(f.index, box);
    return t;
}

void EventDetector::see(Track& t, cv::Rect box, cv::Point2d centre, cv::Point2d velocity,
                        std::int64_t index, double at, const cv::Mat& colour) {
    t.box = box;
    t.centre = centre;
    t.velocity = velocity;
    t.last_seen = index;
    t.last_t = at;
    t.last_colour = colour;
    t.hidden = false;
}

cv::Rect EventDetector::standing_box(const Track& t) {
    if (t.hidden) return t.body;
    return t.still_since >= 0 ? t.box | t.still_box : t.box;
}

std::size_t EventDetector::open_event(EventType type, const EventFrame& f, std::int64_t first_frame,
                                      double start_t, std::optional<double> wall,
                                      cv::Rect working_box, std::int64_t track, double score,
                                      const cv::Mat& colour) {
    Event e;
    e.source = source_;
    e.type = type;
    e.start_s = start_t;
    e.first_frame = first_frame;
    e.last_frame = f.index;
    e.wall_start = wall;
    e.bbox = to_input(working_box);
    e.track = track;
    e.score = std::clamp(score, 0.0, 1.0);
    // Deterministic for files (a replay gives the same ids): the frame of its
    // media time, which a replay from a seek keeps (the stream's own frame
    // numbers start again there); wall time for live sources.
    const std::string when = wall ? std::to_string(std::llround(*wall * 1000.0))
                                  : std::to_string(std::llround(start_t * fps_));
    e.id =
        source_ + "-" + to_string(type) + "-" + when + "-" + std::to_string(track < 0 ? 0 : track);
    EventUpdate u;
    u.phase = EventPhase::opened;
    u.event = e;
    const cv::Rect& shown = working_box;
    if (!colour.empty() && shown.area() > 0) {
        // The box with half its size around it.
        const cv::Rect around(shown.x - shown.width / 2, shown.y - shown.height / 2,
                              shown.width * 2, shown.height * 2);
        u.thumbnail = colour(around & cv::Rect({}, colour.size())).clone();
    }
    const std::size_t index = next_event_++;
    open_.emplace(index, std::move(e));
    out_.push_back(std::move(u));
    return index;
}

void EventDetector::refresh_event(std::size_t index, const EventFrame& f, cv::Rect working_box) {
    const auto it = open_.find(index);
    if (it == open_.end()) return;
    Event& e = it->second;
    e.last_frame = f.index;
    const cv::Rect now = to_input(working_box);
    // Told again only when its place has changed (not every frame it lasts).
    if (now.area() > 0 && iou(now, e.bbox) < kUpdateIou) {
        e.bbox = now;
        out_.push_back({EventPhase::updated, e, {}});
    }
}

void EventDetector::close_event(std::size_t index, const EventFrame& f) {
    const auto it = open_.find(index);
    if (it == open_.end()) return;
    Event& e = it->second;
    e.end_s = f.t;
    e.last_frame = f.index;
    e.wall_end = f.wall;
    out_.push_back({EventPhase::closed, std::move(e), {}});
    open_.erase(it);
}

std::vector<EventUpdate> EventDetector::update(const EventFrame& f) {
    out_.clear();
    if (!rules_.enabled) return {};
    ++frames_;
    if (!first_t_) first_t_ = f.t;
    if (stationary_since_.empty()) stationary_since_ = cv::Mat(working_, CV_32SC1, cv::Scalar(-1));
    for (int y = 0; y < working_.height && !f.stationary.empty(); ++y) {
        const auto* s = f.stationary.ptr<std::uint8_t>(y);
        auto* since = stationary_since_.ptr<std::int32_t>(y);
        for (int x = 0; x < working_.width; ++x) {
            if (!s[x]) {
                since[x] = -1;
            } else if (since[x] < 0) {
                since[x] = static_cast<std::int32_t>(f.index);
            }
        }
    }
    const std::vector<Blob> moving = blobs(f.moving, f.flow);
    // The camera moved (texture moving everywhere, or most of the view
    // changed): what is tracked for a while after is no one either, as the
    // background learns the new view.
    if (moving.size() > kClutterBlobs ||
        (!f.moving.empty() &&
         cv::countNonZero(f.moving) > kMaxBlobFraction * 0.6 * f.moving.total())) {
        clutter_until_ = f.index + std::llround(kClutterS * fps_);
    }
    const std::vector<Blob> still = blobs(f.stationary, {});
    track_things(f, still, moving);
    track_moving(f, moving, still);
    apply_rules(f);

    const auto second = std::llround(fps_);
    if (before_.empty() || f.index - before_.back().index >= second) {
        Before b{f.index, {}, {}};
        cv::resize(f.grey, b.grey, {}, 0.5, 0.5, cv::INTER_AREA);
        cv::resize(f.moving, b.moving, b.grey.size(), 0, 0, cv::INTER_NEAREST);
        before_.push_back(std::move(b));
        while (!before_.empty() &&
               f.index - before_.front().index > std::llround(kBeforeS * fps_)) {
            before_.pop_front();
        }
    }
    return std::move(out_);
}

void EventDetector::track_things(const EventFrame& f, const std::vector<Blob>& found,
                                 const std::vector<Blob>& moving) {
    std::vector<bool> taken(found.size(), false);
    for (auto& [id, thing] : things_) {
        double best = 0.3;
        std::optional<std::size_t> pick;
        for (std::size_t i = 0; i < found.size(); ++i) {
            const double o = overlap(thing.box, found[i].box);
            if (!taken[i] && o > best) {
                best = o;
                pick = i;
            }
        }
        if (pick) {
            taken[*pick] = true;
            thing.box = found[*pick].box;
            thing.last_seen = f.index;
        } else if (std::any_of(moving.begin(), moving.end(),
                               [&](const Blob& m) { return overlap(m.box, thing.box) > 0.3; })) {
            thing.last_seen = f.index;  // someone in front of it
        }
    }
    for (std::size_t i = 0; i < found.size(); ++i) {
        if (taken[i]) continue;
        Thing t;
        t.id = next_thing_++;
        t.box = found[i].box;
        t.first_frame = f.index;
        t.last_seen = f.index;
        things_.emplace(t.id, t);
    }
    const auto end_after = std::llround(kEndAfterS * fps_);
    for (auto it = things_.begin(); it != things_.end();) {
        Thing& thing = it->second;
        if (f.index - thing.last_seen > end_after) {
            // Taken away, or learnt into the background.
            if (thing.abandoned) close_event(*thing.abandoned, f);
            if (thing.event) close_event(*thing.event, f);
            it = things_.erase(it);
        } else {
            ++it;
        }
    }
}

// One walks out as another walks in at the same place on the border: their
// components merge, and the track of the one leaving would go on as the one
// coming. The edge of its box away from the border tells: it moves out (the
// one leaving) and turns back in (the one coming). Then the one leaving has
// left where the edge turned, and the one coming is a new track from there.
void EventDetector::swap_at_border(const EventFrame& f,
                                   const std::map<std::int64_t, std::size_t>& matched) {
    const auto span = std::llround(kSwapSpanS * fps_);
    const auto settle = std::llround(kSwapTurnS * fps_);
    const int m = std::max(1, static_cast<int>(std::lround(rules_.border * working_.width)));
    // A box's edge away from the border it touches, as a position that grows
    // outwards, with the border's position alike; none away from the borders.
    struct Edge {
        double at;
        double border;
        int side;
    };
    const auto inner_edge = [&](const cv::Rect& b) -> std::optional<Edge> {
        if (b.x + b.width >= working_.width - m)
            return Edge{double(b.x), double(working_.width), 0};
        if (b.x <= m) return Edge{-double(b.x + b.width), 0.0, 1};
        if (b.y + b.height >= working_.height - m) {
            return Edge{double(b.y), double(working_.height), 2};
        }
        if (b.y <= m) return Edge{-double(b.y + b.height), 0.0, 3};
        return std::nullopt;
    };
    struct Swap {
        std::int64_t id;
        std::int64_t came;  // when the one coming came in
        double came_t;
    };
    std::vector<Swap> swaps;
    for (const auto& [id, i] : matched) {
        (void)i;
        Track& t = tracks_.at(id);
        if (!t.confirmed || t.split || t.clutter || t.history.size() < 2) continue;
        const auto now = inner_edge(t.box);
        if (!now) continue;
        // The outermost edge of the last span on this border, and its frame.
        double peak = now->at;
        std::int64_t peak_at = f.index;
        std::optional<double> start;
        int size = 0;
        for (const auto& [index, box] : t.history) {
            const auto e = inner_edge(box);
            if (f.index - index > span || !e || e->side != now->side) continue;
            if (!start) start = e->at;
            if (e->at > peak) peak = e->at, peak_at = index;
            size = std::max(size, std::min(box.width, box.height));
        }
        const double d = std::max(kSwapMinPx, 0.25 * size);
        if (!start || f.index - peak_at < settle || peak - *start < d || peak - now->at < d) {
            continue;
        }
        // Steady both ways, as people walk (not a mask's edge jittering): each
        // step out before the turn and in after it, but for a pixel or two.
        int steps = 0;
        int steady = 0;
        std::optional<double> last;
        for (const auto& [index, box] : t.history) {
            const auto e = inner_edge(box);
            if (f.index - index > span || !e || e->side != now->side) continue;
            if (last) {
                ++steps;
                const double step = index <= peak_at ? e->at - *last : *last - e->at;
                if (step >= -kSwapJitterPx) ++steady;
            }
            last = e->at;
        }
        if (steps == 0 || steady < kSwapSteady * steps) continue;
        // The one coming came in from the border at its edge's speed since the
        // turn: it has been on its way a few frames (an edge that turns at the
        // border itself is a mask's, not someone's).
        const double speed = (peak - now->at) / static_cast<double>(f.index - peak_at);
        const std::int64_t came = std::max<std::int64_t>(
            peak_at - span, peak_at - std::llround((now->border - peak) / speed));
        if (peak_at - came < 2) continue;
        // And the one leaving walked there: tracked a span before the turn,
        // its centre gone out by as much.
        if (peak_at - t.first_frame < span) continue;
        const auto centre_out = [&](const cv::Rect& b) {
            const cv::Point2d c = centre_of(b);
            return now->side == 0 ? c.x : now->side == 1 ? -c.x : now->side == 2 ? c.y : -c.y;
        };
        std::optional<double> centre_then;
        double centre_at_turn = 0.0;
        for (const auto& [index, box] : t.history) {
            if (index < peak_at - span) continue;
            if (!centre_then) centre_then = centre_out(box);
            if (index <= peak_at) centre_at_turn = centre_out(box);
        }
        if (!centre_then || centre_at_turn - *centre_then < d) continue;
        // The one leaving left at the turn, seen as its largest box of the span before.
        const double peak_t = f.t - static_cast<double>(f.index - peak_at) / fps_;
        cv::Rect leaving;
        for (const auto& [index, box] : t.history) {
            if (index <= peak_at && peak_at - index <= span && box.area() > leaving.area()) {
                leaving = box;
            }
        }
        EventFrame at_turn = f;
        at_turn.index = peak_at;
        at_turn.t = peak_t;
        const double score = std::min(1.0, (peak_t - t.first_t) / 2.0);
        close_event(open_event(EventType::left_scene, at_turn, peak_at, peak_t, f.wall, leaving,
                               t.id, score, t.last_colour),
                    at_turn);
        if (t.stopped_event) close_event(*t.stopped_event, f);
        if (t.fell_event) close_event(*t.fell_event, f);
        spdlog::trace("{}: frame {}: track {} left at frame {} as another came in at {}", source_,
                      f.index, t.id, peak_at, came);
        swaps.push_back({id, came, f.t - static_cast<double>(f.index - came) / fps_});
    }
    for (const Swap& sw : swaps) {
        // The one coming: a track of its own from when it came in.
        const Track old = tracks_.at(sw.id);
        tracks_.erase(sw.id);
        // (Its motion is not the leaver's: unknown until it is matched again.)
        Track n = new_track(f, old.box, old.centre, {}, old.last_colour);
        n.first_frame = sw.came;
        n.first_t = sw.came_t;
        n.came_in = true;
        spdlog::trace("{}: frame {}: track {} comes in for {}", source_, f.index, n.id, sw.id);
        tracks_.emplace(n.id, std::move(n));
    }
}

void EventDetector::track_moving(const EventFrame& f, const std::vector<Blob>& found,
                                 const std::vector<Blob>& still_things) {
    // Candidate pairs: a track's box moved on by its velocity against each component.
    std::vector<std::tuple<double, std::int64_t, std::size_t>> pairs;
    for (const auto& [id, track] : tracks_) {
        const double gap = static_cast<double>(f.index - track.last_seen);
        const cv::Rect predicted =
            track.hidden ? track.box : shifted(track.box, track.velocity * gap);
        for (std::size_t i = 0; i < found.size(); ++i) {
            const double o = overlap(predicted, found[i].box);
            if (o > 0.2) pairs.emplace_back(o + (track.hidden ? 0.0 : 0.01), id, i);
        }
    }
    std::sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) { return a > b; });
    std::vector<bool> taken(found.size(), false);
    std::map<std::int64_t, std::size_t> matched;
    for (const auto& [score, id, i] : pairs) {
        if (taken[i] || matched.count(id)) continue;
        taken[i] = true;
        matched[id] = i;
    }
    const auto history = std::llround(kHistoryS * fps_);
    // Many components at once: texture moving everywhere (the camera moved),
    // no objects; what is tracked then is no one.
    const bool clutter = found.size() > kClutterBlobs || f.index < clutter_until_;
    for (const auto& [id, i] : matched) {
        Track& t = tracks_.at(id);
        const Blob& b = found[i];
        const double gap = std::max<double>(1.0, static_cast<double>(f.index - t.last_seen));
        see(t, b.box, b.centre, f.flow.empty() ? (b.centre - t.centre) / gap : b.flow, f.index, f.t,
            f.colour);
        t.moved |= cv::norm(t.centre - centre_of(t.first_box)) > std::max(10.0, t.box.height / 2.0);
        t.clutter |= clutter;
        t.split |= clutter;
        t.history.emplace_back(f.index, b.box);
        while (!t.history.empty() && f.index - t.history.front().first > history) {
            t.history.pop_front();
        }
        t.body = t.box;
        for (const auto& [index, box] : t.history) {
            if (f.index - index <= std::llround(fps_) && box.area() > t.body.area()) t.body = box;
        }
    }
    for (std::size_t i = 0; i < found.size(); ++i) {
        if (taken[i]) continue;
        const Blob& b = found[i];
        Track t = new_track(f, b.box, b.centre, b.flow, f.colour);
        // Split off a track this frame matched: its box grown by a quarter touches it.
        t.split = t.clutter = clutter;
        // At the border a new component is someone coming or going, never a part of another.
        for (const auto& [id, j] :
             near_border(b.box) ? std::map<std::int64_t, std::size_t>{} : matched) {
            const cv::Rect p = found[j].box | tracks_.at(id).body;
            const cv::Rect grown(p.x - p.width / 4, p.y - p.height / 4, p.width * 3 / 2,
                                 p.height * 3 / 2);
            if ((grown & b.box).area() > 0) {
                t.split = true;
                t.parent = id;
            }
        }
        // Since this detector's first frame: a camera's clock (Unix or uptime
        // seconds) does not start at 0, and a camera that reconnects starts a
        // new detector with people in view.
        t.at_start = f.t - *first_t_ < kStartSpan * stationary_after_s_ && !near_border(b.box);
        // Born over a stationary thing or a hidden track: a part of what is
        // there already (a standing person's arm, a bag picked up).
        for (const Blob& s : still_things) {
            if (overlap(s.box, b.box) > 0.3) t.split = true;
        }
        for (const auto& [id, other] : tracks_) {
            if (other.hidden && overlap(other.body, b.box) > 0.3) {
                t.split = true;
                t.parent = id;
            }
        }
        spdlog::trace("{}: frame {}: track {} born at {},{} {}x{}{}{}", source_, f.index, t.id,
                      t.box.x, t.box.y, t.box.width, t.box.height, t.split ? " (split)" : "",
                      t.at_start ? " (at start)" : "");
        tracks_.emplace(t.id, std::move(t));
    }

    swap_at_border(f, matched);

    // A part that walks off person-sized is the person: when it split off a
    // track hidden under a stationary component (the rest of the body had
    // turned stationary), it continues that track; otherwise it is one of its own.
    for (auto it = tracks_.begin(); it != tracks_.end();) {
        Track& c = it->second;
        if (!c.split || c.clutter || !c.moved || c.body.height < working_.height / 4) {
            ++it;
            continue;
        }
        auto parent = tracks_.find(c.parent);
        if (parent != tracks_.end() && parent->second.hidden) {
            Track& p = parent->second;
            see(p, c.box, c.centre, c.velocity, c.last_seen, c.last_t, c.last_colour);
            p.body = c.body;
            p.history.insert(p.history.end(), c.history.begin(), c.history.end());
            spdlog::trace("{}: frame {}: track {} continues as {}", source_, f.index, c.id, p.id);
            it = tracks_.erase(it);
            continue;
        }
        c.split = false;
        ++it;
    }

    const auto end_after = std::llround(kEndAfterS * fps_);
    const auto occluded_for = std::llround(kOccludedS * fps_);
    for (auto it = tracks_.begin(); it != tracks_.end();) {
        Track& t = it->second;
        if (matched.count(t.id) || t.last_seen == f.index) {
            ++it;
            continue;
        }
        // Under a stationary component: the body of the last second (its
        // moving parts may have shrunk to fragments as the rest turned stationary).
        cv::Rect body = t.box;
        for (const auto& [index, box] : t.history) {
            if (f.index - index <= std::llround(fps_) && box.area() > body.area()) body = box;
        }
        const bool under_thing =
            std::any_of(still_things.begin(), still_things.end(),
                        [&](const Blob& s) { return overlap(body, s.box) > 0.2; });
        const cv::Rect predicted =
            shifted(t.box, t.velocity * static_cast<double>(f.index - t.last_seen));
        const bool under_track = std::any_of(matched.begin(), matched.end(), [&](const auto& m) {
            return overlap(predicted, found[m.second].box) > 0.3;
        });
        const auto unseen = f.index - t.last_seen;
        if (under_thing || (under_track && unseen <= occluded_for)) {
            if (!t.hidden) t.body = body;
            t.hidden = true;
            t.history.emplace_back(f.index, t.box);
            while (!t.history.empty() && f.index - t.history.front().first > history) {
                t.history.pop_front();
            }
            ++it;
            continue;
        }
        // Lost in the middle of the view, it may be found again nearby.
        if (unseen <= (near_border(t.box) ? end_after : 4 * end_after)) {
            ++it;
            continue;
        }
        // Left: it ended at the border (one lost in the middle of the view is
        // a tracking failure, not a person who left).
        if (t.confirmed && !t.split && near_border(t.box)) {
            const double score = std::min(1.0, (t.last_t - t.first_t) / 2.0);
            EventFrame at_end = f;
            at_end.index = t.last_seen;
            at_end.t = t.last_t;
            // Its box of the last second: the whole of it on its way out, not the
            // sliver that was last seen.
            const std::size_t e = open_event(EventType::left_scene, at_end, t.last_seen, t.last_t,
                                             f.wall, t.body, t.id, score, t.last_colour);
            close_event(e, at_end);
        }
        spdlog::trace("{}: frame {}: track {} ended at {},{} {}x{} (last seen {}{})", source_,
                      f.index, t.id, t.box.x, t.box.y, t.box.width, t.box.height, t.last_seen,
                      near_border(t.box) ? ", at the border" : "");
        if (t.stopped_event) close_event(*t.stopped_event, f);
        if (t.fell_event) close_event(*t.fell_event, f);
        it = tracks_.erase(it);
    }
}

void EventDetector::judge_thing(const EventFrame& f, Thing& thing) {
    thing.judged = true;
    for (const auto& [id, other] : things_) {
        if (other.id != thing.id && other.event && open_.count(*other.event) &&
            overlap(other.box, thing.box) > 0.5) {
            return;  // the same thing, already told
        }
    }
    // A person who stood still long enough to turn stationary is no thing.
    for (const auto& [id, t] : tracks_) {
        if (!t.split && (t.hidden || t.still_since >= 0) &&
            overlap(standing_box(t), thing.box) > 0.5) {
            thing.person = true;
            return;
        }
    }
    const auto stationary_frames = std::llround(stationary_after_s_ * fps_);
    // The place changed stationary_after_s before its pixels turned stationary (their median).
    std::vector<std::int32_t> since;
    const cv::Rect inside = thing.box & cv::Rect({}, working_);
    for (int y = inside.y; y < inside.y + inside.height; ++y) {
        const auto* row = stationary_since_.ptr<std::int32_t>(y);
        for (int x = inside.x; x < inside.x + inside.width; ++x) {
            if (row[x] >= 0) since.push_back(row[x]);
        }
    }
    std::int64_t turned = thing.first_frame;
    if (!since.empty()) {
        std::nth_element(since.begin(), since.begin() + since.size() / 2, since.end());
        turned = since[since.size() / 2];
    }
    const std::int64_t changed = turned - stationary_frames;
    // The newest view from before the change in which nothing moved over the place.
    const cv::Rect half(thing.box.x / 2, thing.box.y / 2, std::max(1, thing.box.width / 2),
                        std::max(1, thing.box.height / 2));
    const Before* view = nullptr;
    for (auto it = before_.rbegin(); it != before_.rend(); ++it) {
        if (it->index >= changed - std::llround(fps_)) continue;
        const cv::Rect r = half & cv::Rect({}, it->moving.size());
        if (r.area() > 0 && cv::countNonZero(it->moving(r)) * 10 < r.area()) {
            view = &*it;
            break;
        }
    }
    if (!view) return;  // no view of the place from before: nothing to tell
    cv::Mat now_grey;
    cv::resize(f.grey, now_grey, view->grey.size(), 0, 0, cv::INTER_AREA);
    cv::Mat shape;
    cv::resize(f.stationary, shape, view->grey.size(), 0, 0, cv::INTER_NEAREST);
    const cv::Rect roi = cv::Rect(half.x - 4, half.y - 4, half.width + 8, half.height + 8) &
                         cv::Rect({}, shape.size());
    cv::Mat blob = shape(roi) > 0;
    const cv::Mat band = outline_band(blob, 2);
    if (cv::countNonZero(band) == 0) return;
    const double now = edge_energy(now_grey(roi), band);
    const double before = edge_energy(view->grey(roi), band);
    const double contrast = std::abs(now - before) / std::max(1.0, now + before);
    if (contrast < 0.05) return;
    const double start_t = std::max(0.0, f.t - (f.index - changed) / fps_);
    const std::int64_t start = std::max<std::int64_t>(0, changed);
    // The track that covered the place when it changed.
    std::int64_t owner = -1;
    double best = 0.2;
    for (const auto& [id, t] : tracks_) {
        if (t.split) continue;
        for (const auto& [index, box] : t.history) {
            if (std::abs(index - changed) > std::llround(fps_)) continue;
            const double o = overlap(box, thing.box);
            if (o > best) {
                best = o;
                owner = id;
            }
        }
    }
    if (now > before) {
        thing.owner = owner;
        // Left behind when its owner moved away from it: the owner's last box over it.
        std::int64_t left_at = start;
        if (auto o = tracks_.find(owner); o != tracks_.end()) {
            for (const auto& [index, box] : o->second.history) {
                if (index >= start && overlap(box, thing.box) > 0.2) left_at = index;
            }
        }
        const double left_t = std::max(0.0, f.t - (f.index - left_at) / fps_);
        thing.event = open_event(EventType::left_behind, f, left_at, left_t, f.wall, thing.box,
                                 owner, std::min(1.0, 2.0 * contrast), f.colour);
        // Unattended from when its owner moved away (from the owner's boxes).
        const double radius = rules_.attended_radius * working_.width;
        thing.unattended_since = f.index;
        thing.unattended_since_t = f.t;
        if (auto o = tracks_.find(owner); o != tracks_.end()) {
            for (const auto& [index, box] : o->second.history) {
                if (index < start) continue;
                if (cv::norm(centre_of(box) - centre_of(thing.box)) > radius) {
                    thing.unattended_since = index;
                    thing.unattended_since_t = f.t - (f.index - index) / fps_;
                    break;
                }
            }
        }
    } else {
        thing.event = open_event(EventType::removed, f, start, start_t, f.wall, thing.box, owner,
                                 std::min(1.0, 2.0 * contrast), f.colour);
    }
}

void EventDetector::apply_rules(const EventFrame& f) {
    const auto min_track = std::llround(rules_.min_track_s * fps_);
    const auto window = std::max<std::int64_t>(1, std::llround(kStillWindowS * fps_));
    const auto stopped_frames = std::llround(rules_.stopped_after_s * fps_);
    const auto fell_frames = std::llround(rules_.fell_within_s * fps_);
    const auto low_frames = std::llround(kLowForS * fps_);
    int people = 0;
    for (auto& [id, t] : tracks_) {
        if (!t.confirmed && f.index - t.first_frame >= min_track) {
            t.confirmed = true;
            // Born at the border, it entered if it came inward (not someone
            // found again on their way out).
            const cv::Point2d mid(working_.width / 2.0, working_.height / 2.0);
            const bool inward = t.came_in || !near_border(t.first_box) ||
                                cv::norm(t.centre - mid) < cv::norm(centre_of(t.first_box) - mid);
            if (!t.split && !t.at_start && inward) {
                const double score = std::min(1.0, double(t.box.area()) / (4.0 * rules_.min_area));
                // A moment, not a state: closed as it opens.
                // The thumbnail shows it as it is now, in view.
                // Its box as it is now, in view (the first one is a sliver at the border).
                close_event(open_event(EventType::entered, f, t.first_frame, t.first_t,
                                       t.first_wall, t.box, t.id, score, f.colour),
                            f);
            }
        }
        if (!t.confirmed || t.split) continue;
        ++people;

        // Still: the centre has stayed put for the window (hidden under a stationary component
        // too).
        bool still = t.hidden;
        if (!t.hidden && t.history.size() > 1) {
            const auto& [then, box] = t.history.front();
            auto past = std::find_if(t.history.begin(), t.history.end(),
                                     [&](const auto& h) { return h.first >= f.index - window; });
            if (f.index - then >= window && past != t.history.end()) {
                const double tol = std::max(3.0, t.box.height / 10.0);
                // Or shrunk in place: what is left of a body turning stationary.
                const int m = static_cast<int>(tol);
                const cv::Rect& was = past->second;
                const cv::Rect around(was.x - m, was.y - m, was.width + 2 * m, was.height + 2 * m);
                still = cv::norm(centre_of(was) - centre_of(t.box)) < tol ||
                        (t.box.area() < was.area() && (t.box & around) == t.box);
            }
            (void)box;
        }
        if (still && t.still_since < 0) {
            // Still for the window, give or take: half of it back.
            t.still_since = f.index - window / 2;
            t.still_box = t.box;
            t.still_since_t = f.t - double(window / 2) / fps_;
        } else if (!still && t.still_since >= 0) {
            t.still_since = -1;
            if (t.stopped_event) close_event(*t.stopped_event, f);
            t.stopped_event.reset();
        }
        // Someone, not a fragment of someone: its body an eighth of the view high.
        if (t.still_since >= 0 && t.moved && !t.stopped_event && !t.fell_event &&
            f.index - t.still_since >= stopped_frames && 8 * t.body.height >= working_.height) {
            t.stopped_event =
                open_event(EventType::stopped, f, std::max<std::int64_t>(0, t.still_since),
                           std::max(0.0, t.still_since_t), f.wall, t.box, t.id, 1.0, f.colour);
        } else if (t.stopped_event && !t.hidden && 2 * t.box.area() >= t.still_box.area()) {
            // (Not what is left of a body turning stationary.)
            refresh_event(*t.stopped_event, f, t.box);
        }

        // Fell: upright within fell_within_s, now low, and low for a second.
        if (!t.hidden && t.body.height >= working_.height / 4) {
            double upright = 0.0;
            cv::Rect upright_box;
            std::int64_t upright_at = -1;
            for (const auto& [index, box] : t.history) {
                if (f.index - index <= fell_frames) upright = std::max(upright, aspect(box));
            }
            // The fall began at the last frame still near upright.
            for (const auto& [index, box] : t.history) {
                if (f.index - index <= fell_frames && aspect(box) >= 0.8 * upright) {
                    upright_box = box;
                    upright_at = index;
                }
            }
            // Low and wide: lying, not a body whose upper part turned stationary
            // (nor a fragment of one: lying, a body spans half its height or more).
            const bool low = upright >= 1.2 && aspect(t.box) <= rules_.fell_ratio * upright &&
                             t.box.height <= 0.75 * upright_box.height &&
                             t.box.width >= 1.5 * upright_box.width &&
                             t.box.width >= 0.5 * upright_box.height;
            if (low && t.low_since < 0) {
                t.low_since = f.index;
                t.fall_start = upright_at;
                t.fall_start_t = f.t - (f.index - upright_at) / fps_;
            }
            if (!low && aspect(t.box) >= 1.0) {
                t.low_since = -1;
                if (t.fell_event) close_event(*t.fell_event, f);
                t.fell_event.reset();
            }
        }
        if (t.low_since >= 0 && !t.fell_event && f.index - t.low_since >= low_frames) {
            if (t.stopped_event) {
                close_event(*t.stopped_event, f);
                t.stopped_event.reset();
            }
            // Its box lying, where it is now.
            t.fell_event = open_event(EventType::fell, f, t.fall_start, t.fall_start_t, f.wall,
                                      t.box, t.id, 1.0, f.colour);
        } else if (t.fell_event && !t.hidden && t.low_since >= 0) {  // lying, not getting up
            refresh_event(*t.fell_event, f, t.box);
        }
    }

    const auto settle = std::llround(kThingSettleS * fps_);
    const auto abandoned_frames = std::llround(rules_.abandoned_after_s * fps_);
    const double radius = rules_.attended_radius * working_.width;
    int things = 0;
    for (auto& [id, thing] : things_) {
        if (thing.person) {
            // The person walked off: what stays is judged anew (a box they put down).
            const bool covered = std::any_of(tracks_.begin(), tracks_.end(), [&](const auto& kv) {
                const Track& t = kv.second;
                return !t.split && (t.hidden || t.still_since >= 0) &&
                       overlap(standing_box(t), thing.box) > 0.3;
            });
            thing.person_gone = covered ? 0 : thing.person_gone + 1;
            if (thing.person_gone > 5 * settle) {
                thing.person = false;
                thing.judged = false;
                thing.first_frame = f.index;
            }
        }
        if (!thing.judged && f.index - thing.first_frame >= settle) judge_thing(f, thing);
        if (!thing.person && thing.judged) ++things;
        if (!thing.event) continue;
        const auto told = open_.find(*thing.event);
        if (told == open_.end() || told->second.type != EventType::left_behind) continue;
        // Its box moves only in a clear view (one passing in front changes its component).
        const bool in_front = std::any_of(tracks_.begin(), tracks_.end(), [&](const auto& kv) {
            return (kv.second.box & thing.box).area() > 0;
        });
        if (!in_front) {
            refresh_event(*thing.event, f, thing.box);
            if (thing.abandoned) refresh_event(*thing.abandoned, f, thing.box);
        }
        // Attended: someone standing still near it (not passers-by, not itself).
        const bool attended = std::any_of(tracks_.begin(), tracks_.end(), [&](const auto& kv) {
            const Track& t = kv.second;
            return t.confirmed && !t.split && t.still_since >= 0 &&
                   overlap(t.box, thing.box) < 0.5 &&
                   cv::norm(centre_of(t.box) - centre_of(thing.box)) <= radius;
        });
        if (attended) {
            thing.unattended_since = -1;
            if (thing.abandoned) close_event(*thing.abandoned, f);
            thing.abandoned.reset();
        } else if (thing.unattended_since < 0) {
            thing.unattended_since = f.index;
            thing.unattended_since_t = f.t;
        }
        if (thing.unattended_since >= 0 && !thing.abandoned &&
            f.index - thing.unattended_since >= abandoned_frames) {
            const double start_t = thing.unattended_since_t + rules_.abandoned_after_s;
            thing.abandoned =
                open_event(EventType::abandoned, f, thing.unattended_since + abandoned_frames,
                           start_t, f.wall, thing.box, thing.owner, 1.0, f.colour);
        }
    }

    if (people > 0) {
        had_tracks_ = true;
        empty_since_ = -1;
        if (empty_event_) close_event(*empty_event_, f);
        empty_event_.reset();
    } else if (had_tracks_) {
        if (empty_since_ < 0) {
            empty_since_ = f.index;
            empty_since_t_ = f.t;
            empty_since_wall_ = f.wall;
        }
        if (!empty_event_ && f.index - empty_since_ >= std::llround(rules_.empty_after_s * fps_)) {
            empty_event_ = open_event(EventType::scene_empty, f, empty_since_, empty_since_t_,
                                      empty_since_wall_, cv::Rect({}, working_), -1, 1.0, {});
        }
    }
    counts_ = {people, things};
}

}  // namespace vvr::pipeline
