// The gait stage's online event detector (see include/kneeimu/gait.hpp and docs/gait.md).
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace {

std::size_t samples_of(double s, double rate_hz) {
    return static_cast<std::size_t>(std::max(0.0, std::round(s * rate_hz)));
}

void check_params(const GaitParams& p, double rate_hz) {
    auto bad = [](const std::string& why) { throw Error("gait parameters", why); };
    if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) bad(fmt::format("sample rate must be positive (got {})", rate_hz));
    if (!(p.smoothing_window_s >= 0.0)) bad("smoothing_window_s must be >= 0");
    if (!(p.peak_half_window_s > 0.0)) bad("peak_half_window_s must be > 0");
    if (!(p.heel_strike_window_s > 0.0) || !(p.toe_off_window_s > 0.0)) bad("event windows must be > 0");
    if (!(p.min_half_window_s >= 0.0)) bad("min_half_window_s must be >= 0");
    if (!(p.heel_strike_window_s + p.min_half_window_s < 2.0 * p.peak_half_window_s))
        bad("heel_strike_window_s + min_half_window_s must be below 2 * peak_half_window_s");
    if (!(p.min_stride_s > 0.0 && p.max_stride_s > p.min_stride_s)) bad("need 0 < min_stride_s < max_stride_s");
    if (p.min_bout_strides < 1) bad("min_bout_strides must be >= 1");
    if (!(p.relative_swing_peak >= 0.0 && p.relative_swing_peak < 1.0) ||
        !(p.relative_swing_flexion >= 0.0 && p.relative_swing_flexion < 1.0))
        bad("relative_swing_peak and relative_swing_flexion must be in [0, 1)");
    if (p.swing_history < 1) bad("swing_history must be >= 1");
    if (!(p.toe_off_stride_share >= 0.0 && p.toe_off_stride_share < 1.0)) bad("toe_off_stride_share must be in [0, 1)");
    if (!(p.bridge_min_stride_ratio > 1.0 && p.bridge_max_stride_ratio >= p.bridge_min_stride_ratio))
        bad("need 1 < bridge_min_stride_ratio <= bridge_max_stride_ratio");
}

}  // namespace

GaitEventDetector::GaitEventDetector(double rate_hz, const GaitParams& params) : params_(params), rate_hz_(rate_hz) {
    check_params(params_, rate_hz_);
    sign_ = params_.polarity == SwingPolarity::Negative ? -1.0 : 1.0;
    half_smooth_ = samples_of(0.5 * params_.smoothing_window_s, rate_hz_);
    half_peak_ = std::max<std::size_t>(1, samples_of(params_.peak_half_window_s, rate_hz_));
    hs_win_ = std::max<std::size_t>(1, samples_of(params_.heel_strike_window_s, rate_hz_));
    to_win_ = std::max<std::size_t>(1, samples_of(params_.toe_off_window_s, rate_hz_));
    to_win_max_ = std::max(to_win_, samples_of(params_.toe_off_stride_share * params_.max_stride_s, rate_hz_));
    half_min_ = samples_of(params_.min_half_window_s, rate_hz_);
    cap_ = std::max({2 * half_peak_, half_peak_ + to_win_max_ + half_min_, hs_win_ + half_min_}) + 4;
    // Hann window of 2h+1 taps (the end taps, zero in a Hann window, are not counted).
    kernel_.resize(2 * half_smooth_ + 1);
    for (std::size_t i = 0; i < kernel_.size(); ++i) {
        const double x = (static_cast<double>(i) + 1.0) / (static_cast<double>(kernel_.size()) + 1.0);
        kernel_[i] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * x);
    }
}

void GaitEventDetector::reset() {
    raw_.clear();
    time_.clear();
    flex_.clear();
    smooth_.clear();
    raw_count_ = smoothed_count_ = 0;
    forget_bout();
    bout_ = 0;
    next_peak_candidate_ = 0;
    close_peaks_ = 0;
}

namespace {
// Median of the few recent values; called per sample, so no heap allocation for the usual
// swing_history (<= 16).
double median_of(const std::deque<double>& d) {
    auto med = [](double* b, double* e) {
        double* mid = b + (e - b) / 2;
        std::nth_element(b, mid, e);
        return *mid;
    };
    if (d.size() <= 16) {
        std::array<double, 16> a{};
        std::copy(d.begin(), d.end(), a.begin());
        return med(a.data(), a.data() + d.size());
    }
    std::vector<double> v(d.begin(), d.end());
    return med(v.data(), v.data() + v.size());
}
void push_recent(std::deque<double>& d, double v, int n) {
    d.push_back(v);
    while (d.size() > static_cast<std::size_t>(n)) d.pop_front();
}
}  // namespace

