// Calibrate stage: the pairing of a trial's two files against the calibration's joint centre
// (timing_check.hpp).
#include "kneeimu/timing_check.hpp"

#include <algorithm>
#include <array>
#include <utility>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "kneeimu/error.hpp"

namespace kneeimu {

using Eigen::Vector3d;

namespace {

// Judged samples at most: evenly spaced over the judged ones, so a search costs the same at any
// rate (the median of 2000 differences per pairing).
constexpr std::size_t kMaxJudged = 2000;
// Pairings tried on the first pass at most, on every kCoarseEvery-th judged sample; the best
// kRefined of them are then refined sample by sample on all judged samples.
constexpr std::int64_t kCoarseLags = 500;
constexpr std::size_t kCoarseEvery = 4;
constexpr std::size_t kRefined = 6;

}  // namespace

TimingCheck::TimingCheck(const Calibration& c, double rate_hz, const TimingCheckLimits& limits)
    : o_thigh_m_(c.o_thigh_m),
      o_shank_m_(c.o_shank_m),
      limits_(limits),
      rate_hz_(rate_hz),
      max_held_(static_cast<std::size_t>(std::max(0.0, limits.held_seconds * rate_hz))),
      max_judged_(std::min(max_held_, static_cast<std::size_t>(std::max(0.0, limits.max_seconds * rate_hz)))),
      window_(rate_hz) {
    // All memory up front: no allocation per sample (the stream's rule).
    for (auto* v : {&x1_, &x2_}) v->reserve(max_held_);
    for (auto* v : {&usable_, &fast_}) v->reserve(max_held_);
    scratch_.reserve(kMaxJudged);
    judged_.reserve(max_judged_);
}

void TimingCheck::add(const AlignedSegment& seg, bool continues) {
    for (std::size_t k = 0; k < seg.size() && !full(); ++k)
        add(seg.thigh_gyr_rad_s[k], seg.shank_gyr_rad_s[k], seg.thigh_acc_m_s2[k], seg.shank_acc_m_s2[k],
            seg.flags[k], k == 0 && !continues);
}

void TimingCheck::add(const Vector3d& g1, const Vector3d& g2, const Vector3d& a1, const Vector3d& a2,
                      std::uint8_t flags, bool restart) {
    if (full()) return;
    // Pairings are searched within one run of samples: what is held ends at a new segment.
    if (restart && started_) {
        done_ = true;
        judge();
        return;
    }
    started_ = true;
    if (!window_.push(g1, g2, a1, a2, flags, restart)) return;
    const auto& c = window_.centre();
    const double x1 = joint_centre_acc(c.a1, c.g1, window_.dg1(), o_thigh_m_);
    const double x2 = joint_centre_acc(c.a2, c.g2, window_.dg2(), o_shank_m_);
    hold(x1, x2, !window_.any_repaired() && std::isfinite(x1) && std::isfinite(x2),
         std::max(c.g1.norm(), c.g2.norm()) > limits_.min_rate_rad_s);
    // Judged as soon as nothing more is held (the result kept): while the files are still being
    // read, not after the last sample, where it would add to the wall time. A trial shorter than
    // held_seconds is judged at its end.
    if (full()) judge();
}

void TimingCheck::hold(double x1, double x2, bool usable, bool fast) {
    x1_.push_back(x1);
    x2_.push_back(x2);
    usable_.push_back(usable ? 1 : 0);
    fast_.push_back(fast ? 1 : 0);
}

std::optional<TimingCheck::Result> TimingCheck::judge() const {
    if (result_) return result_;
    const auto n = static_cast<std::int64_t>(x1_.size());
    const std::int64_t wanted_lag = std::llround(limits_.max_lag_s * rate_hz_);
    if (n / 4 < wanted_lag && !full()) return std::nullopt;  // live: not every shift searchable yet
    const std::int64_t max_lag = std::min<std::int64_t>(wanted_lag, n / 4);
    const std::int64_t min_lag = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(limits_.min_lag_s * rate_hz_ - 1e-9)));
    if (!(rate_hz_ > 0.0) || max_lag < min_lag) return std::nullopt;

    // Thigh samples judged: fast and usable, with every pairing searched inside what is held.
    std::vector<std::int64_t>& judged = judged_;
    judged.clear();
    for (std::int64_t i = max_lag; i < n - max_lag && judged.size() < max_judged_; ++i)
        if (usable_[static_cast<std::size_t>(i)] && fast_[static_cast<std::size_t>(i)]) judged.push_back(i);
    if (static_cast<double>(judged.size()) < limits_.min_seconds * rate_hz_) return std::nullopt;
    const double judged_s = static_cast<double>(judged.size()) / rate_hz_;
    if (judged.size() > kMaxJudged) {  // in place: index k * size / kMaxJudged >= k is read before written
        const std::size_t size = judged.size();
        for (std::size_t k = 0; k < kMaxJudged; ++k) judged[k] = judged[k * size / kMaxJudged];
        judged.resize(kMaxJudged);
    }

    // Median |x1[i] - x2[i + lag]| over every `every`-th judged sample whose partner is usable.
    auto median_at = [&](std::int64_t lag, std::size_t every) {
        scratch_.clear();
        std::size_t tried = 0;
        for (std::size_t k = 0; k < judged.size(); k += every, ++tried) {
            const std::int64_t i = judged[k];
            const auto j = static_cast<std::size_t>(i + lag);
            if (usable_[j]) scratch_.push_back(std::abs(x1_[static_cast<std::size_t>(i)] - x2_[j]));
        }
        if (scratch_.size() * 2 < tried) return std::numeric_limits<double>::infinity();
        const auto mid = scratch_.begin() + static_cast<std::ptrdiff_t>(scratch_.size() / 2);
        std::nth_element(scratch_.begin(), mid, scratch_.end());
        return *mid;
    };
    // Coarse: every `step`-th pairing on a quarter of the samples; then the best few of those,
    // each refined sample by sample on all of them (a quarter of the time of a full search).
    const std::int64_t step = std::max<std::int64_t>(1, (2 * max_lag + kCoarseLags - 1) / kCoarseLags);
    std::array<std::pair<double, std::int64_t>, kRefined> top;
    top.fill({std::numeric_limits<double>::infinity(), 0});
    for (std::int64_t lag = -max_lag; lag <= max_lag; lag += step) {
        if (std::abs(lag) < min_lag && std::abs(lag) + step <= min_lag) continue;  // its refinement too
        const double m = median_at(lag, kCoarseEvery);
        if (m < top.back().first) {
            top.back() = {m, lag};
            std::sort(top.begin(), top.end());
        }
    }
    double best = std::numeric_limits<double>::infinity();
    std::int64_t best_lag = 0;
    for (const auto& [m, coarse] : top) {
        if (!std::isfinite(m)) continue;
        for (std::int64_t lag = coarse - step + 1; lag < coarse + step; ++lag) {
            if (std::abs(lag) < min_lag || std::abs(lag) > max_lag) continue;
            const double full_m = median_at(lag, 1);
            if (full_m < best) best = full_m, best_lag = lag;
        }
    }
    if (!std::isfinite(best)) return std::nullopt;
    const Result r{median_at(0, 1), best, static_cast<double>(best_lag) / rate_hz_, judged_s};
    if (full()) result_ = r;
    return r;
}

