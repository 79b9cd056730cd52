#include "vvr/pipeline/analysis/background_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/analysis/gaussian_mixture.hpp"

namespace vvr::pipeline {
namespace {

constexpr double kContrastSigma = 3.0;  // boundary_contrast's local means, px

// MOG2 takes a new value into its background once the old mode's weight
// (1 − α)^n falls below backgroundRatio (0.9): n ≈ −ln 0.9 / α. KNN updates
// its short-term samples every ln 0.7 / ln(1 − α) frames and needs two of
// them to agree: n ≈ −2 ln 0.7 / α. Both give α for an absorption in `frames`.
double alpha_for(config::BackgroundKind kind, double frames) {
    const double k = kind == config::BackgroundKind::knn ? -2.0 * std::log(0.7) : -std::log(0.9);
    return std::min(1.0, k / std::max(1.0, frames));
}

cv::Ptr<cv::BackgroundSubtractor> make_subtractor(const config::ObjectFieldSettings& s) {
    const bool shadows = s.shadows != config::ShadowMode::off;
    if (s.model == config::BackgroundKind::knn) {
        return cv::createBackgroundSubtractorKNN(500, 400.0, shadows);
    }
    // MOG2's model with three modes (enough for flicker and sway): ours eight
    // pixels at a time where the CPU has the vectors, OpenCV's otherwise.
    if (s.model == config::BackgroundKind::opencv_mog2 || !GaussianMixture::vectorised()) {
        auto mog2 = cv::createBackgroundSubtractorMOG2(500, 16.0, shadows);
        mog2->setNMixtures(GaussianMixture::kModes);
        return mog2;
    }
    MixtureParams params;
    params.detect_shadows = shadows;
    return cv::makePtr<GaussianMixture>(params);
}

double median(std::vector<float>& v) {
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
}

// Least squares I = a·B + b over the samples whose residual to (a0, b0) is
// under `tolerance`; keeps (a0, b0) when too few agree or B hardly varies.
LightingFit refit(const std::vector<float>& bs, const std::vector<float>& is, double a0, double b0,
                  double tolerance) {
    double n = 0, sb = 0, si = 0, sbb = 0, sbi = 0;
    for (std::size_t k = 0; k < bs.size(); ++k) {
        if (std::abs(is[k] - (a0 * bs[k] + b0)) >= tolerance) continue;
        n += 1;
        sb += bs[k];
        si += is[k];
        sbb += static_cast<double>(bs[k]) * bs[k];
        sbi += static_cast<double>(bs[k]) * is[k];
    }
    LightingFit fit{a0, b0, static_cast<int>(n)};
    if (n < 50) return fit;
    const double var = sbb - sb * sb / n;
    if (var < n * 25.0) {  // B nearly flat (σ < 5 levels): an offset only
        fit.gain = 1.0;
        fit.offset = (si - sb) / n;
        return fit;
    }
    fit.gain = std::clamp((sbi - sb * si / n) / var, 0.5, 2.0);
    fit.offset = (si - fit.gain * sb) / n;
    return fit;
}

}  // namespace

double edge_energy(const cv::Mat& grey, const cv::Mat& mask) {
    cv::Mat gx;
    cv::Mat gy;
    cv::Sobel(grey, gx, CV_32F, 1, 0);
    cv::Sobel(grey, gy, CV_32F, 0, 1);
    cv::Mat magnitude;
    cv::magnitude(gx, gy, magnitude);
    return cv::mean(magnitude, mask)[0];
}

double boundary_contrast(const cv::Mat& grey, const cv::Mat& blob, const cv::Mat& band) {
    cv::Mat inside;
    blob.convertTo(inside, CV_32F, 1.0 / 255.0);
    const cv::Mat outside = 1.0f - inside;
    cv::Mat image;
    grey.convertTo(image, CV_32F);
    // Each side's local mean (normalised convolution): across the outline of
    // a thing the two sides differ; across a place that looks like its
    // surroundings (texture on both sides) they do not.
    const auto local_mean = [&](const cv::Mat& weight) {
        cv::Mat num;
        cv::Mat den;
        cv::GaussianBlur(image.mul(weight), num, {0, 0}, kContrastSigma);
        cv::GaussianBlur(weight, den, {0, 0}, kContrastSigma);
        return cv::Mat(num / cv::max(den, 1e-3f));
    };
    cv::Mat diff;
    cv::absdiff(local_mean(inside), local_mean(outside), diff);
    return cv::mean(diff, band)[0];
}

cv::Mat outline_band(const cv::Mat& blob, int px) {
    cv::Mat band;
    cv::Mat inner;
    cv::dilate(blob, band, cv::Mat(), {-1, -1}, px);
    cv::erode(blob, inner, cv::Mat(), {-1, -1}, px);
    return band & ~inner;
}

LightingFit fit_lighting(const cv::Mat& grey, const cv::Mat& background, const cv::Mat& exclude,
                         int step) {
    VVR_CHECK(grey.type() == CV_8UC1 && background.type() == CV_32FC1 &&
              grey.size() == background.size() &&
              (exclude.empty() || exclude.size() == grey.size()));
    std::vector<float> bs;
    std::vector<float> is;
    std::vector<float> diff;
    for (int y = step / 2; y < grey.rows; y += step) {
        const auto* g = grey.ptr<std::uint8_t>(y);
        const auto* b = background.ptr<float>(y);
        const auto* e = exclude.empty() ? nullptr : exclude.ptr<std::uint8_t>(y);
        for (int x = step / 2; x < grey.cols; x += step) {
            if (e && e[x]) continue;
            bs.push_back(b[x]);
            is.push_back(g[x]);
            diff.push_back(static_cast<float>(g[x]) - b[x]);
        }
    }
    if (diff.size() < 50) return {};
    // The offset first (most of a frame is background, so the median is its
    // change), then the gain from the pixels that agree, refined once.
    LightingFit fit = refit(bs, is, 1.0, median(diff), 20.0);
    fit = refit(bs, is, fit.gain, fit.offset, 12.0);
    return fit;
}

cv::Mat overlay_masks(const cv::Mat& bgr, const cv::Mat& moving, const cv::Mat& stationary) {
    VVR_CHECK(bgr.type() == CV_8UC3);
    cv::Mat out = bgr.clone();
    // The objects transfer function's colours (render/transfer_function.cpp), BGR.
    const std::pair<const cv::Mat*, cv::Scalar> layers[] = {{&moving, {38, 140, 255}},
                                                            {&stationary, {255, 140, 51}}};
    for (const auto& [mask, colour] : layers) {
        if (mask->empty()) continue;
        cv::Mat m;
        cv::resize(*mask, m, bgr.size(), 0, 0, cv::INTER_NEAREST);
        cv::threshold(m, m, 0, 255, cv::THRESH_BINARY);
        cv::Mat tint(bgr.size(), CV_8UC3, colour);
        cv::Mat blended;
        cv::addWeighted(out, 0.5, tint, 0.5, 0.0, blended);
        blended.copyTo(out, m);
        std::vector<std::vector<cv::Point>> contours;
        cv::findContours(m, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
        cv::drawContours(out, contours, -1, colour, 1, cv::LINE_AA);
    }
    return out;
}

void clean_mask(cv::Mat& mask, int min_area) {
    if (cv::countNonZero(mask) == 0) return;  // the common case of the stationary mask
    static const cv::Mat open = cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3});
    static const cv::Mat close = cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5});
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN, open);
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, close);
    if (min_area <= 1) return;
    cv::Mat labels;
    const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
    if (n <= 1) return;
    // The areas from the labels (cheaper than OpenCV's full statistics).
    std::vector<int> area(static_cast<std::size_t>(n), 0);
    for (int y = 0; y < mask.rows; ++y) {
        const int* l = labels.ptr<int>(y);
        for (int x = 0; x < mask.cols; ++x) ++area[static_cast<std::size_t>(l[x])];
    }
    std::vector<std::uint8_t> keep(static_cast<std::size_t>(n), 0);
    bool any_small = false;
    for (std::size_t i = 1; i < keep.size(); ++i) {
        keep[i] = area[i] >= min_area ? 255 : 0;
        any_small |= keep[i] == 0;
    }
    if (!any_small) return;
    for (int y = 0; y < mask.rows; ++y) {
        const int* l = labels.ptr<int>(y);
        auto* m = mask.ptr<std::uint8_t>(y);
        for (int x = 0; x < mask.cols; ++x) m[x] = keep[static_cast<std::size_t>(l[x])];
    }
}

