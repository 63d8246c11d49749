// Angle stage: whether the gyroscopes are in the unit the reader took them in. The knee turns as far
// by its gyroscopes (the gyroscope-only angle) as by its accelerometers (the accelerometer-only
// angle, from gravity and the joint centres): the two angles' spans agree over any few seconds of
// motion. A gyroscope in rad/s read as deg/s turns the knee 57 times too little; fused, such a walk
// read 26 deg of swing for 62 with no word (the accelerometer pulls the angle part of the way). The
// other way (deg/s read as rad/s) turns it 57 times too far. No threshold fitted to data: a unit
// error is a factor of 57, and correct sensors gave 0.36-1.08 (the noisiest simulated ones lowest).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "kneeimu/angle.hpp"

namespace kneeimu {

struct GyrScaleLimits {
    double window_s = 4.0;             ///< span of one judged window [s]
    /// The angles are averaged over blocks of this before their spans are taken: the accelerometer
    /// angle's noise (its tangential term is the gyroscope's derivative: noise growing with the
    /// rate) spanned 10 deg in still 4 s windows at 500 Hz and was judged as motion; a knee's
    /// motion is far slower than 10 Hz [s].
    double block_s = 0.1;
    double min_acc_span_deg = 10.0;    ///< a window is judged where the accelerometer angle spans this [deg]
    double min_defined_share = 0.8;    ///< ... and is defined in this share of its samples [-]
    std::size_t min_windows = 3;       ///< windows needed for a judgement
    double max_factor = 6.0;           ///< median span ratio beyond 1/max_factor..max_factor: refused [-]
};
inline constexpr GyrScaleLimits kGyrScaleLimits{};

/// Per window of consecutive samples: the ratio of the gyroscope-only angle's span to the
/// accelerometer-only angle's, each the 10th to 90th percentile of its block means (so that neither
/// noise nor impacts widen it).
class GyrScaleCheck {
public:
    explicit GyrScaleCheck(double rate_hz, const GyrScaleLimits& limits = kGyrScaleLimits);
    /// The angles of consecutive samples; restart: they do not follow the ones before (a new segment).
    void add(std::span<const KneeAngleSample> angles, bool restart);
    void add(const KneeAngleSample& angle, bool restart);
    /// The median ratio over the judged windows; nullopt with fewer than min_windows.
    std::optional<double> median_ratio() const;
    std::size_t windows() const { return windows_; }
    /// Error naming `where` when the median ratio is beyond the limits.
    void check(const std::string& where) const;

private:
    void close_block();
    void close_window();
    GyrScaleLimits limits_;
    std::size_t block_samples_, blocks_per_window_;
    // The block being summed: samples, and the accelerometer angle's defined ones.
    double gyr_sum_ = 0.0, acc_sum_ = 0.0;
    std::size_t in_block_ = 0, acc_in_block_ = 0;
    std::vector<double> gyr_, acc_;  // the window's block means [rad]; acc_ only of blocks mostly defined
    std::size_t blocks_ = 0;         // blocks in the window
    // The windows' ratios as a histogram of log2(ratio) in kLogStep steps over +-kLogRange (a live
    // stream allocates nothing per sample, however long): the median to 3.5 %.
    static constexpr double kLogStep = 0.05, kLogRange = 8.0;
    static constexpr std::size_t kBins = static_cast<std::size_t>(2.0 * kLogRange / kLogStep) + 1;
    std::array<std::uint32_t, kBins> histogram_{};
    std::size_t windows_ = 0;
};

}  // namespace kneeimu