double GaitEventDetector::median_stride_samples() const {
    return recent_stride_.empty() ? 0.0 : median_of(recent_stride_);
}

std::uint64_t GaitEventDetector::bout_timeout_samples() const {
    // No swing for this long ends the bout: the longest stride, or the longest bridged gap.
    double lim = params_.max_stride_s * rate_hz_;
    const double med = median_stride_samples();
    if (med > 0.0)
        lim = std::max(lim, std::min(params_.bridge_max_stride_ratio * med, 2.0 * params_.max_stride_s * rate_hz_));
    return static_cast<std::uint64_t>(lim);
}

double GaitEventDetector::max_delay_in_bout_s() const {
    return static_cast<double>(half_smooth_ + std::max(to_win_max_ + half_peak_, hs_win_ + half_min_)) / rate_hz_;
}

double GaitEventDetector::max_delay_s() const {
    return (params_.min_bout_strides + 1) * params_.max_stride_s +
           static_cast<double>(half_smooth_ + to_win_max_ + half_peak_) / rate_hz_;
}

double GaitEventDetector::ys(std::uint64_t k) const {
    return smooth_[static_cast<std::size_t>(k - (smoothed_count_ - smooth_.size()))];
}
double GaitEventDetector::ts(std::uint64_t k) const {
    return time_[static_cast<std::size_t>(k - (raw_count_ - time_.size()))];
}
double GaitEventDetector::fl(std::uint64_t k) const {
    return flex_[static_cast<std::size_t>(k - (raw_count_ - flex_.size()))];
}

bool GaitEventDetector::is_local_min(std::uint64_t k, std::uint64_t newest) const {
    const std::uint64_t oldest = smoothed_count_ - smooth_.size();
    const std::uint64_t lo = k >= oldest + half_min_ ? k - half_min_ : oldest;
    const std::uint64_t hi = std::min<std::uint64_t>(newest, k + half_min_);
    if (k == 0 || k >= newest) return false;  // a minimum needs a neighbour on both sides
    const double v = ys(k);
    for (std::uint64_t i = lo; i < k; ++i)
        if (ys(i) <= v) return false;
    for (std::uint64_t i = k + 1; i <= hi; ++i)
        if (ys(i) < v) return false;
    return true;
}

GaitEvent GaitEventDetector::make_event(GaitEventType type, std::uint64_t k) const {
    GaitEvent e;
    e.type = type;
    e.sample = k;
    e.time_s = ts(k);
    e.shank_rate_rad_s = sign_ * ys(k);
    const std::uint64_t oldest = smoothed_count_ - smooth_.size();
    if (k > oldest && k + 1 < smoothed_count_) {
        const double y0 = ys(k - 1), y1 = ys(k), y2 = ys(k + 1);
        const double den = y0 - 2.0 * y1 + y2;
        if (std::abs(den) > 1e-12) {
            const double d = std::clamp(0.5 * (y0 - y2) / den, -0.5, 0.5);
            e.time_s += d * 0.5 * (ts(k + 1) - ts(k - 1));
        }
    }
    e.bout = bout_;
    return e;
}

void GaitEventDetector::emit_ready(std::vector<GaitEvent>& out) {
    if (!confirmed_) return;
    auto put = [&](std::optional<GaitEvent>& e, int idx) {
        if (!e) return;
        e->bout = bout_;
        e->swing = idx;
        out.push_back(*e);
    };
    while (emitted_ < run_.size()) {
        Swing& s = run_[emitted_];
        const int idx = s.slot;
        if (!s.head_out) {
            put(s.to, idx);
            put(s.ms, idx);
            s.head_out = true;
        }
        if (!s.hs_done) break;
        put(s.hs, idx);
        ++emitted_;
    }
    // Returned swings are no longer needed, except the last (the next toe-off search starts
    // after its heel strike): the run stays bounded however long the bout (linear time).
    while (emitted_ > 0 && run_.size() > 1) {
        run_.pop_front();
        --emitted_;
    }
}

void GaitEventDetector::close_bout(std::vector<GaitEvent>& out) {
    if (confirmed_) {
        for (auto& s : run_) s.hs_done = true;  // at the end of input: whatever was found
        emit_ready(out);
        ++bout_;
    }
    forget_bout();
}