void upscale_mask(const cv::Mat& small, cv::Mat& out, cv::Size size) {
    if (cv::countNonZero(small) == 0) {
        out = cv::Mat::zeros(size, CV_8UC1);
        return;
    }
    if (size.width == 2 * small.cols && size.height == 2 * small.rows) {
        // Bilinear at exactly 2× gives the nearest pixel 9/16 of the weight and
        // the other three 7/16 together, so the threshold keeps exactly the
        // nearest pixel: each pixel becomes a 2 × 2 block.
        out.create(size, CV_8UC1);
        for (int y = 0; y < small.rows; ++y) {
            const auto* in = small.ptr<std::uint8_t>(y);
            auto* top = out.ptr<std::uint8_t>(2 * y);
            for (int x = 0; x < small.cols; ++x)
                top[2 * x] = top[2 * x + 1] = in[x] > 127 ? 255 : 0;
            std::copy(top, top + size.width, out.ptr<std::uint8_t>(2 * y + 1));
        }
        return;
    }
    cv::resize(small, out, size, 0, 0, cv::INTER_LINEAR);
    cv::threshold(out, out, 127, 255, cv::THRESH_BINARY);
}

Result<BackgroundModel> BackgroundModel::create(const config::ObjectFieldSettings& settings,
                                                cv::Size size, double fps) {
    if (!(fps > 0.0)) fps = 25.0;  // a source that does not say: the common camera rate
    if (settings.stationary_after_s < settings.short_history_s ||
        settings.long_history_s <= settings.stationary_after_s) {
        return usage_error(
            "/pipeline/object_field: needs short_history_s <= stationary_after_s < long_history_s");
    }
    BackgroundModel m;
    m.settings_ = settings;
    m.out_size_ = size;
    const double scale = settings.model_scale;
    m.size_ = cv::Size(std::max(8, static_cast<int>(std::lround(size.width * scale))),
                       std::max(8, static_cast<int>(std::lround(size.height * scale))));
    m.min_area_ =
        std::max(1, static_cast<int>(std::lround(settings.min_blob_area * scale * scale)));
    m.short_alpha_ = alpha_for(settings.model, settings.short_history_s * fps);
    m.long_alpha_ = alpha_for(settings.model, settings.long_history_s * fps);
    m.warm_up_frames_ = std::llround(kWarmUpSeconds * fps);
    m.stationary_frames_ = std::llround(settings.stationary_after_s * fps);
    m.short_ = make_subtractor(settings);
    m.long_ = make_subtractor(settings);
    m.since_ = cv::Mat(m.size_, CV_32SC1, cv::Scalar(-1));
    m.judged_ = cv::Mat::zeros(m.size_, CV_8UC1);
    m.ghost_ = cv::Mat::zeros(m.size_, CV_8UC1);
    m.real_ = cv::Mat::zeros(m.size_, CV_8UC1);
    m.calm_ = cv::Mat(m.size_, CV_8UC1, cv::Scalar(kCalmFrames));
    m.unchanged_ = cv::Mat::zeros(m.size_, CV_8UC1);
    m.start_frames_ = std::llround(kStartSpan * settings.stationary_after_s * fps);
    m.previous_ = cv::Mat::zeros(m.size_, CV_8UC1);
    return m;
}

