// Angle stage: the gyroscopes' unit against the accelerometers' angle (gyr_scale_check.hpp).
#include "kneeimu/gyr_scale_check.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace {

// The 10th to 90th percentile of v (reordered).
double span(std::vector<double>& v) {
    auto at = [&](double q) {
        auto it = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
        std::nth_element(v.begin(), it, v.end());
        return *it;
    };
    const double lo = at(0.1);
    return at(0.9) - lo;
}

}  // namespace

GyrScaleCheck::GyrScaleCheck(double rate_hz, const GyrScaleLimits& limits)
    : limits_(limits),
      block_samples_(std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(limits.block_s * rate_hz)))),
      blocks_per_window_(std::max<std::size_t>(
          8, static_cast<std::size_t>(std::lround(limits.window_s * rate_hz / static_cast<double>(block_samples_))))) {
    gyr_.reserve(blocks_per_window_);
    acc_.reserve(blocks_per_window_);
}

void GyrScaleCheck::close_block() {
    const auto n = static_cast<double>(in_block_);
    gyr_.push_back(gyr_sum_ / n);
    if (static_cast<double>(acc_in_block_) >= limits_.min_defined_share * n)
        acc_.push_back(acc_sum_ / static_cast<double>(acc_in_block_));
    gyr_sum_ = acc_sum_ = 0.0;
    in_block_ = acc_in_block_ = 0;
    if (++blocks_ == blocks_per_window_) close_window();
}

void GyrScaleCheck::close_window() {
    if (blocks_ == blocks_per_window_ &&
        static_cast<double>(acc_.size()) >= limits_.min_defined_share * static_cast<double>(blocks_)) {
        const double acc_span = span(acc_);
        if (acc_span * kDegPerRad >= limits_.min_acc_span_deg) {
            const double bin = std::round((std::log2(span(gyr_) / acc_span) + kLogRange) / kLogStep);
            ++histogram_[static_cast<std::size_t>(std::clamp(bin, 0.0, static_cast<double>(kBins - 1)))];
            ++windows_;
        }
    }
    gyr_.clear();
    acc_.clear();
    blocks_ = 0;
}

void GyrScaleCheck::add(const KneeAngleSample& a, bool restart) {
    if (restart) {  // a part block or window is not judged
        gyr_sum_ = acc_sum_ = 0.0;
        in_block_ = acc_in_block_ = 0;
        close_window();
    }
    gyr_sum_ += a.gyr_rad;
    if (std::isfinite(a.acc_rad)) acc_sum_ += a.acc_rad, ++acc_in_block_;
    if (++in_block_ == block_samples_) close_block();
}

void GyrScaleCheck::add(std::span<const KneeAngleSample> angles, bool restart) {
    for (std::size_t k = 0; k < angles.size(); ++k) add(angles[k], restart && k == 0);
}

std::optional<double> GyrScaleCheck::median_ratio() const {
    if (windows_ < limits_.min_windows || windows_ == 0) return std::nullopt;
    std::size_t seen = 0, bin = 0;
    while (bin + 1 < kBins && (seen += histogram_[bin]) <= windows_ / 2) ++bin;
    return std::exp2(static_cast<double>(bin) * kLogStep - kLogRange);
}

void GyrScaleCheck::check(const std::string& where) const {
    const auto r = median_ratio();
    if (!r || (*r >= 1.0 / limits_.max_factor && *r <= limits_.max_factor)) return;
    const bool small = *r < 1.0;
    throw Error(where, fmt::format("the gyroscopes turn the knee {} as far as its accelerometers show it turning "
                                   "(median of {} windows of {:g} s; about 1 expected): {} reads {}; so does a "
                                   "calibration of other sensors. No angle of this trial can be trusted (--force "
                                   "writes them anyway)",
                                   small ? fmt::format("1/{:.0f}", 1.0 / *r) : fmt::format("{:.0f} times", *r),
                                   windows_, limits_.window_s,
                                   small ? "a gyroscope in rad/s read as deg/s (check --gyr-unit or the file's unit)"
                                         : "a gyroscope in deg/s read as rad/s (check --gyr-unit or the file's unit)",
                                   small ? "about 1/57" : "57 times or more"));
}

}  // namespace kneeimu
