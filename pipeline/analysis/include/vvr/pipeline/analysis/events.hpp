#pragma once

// Events from the moving and stationary fields (background_model.hpp): the
// tubes of the space-time volume as tracks, and the rules an operator reads
// from their shapes (README "Events" gives them in words).
//
// Tracks. Each frame, the moving field's connected components (at least
// min_area pixels, at most half the frame) are matched to the tracks by the
// overlap of their boxes with each track's box moved on by the flow inside
// it; a component no track takes that touches a matched track's box split off
// from it (a bag set down, a group parting); others start tracks. A track no
// component takes is hidden while a stationary component covers it (a
// person who stood still long enough to turn stationary) or while another
// track's component covers it (two people crossing), and ends after 0.5 s
// unseen otherwise. Stationary components are tracked by overlap alike.
//
// Rules (times from the fields' frames; config /events):
//   entered      a track lasts min_track_s, was not split off and did not stand in
//                view from the start (born in the first 2 · stationary_after_s away
//                from the border);
//   left_scene   a track ends at the border (one lost in the middle is a tracking
//                failure, not a person leaving);
//   stopped      a track an eighth of the view high whose centre stays within
//                max(3 px, height / 10), or which shrinks in place, for
//                stopped_after_s (not while it lies after a fall);
//   fell         a track at least a tenth of the frame high whose height/width falls
//                to under fell_ratio of its upright value within fell_within_s and
//                that then stays low for 1 s; closes when it is upright again;
//   left_behind  a stationary component appears that has edges along its outline
//                the view from before lacked, and a track covered it and moved
//                away; it starts when that track last covered it;
//   removed      a stationary component along whose outline the view from before
//                had the edges: what stood there is gone;
//   abandoned    a left_behind thing with no still track within attended_radius
//                (its owner gone) for abandoned_after_s; passers-by do not attend it;
//   scene_empty  no track for empty_after_s after there were some.
// Events close when their condition ends (the track moves again, the thing is
// taken, someone enters). An open stopped, fell, left_behind or abandoned
// event is updated when its box has moved (IoU under 0.5 with the box last
// told: a stopped person shifting, the fallen one's box once lying); entered
// and left_scene are moments, opened and closed at once.
//
// Inputs: per frame in order, the fields at the working size, the frame
// (for thumbnails and the view from before). Outputs: event updates, the
// track counts. Thread: one caller.

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/config/settings.hpp"
#include "vvr/pipeline/analysis/event.hpp"

namespace vvr::pipeline {

struct EventFrame {
    std::int64_t index = 0;      // frame number as in summary.json
    double t = 0.0;              // media seconds
    std::optional<double> wall;  // Unix seconds, live sources
    cv::Mat colour;              // BGR, working size
    cv::Mat grey;                // working size
    cv::Mat moving;              // CV_8UC1, working size
    cv::Mat stationary;
    cv::Mat flow;  // CV_32FC2 or empty
};

class EventDetector {
  public:
    // working: the fields' size; input: the source's frame size (boxes and
    // thumbnails are given in it); fps turns the rules' seconds into frames.
    EventDetector(const config::EventRuleSettings& rules, double stationary_after_s,
                  cv::Size working, cv::Size input, double fps, std::string source);

    std::vector<EventUpdate> update(const EventFrame& frame);
    TrackCounts counts() const { return counts_; }