double BackgroundModel::rate(std::int64_t n, double alpha) const {
    // While the models warm up they learn at 1/(4n) (OpenCV's own schedule is
    // 1/n), so the first frames do not stay in them for a whole history, yet
    // someone walking by in the first seconds is not taken in.
    if (n < warm_up_frames_) return std::max(0.25 / static_cast<double>(n + 1), alpha);
    return alpha;
}

cv::Mat BackgroundModel::foreground(cv::BackgroundSubtractor& model, const cv::Mat& colour,
                                    double rate) {
    cv::Mat raw;
    model.apply(colour, raw, rate);
    // 255 foreground, 127 shadow (when detected), 0 background.
    cv::Mat fg;
    const double level = settings_.shadows == config::ShadowMode::foreground ? 0.0 : 200.0;
    cv::threshold(raw, fg, level, 255, cv::THRESH_BINARY);
    return fg;
}

void BackgroundModel::judge_start_changes(const cv::Mat& early, const cv::Mat& grey,
                                          const cv::Mat& long_fg) {
    cv::Mat labels;
    cv::Mat stats;
    cv::Mat centroids;
    const int n = cv::connectedComponentsWithStats(early, labels, stats, centroids, 8, CV_32S);
    cv::Mat background;
    cv::Mat background_grey;
    for (int i = 1; i < n; ++i) {
        // Fragments wait until they have grown into something to judge.
        if (stats.at<int>(i, cv::CC_STAT_AREA) < std::max(min_area_, 8)) continue;
        if (background.empty()) {
            long_->getBackgroundImage(background);
            cv::cvtColor(background, background_grey, cv::COLOR_BGR2GRAY);
        }
        const cv::Rect box(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                           stats.at<int>(i, cv::CC_STAT_WIDTH),
                           stats.at<int>(i, cv::CC_STAT_HEIGHT));
        const cv::Rect roi = (box + cv::Size(8, 8) - cv::Point(4, 4)) & cv::Rect({}, size_);
        const cv::Mat blob = labels(roi) == i;
        // The outline's band, 2 px either side: the image that has the thing
        // in it has its edges there (Connell et al.'s test for removed objects).
        const cv::Mat band = outline_band(blob, 2);
        // Beside something that moves (a walker's own still middle, a person
        // stepping off their start place) there is nothing to judge yet.
        cv::Mat moving_near = long_fg(roi) & band & (unchanged_(roi) < kStillFrames);
        if (cv::countNonZero(moving_near) * 5 > cv::countNonZero(band)) continue;
        const double now = boundary_contrast(grey(roi), blob, band);
        const double before = boundary_contrast(background_grey(roi), blob, band);
        // The long model's view has the edges: something that was there from
        // the start has gone — a ghost of the start, not a removed object.
        const cv::Mat whole = labels(roi) == i;
        // Otherwise it may be a passer-by in front of the ghost: judge again later.
        if (before > now) {
            ghost_(roi).setTo(255, whole);
        } else {
            judged_(roi).setTo(kRejudgeFrames, whole);
            real_(roi).setTo(255, whole);
        }
    }
}