void TimingCheck::check(const std::string& where) const {
    const auto r = judge();
    if (!r || !refuses(*r)) return;
    // Thigh sample i fits shank sample i + lag: for lag < 0 the thigh's file started earlier.
    const bool thigh_first = r->best_lag_s < 0.0;
    // A sensor turned on its segment since the calibration moves o in its frame, and a shift of a
    // few hundredths of a second then fits better too (15 deg about the knee axis, simulated:
    // 1.9x at 0.03 s): below this offset that cause is named first.
    constexpr double kSmallOffset_s = 0.1;
    const bool small = std::abs(r->best_lag_s) < kSmallOffset_s;
    throw Error(where,
                fmt::format("thigh and shank {}: the calibration's joint centre fits this trial {:.1f}x better with "
                            "the {}'s recording starting {:.2f} s before the {}'s (median residual {:.2f} against {:.2f} "
                            "m/s^2 over {:.0f} s of motion); {} (--force keeps them as paired)",
                            small ? "do not fit the calibration as paired" : "appear paired at different instants",
                            r->ratio(), thigh_first ? "thigh" : "shank", std::abs(r->best_lag_s),
                            thigh_first ? "shank" : "thigh", r->as_paired_m_s2, r->best_m_s2, r->judged_s,
                            small ? "a sensor re-strapped or slipped since the calibration gives that: calibrate again "
                                    "with the sensors as they are; or the files are paired a little apart (without "
                                    "packet counters from their first rows, with time columns by their clocks)"
                                  : "files without packet counters are paired from their first rows and files with "
                                    "time columns by their clocks: check that the two recordings started together "
                                    "and that their clocks agree"));
}

}  // namespace kneeimu