  private:
    struct Blob {
        cv::Rect box;
        int area = 0;
        cv::Point2d centre;
        cv::Point2d flow;  // mean flow inside, px per frame
    };
    struct Track {
        std::int64_t id = 0;
        std::int64_t first_frame = 0;
        double first_t = 0.0;
        std::optional<double> first_wall;
        cv::Rect first_box;
        cv::Rect box;
        cv::Rect body;  // the largest box of the last second: its whole body when parts turn still
        cv::Point2d centre;
        cv::Point2d velocity;
        std::int64_t last_seen = 0;
        double last_t = 0.0;
        cv::Mat last_colour;
        bool split = false;        // split off another track (or clutter)
        std::int64_t parent = -1;  // the track it split off
        bool clutter = false;      // seen among texture moving everywhere: no one
        bool at_start = false;     // in view from the stream's start
        bool came_in = false;      // came in at the border as another left there
        bool confirmed = false;
        bool moved = false;   // has gone half its height from where it was born
        bool hidden = false;  // under a stationary component or another track
        std::int64_t still_since = -1;
        cv::Rect still_box;  // its box when it came to a stop
        double still_since_t = 0.0;
        std::deque<std::pair<std::int64_t, cv::Rect>> history;  // boxes, newest last
        std::optional<std::size_t> stopped_event;
        std::optional<std::size_t> fell_event;
        std::int64_t low_since = -1;
        std::int64_t fall_start = -1;
        double fall_start_t = 0.0;
    };
    struct Thing {  // a stationary component
        std::int64_t id = 0;
        cv::Rect box;
        std::int64_t first_frame = 0;
        std::int64_t last_seen = 0;
        bool judged = false;
        bool person = false;                   // a track that stood still
        std::int64_t person_gone = 0;          // frames since no still track covered it
        std::optional<std::size_t> event;      // left_behind or removed
        std::optional<std::size_t> abandoned;  // its abandoned event
        std::int64_t owner = -1;
        std::int64_t unattended_since = -1;
        double unattended_since_t = 0.0;
    };
    struct Before {  // a past view, for the edge test
        std::int64_t index;
        cv::Mat grey;
        cv::Mat moving;
    };

    std::vector<Blob> blobs(const cv::Mat& mask, const cv::Mat& flow) const;
    void track_moving(const EventFrame& f, const std::vector<Blob>& found,
                      const std::vector<Blob>& still_things);
    void swap_at_border(const EventFrame& f, const std::map<std::int64_t, std::size_t>& matched);
    void track_things(const EventFrame& f, const std::vector<Blob>& found,
                      const std::vector<Blob>& moving);
    void apply_rules(const EventFrame& f);
    void judge_thing(const EventFrame& f, Thing& thing);
    // A track seen (again) at `box` in frame `index`, at media time `at`.
    static void see(Track& t, cv::Rect box, cv::Point2d centre, cv::Point2d velocity,
                    std::int64_t index, double at, const cv::Mat& colour);
    // A track seen first in frame f at `box`.
    Track new_track(const EventFrame& f, cv::Rect box, cv::Point2d centre, cv::Point2d velocity,
                    const cv::Mat& colour);
    // Where a track that stands (or is hidden) is: with what of it has turned stationary.
    static cv::Rect standing_box(const Track& t);
    std::size_t open_event(EventType type, const EventFrame& f, std::int64_t first_frame,
                           double start_t, std::optional<double> wall, cv::Rect working_box,
                           std::int64_t track, double score, const cv::Mat& colour);
    // An open event's last frame moves on; its box, when it has moved, is told as an update.
    void refresh_event(std::size_t index, const EventFrame& f, cv::Rect working_box);
    void close_event(std::size_t index, const EventFrame& f);
    cv::Rect to_input(cv::Rect working_box) const;
    bool near_border(cv::Rect box) const;

    config::EventRuleSettings rules_;
    double stationary_after_s_;
    cv::Size working_;
    cv::Size input_;
    double fps_;
    std::string source_;
    std::int64_t next_track_ = 1;
    std::int64_t next_thing_ = 1;
    std::map<std::int64_t, Track> tracks_;
    std::map<std::int64_t, Thing> things_;
    std::map<std::size_t, Event> open_;  // the open events, by number
    std::size_t next_event_ = 0;
    std::vector<EventUpdate> out_;
    std::deque<Before> before_;  // one view a second, the last minute
    cv::Mat stationary_since_;   // CV_32SC1: first frame of each pixel's stationary run, or -1
    std::int64_t frames_ = 0;
    std::int64_t clutter_until_ = -1;  // the camera moved: tracks born before this are no one
    bool had_tracks_ = false;
    std::int64_t empty_since_ = -1;
    double empty_since_t_ = 0.0;
    std::optional<double> empty_since_wall_;
    std::optional<double> first_t_;  // the first frame's time
    std::optional<std::size_t> empty_event_;
    TrackCounts counts_;
};

}  // namespace vvr::pipeline