void GaitEventDetector::forget_bout() {
    run_.clear();
    recent_peak_.clear();
    recent_excursion_.clear();
    recent_stride_.clear();
    emitted_ = 0;
    confirmed_ = false;
}

void GaitEventDetector::process_smoothed(std::uint64_t n, std::vector<GaitEvent>& out, bool final) {
    // 1. Heel strikes whose search window is complete: the first local minimum after the peak.
    // Swings before emitted_ are done; searches complete in peak order, so the first swing not
    // yet ready ends the loop (O(1) amortised per sample).
    for (std::size_t si = emitted_; si < run_.size(); ++si) {
        Swing& s = run_[si];
        if (s.hs_done) continue;
        if (!final && n < s.peak + hs_win_ + half_min_) break;
        const std::uint64_t end = std::min<std::uint64_t>(s.peak + hs_win_, n);
        std::optional<GaitEvent> first_min;  // the fallback of ZeroCrossing (no crossing in the window)
        for (std::uint64_t k = s.peak + 1; k <= end; ++k) {
            if (params_.heel_strike_rule == HeelStrikeRule::ZeroCrossing) {
                if (!first_min && is_local_min(k, n)) first_min = make_event(GaitEventType::HeelStrike, k);
                if (ys(k) > 0.0) continue;
                // The crossing between k-1 (> 0) and k (<= 0), interpolated linearly.
                const std::uint64_t at = (ys(k - 1) < -ys(k)) ? k - 1 : k;
                GaitEvent e = make_event(GaitEventType::HeelStrike, at);
                e.time_s = ts(k - 1) + (ts(k) - ts(k - 1)) * ys(k - 1) / (ys(k - 1) - ys(k));
                s.hs = e;
                break;
            }
            if (is_local_min(k, n)) {
                s.hs = make_event(GaitEventType::HeelStrike, k);
                break;
            }
        }
        if (!s.hs && first_min) s.hs = first_min;
        s.hs_done = true;
    }
    // 2. Mid-swing peaks, decided half_peak_ samples late (at the end of input: with what is there).
    const std::uint64_t oldest = smoothed_count_ - smooth_.size();
    while (next_peak_candidate_ <= n && (final || next_peak_candidate_ + half_peak_ <= n)) {
        const std::uint64_t c = next_peak_candidate_++;
        const double v = ys(c);
        // Absolute floor, then the walker's own level: a share of the bout's recent peaks (after
        // the bout's timeout the bout is over before this candidate is judged by its levels).
        if (v < params_.min_swing_peak_deg_s / kDegPerRad || c == n) continue;
        if (!run_.empty() && c > run_.back().peak + bout_timeout_samples()) close_bout(out);
        if (!recent_peak_.empty() && v < params_.relative_swing_peak * median_of(recent_peak_)) continue;
        bool peak = true;
        const std::uint64_t lo = c >= oldest + half_peak_ ? c - half_peak_ : oldest;
        const std::uint64_t hi = std::min<std::uint64_t>(n, c + half_peak_);
        for (std::uint64_t i = lo; i < c && peak; ++i) peak = ys(i) < v;
        for (std::uint64_t i = c + 1; i <= hi && peak; ++i) peak = ys(i) <= v;
        if (!peak) continue;
        // The knee must bend in the swing around the peak: its excursion from the lowest flexion
        // since toe_off_window_s before the peak (so the calibration's zero does not matter).
        const std::uint64_t oldest_raw = raw_count_ - flex_.size();
        double max_flex = -1e9, min_flex = 1e9;
        for (std::uint64_t i = lo; i <= hi; ++i) max_flex = std::max(max_flex, fl(i));
        const std::uint64_t lo_min = std::max<std::uint64_t>(c >= to_win_ ? c - to_win_ : 0, oldest_raw);
        for (std::uint64_t i = lo_min; i <= c; ++i) min_flex = std::min(min_flex, fl(i));
        const double excursion = max_flex - min_flex;
        if (excursion < params_.min_swing_flexion_deg / kDegPerRad) continue;
        if (!recent_excursion_.empty() && excursion < params_.relative_swing_flexion * median_of(recent_excursion_))
            continue;

        int slot = 0;
        if (!run_.empty()) {
            const double gap = static_cast<double>(c - run_.back().peak);
            const double med = median_stride_samples();
            const double max_stride = params_.max_stride_s * rate_hz_;
            if (gap < params_.min_stride_s * rate_hz_) {  // too close to the last swing: not one
                ++close_peaks_;
                continue;
            }
            if (med > 0.0 && gap >= params_.bridge_min_stride_ratio * med &&
                gap <= std::min(params_.bridge_max_stride_ratio * med, 2.0 * max_stride)) {
                slot = run_.back().slot + 2;  // one swing missing: bridged, the bout goes on
            } else if (gap <= max_stride) {
                slot = run_.back().slot + 1;
                push_recent(recent_stride_, gap, params_.swing_history);
            } else {
                close_bout(out);
            }
        }
        push_recent(recent_peak_, v, params_.swing_history);
        push_recent(recent_excursion_, excursion, params_.swing_history);
        Swing s;
        s.peak = c;
        s.slot = slot;
        s.ms = make_event(GaitEventType::MidSwing, c);
        // Toe-off: the last local minimum before the peak, after the previous heel strike, within
        // the toe-off window (longer in a long stride).
        std::uint64_t win = to_win_;
        if (!run_.empty())
            win = std::clamp<std::uint64_t>(
                static_cast<std::uint64_t>(params_.toe_off_stride_share * static_cast<double>(c - run_.back().peak)),
                to_win_, to_win_max_);
        std::uint64_t floor_k = c >= oldest + win ? c - win : oldest;
        if (!run_.empty() && run_.back().hs) floor_k = std::max(floor_k, run_.back().hs->sample + 1);
        for (std::uint64_t k = c; k-- > floor_k;) {
            if (is_local_min(k, n)) {
                s.to = make_event(GaitEventType::ToeOff, k);
                break;
            }
        }
        run_.push_back(std::move(s));
        if (slot >= params_.min_bout_strides) confirmed_ = true;
    }
    // 3. A bout ends when no peak follows within max_stride_s (or the longest bridged gap).
    if (!run_.empty() && !final && n >= half_peak_ && n - half_peak_ > run_.back().peak + bout_timeout_samples())
        close_bout(out);
    emit_ready(out);
}