ObjectMasks BackgroundModel::update(const cv::Mat& colour, const cv::Mat& grey,
                                    const cv::Mat& ignore) {
    VVR_CHECK(colour.type() == CV_8UC3 && grey.type() == CV_8UC1 && colour.size() == out_size_ &&
                  grey.size() == out_size_,
              "background model: frame size or type differs");
    if (size_ != out_size_) {
        // The models work on smaller frames (model_scale): the masks come back
        // to the working size smoothly, and the ignore mask applies at both.
        cv::Mat small_colour;
        cv::Mat small_grey;
        cv::Mat small_ignore;
        cv::resize(colour, small_colour, size_, 0, 0, cv::INTER_AREA);
        cv::resize(grey, small_grey, size_, 0, 0, cv::INTER_AREA);
        if (!ignore.empty()) cv::resize(ignore, small_ignore, size_, 0, 0, cv::INTER_NEAREST);
        ObjectMasks small = update_at_model_size(small_colour, small_grey, small_ignore);
        ObjectMasks masks;
        for (auto [from, to] : {std::pair{&small.moving, &masks.moving},
                                std::pair{&small.stationary, &masks.stationary}}) {
            upscale_mask(*from, *to, out_size_);
            if (!ignore.empty()) to->setTo(0, ignore);
        }
        return masks;
    }
    return update_at_model_size(colour, grey, ignore);
}