void GaitEventDetector::smooth_and_process(std::uint64_t k, std::vector<GaitEvent>& out) {
    // The Hann kernel centred on sample k over the raw samples held, truncated (and renormalised)
    // where the recording starts or, at finish(), ends.
    const std::size_t w = kernel_.size();
    const std::uint64_t first_raw = raw_count_ - raw_.size();
    double s = 0.0, ws = 0.0;
    for (std::size_t i = 0; i < w; ++i) {
        const std::int64_t idx =
            static_cast<std::int64_t>(k) - static_cast<std::int64_t>(half_smooth_) + static_cast<std::int64_t>(i);
        if (idx < static_cast<std::int64_t>(first_raw) || idx >= static_cast<std::int64_t>(raw_count_)) continue;
        s += kernel_[i] * raw_[static_cast<std::size_t>(idx - static_cast<std::int64_t>(first_raw))];
        ws += kernel_[i];
    }
    smooth_.push_back(s / ws);
    ++smoothed_count_;
    while (smooth_.size() > cap_) smooth_.pop_front();
    process_smoothed(k, out, false);
}

std::vector<GaitEvent> GaitEventDetector::update(double time_s, double shank_rate_rad_s, double knee_flexion_rad) {
    std::vector<GaitEvent> out;
    raw_.push_back(sign_ * shank_rate_rad_s);
    time_.push_back(time_s);
    flex_.push_back(knee_flexion_rad);
    ++raw_count_;
    const std::size_t w = kernel_.size();
    while (raw_.size() > w) raw_.pop_front();
    while (time_.size() > cap_ + w + 2) time_.pop_front();
    while (flex_.size() > cap_ + w + 2) flex_.pop_front();
    // Smoothed value of the sample half_smooth_ back (truncated kernel at the start).
    if (raw_count_ > half_smooth_) smooth_and_process(raw_count_ - 1 - half_smooth_, out);
    return out;
}

std::vector<GaitEvent> GaitEventDetector::finish() {
    std::vector<GaitEvent> out;
    // The last half_smooth_ samples, with the kernel truncated at the end.
    while (smoothed_count_ < raw_count_) smooth_and_process(smoothed_count_, out);
    if (smoothed_count_ > 0) process_smoothed(smoothed_count_ - 1, out, true);
    close_bout(out);
    return out;
}

}  // namespace kneeimu