ObjectMasks BackgroundModel::update_at_model_size(const cv::Mat& colour, const cv::Mat& grey,
                                                  const cv::Mat& ignore) {
    const std::int64_t n = frames_++;
    const cv::Mat* input = &colour;
    if (settings_.normalise_lighting) {
        if (brightness_.empty()) grey.convertTo(brightness_, CV_32F);
        fit_ = fit_lighting(grey, brightness_, previous_);
        if (std::abs(fit_.gain - 1.0) > 0.005 || std::abs(fit_.offset) > 0.5) {
            // I' = (I − b) / a: the frame at the background's brightness.
            colour.convertTo(normalised_, CV_8U, 1.0 / fit_.gain, -fit_.offset / fit_.gain);
            input = &normalised_;
        }
    }

    // A new image, never the caller's: the grey frame is the flow's input too.
    cv::Mat normalised_grey;
    if (input != &colour) {
        grey.convertTo(normalised_grey, CV_8U, 1.0 / fit_.gain, -fit_.offset / fit_.gain);
    } else {
        normalised_grey = grey;
    }
    if (last_grey_.empty()) last_grey_ = normalised_grey.clone();

    cv::Mat fs = foreground(*short_, *input, rate(n, short_alpha_));
    cv::Mat fl = foreground(*long_, *input, rate(n, long_alpha_));

    // Candidates: what the short model has taken in but the long one has
    // not. Stationary: a candidate the long model has called foreground for
    // stationary_after_s (something passing in front of a still thing keeps
    // it foreground, so the time runs on).
    cv::Mat candidate = fl & ~fs;
    cv::Mat stationary(size_, CV_8UC1);
    cv::Mat early = cv::Mat::zeros(size_, CV_8UC1);  // unjudged candidates from the start
    bool any_early = false;
    for (int y = 0; y < size_.height; ++y) {
        const auto* l = fl.ptr<std::uint8_t>(y);
        const auto* c = candidate.ptr<std::uint8_t>(y);
        auto* since = since_.ptr<std::int32_t>(y);
        auto* judged = judged_.ptr<std::uint8_t>(y);
        auto* ghost = ghost_.ptr<std::uint8_t>(y);
        auto* real = real_.ptr<std::uint8_t>(y);
        auto* calm = calm_.ptr<std::uint8_t>(y);
        auto* still = unchanged_.ptr<std::uint8_t>(y);
        const auto* g = normalised_grey.ptr<std::uint8_t>(y);
        const auto* last = last_grey_.ptr<std::uint8_t>(y);
        auto* e = early.ptr<std::uint8_t>(y);
        auto* out = stationary.ptr<std::uint8_t>(y);
        for (int x = 0; x < size_.width; ++x) {
            if (!l[x]) {
                // A pixel is background again once the long model has agreed
                // for a while: one frame of a passer-by that happens to match
                // its old view does not make it so.
                if (calm[x] < kCalmFrames) ++calm[x];
                if (calm[x] >= kCalmFrames) {
                    since[x] = -1;
                    judged[x] = 0;
                    ghost[x] = 0;
                    real[x] = 0;
                }
            } else {
                calm[x] = 0;
                if (since[x] < 0) since[x] = static_cast<std::int32_t>(n);
            }
            // Still: the frame has hardly changed here lately.
            const int change = std::abs(int{g[x]} - int{last[x]});
            still[x] =
                change > kStillChange ? 0 : static_cast<std::uint8_t>(std::min(255, still[x] + 1));
            const bool settled = c[x] || (l[x] && still[x] >= kStillFrames);
            if (judged[x]) --judged[x];
            if (settled && !judged[x] && !ghost[x] && since[x] < start_frames_) {
                e[x] = 255;
                any_early = true;
            }
            const bool long_enough = since[x] >= 0 && n - since[x] >= stationary_frames_;
            // An early change is stationary once it has been judged no ghost.
            const bool known = since[x] >= start_frames_ || real[x];
            out[x] = c[x] && long_enough && known && !ghost[x] ? 255 : 0;
        }
    }
    if (any_early) judge_start_changes(early, normalised_grey, fl);
    normalised_grey.copyTo(last_grey_);
    ObjectMasks masks;
    // Moving: what the long model calls foreground, but what is stationary
    // and the ghosts of the start (unless something passes over them).
    // Over a ghost, the short model still calls the start's content
    // background until it learns the place: only what changes there moves.
    cv::Mat changing;
    cv::compare(unchanged_, kStillFrames, changing, cv::CMP_LT);
    masks.moving = (fl & ~(stationary | ghost_)) | (ghost_ & fs & changing);
    masks.stationary = stationary & ~ghost_;
    if (!ignore.empty()) {
        masks.moving.setTo(0, ignore);
        masks.stationary.setTo(0, ignore);
    }
    clean_mask(masks.moving, min_area_);
    clean_mask(masks.stationary, min_area_);

    if (settings_.normalise_lighting) {
        // The brightness model learns where the long model sees background
        // (dilated: blob edges are not background either).
        cv::dilate(fl, previous_, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
        cv::accumulateWeighted(normalised_grey, brightness_, std::max(rate(n, short_alpha_), 0.02),
                               ~previous_);
    }
    return masks;
}

}  // namespace vvr::pipeline
