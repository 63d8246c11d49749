// Align stage: whether the accelerometers are in m/s^2. Over seconds of any motion a body-worn
// sensor's acceleration averages to gravity (its own acceleration averages out, as its velocity
// stays bounded), so the RMS of its magnitude is at least about g, and for walking or a clinical
// test well under 3 g. A file in g read as m/s^2 gives an RMS of ~1 m/s^2, one in m/s^2 read as g
// ~96 m/s^2: angles from either are wrong without a word (the accelerometer's inclination and the
// joint-centre fit are off by 9.8x), so the trial is refused instead.
#pragma once

#include <cstddef>

#include "kneeimu/align.hpp"

namespace kneeimu {

/// The plausible range of a sensor's RMS acceleration magnitude over a trial, and the least motion
/// judged (a shorter trial is not judged: a second of free fall or a jump could leave it).
struct AccScaleLimits {
    double min_rms_g = 0.5;   ///< below: not in m/s^2 (g read as m/s^2?) [g]
    double max_rms_g = 3.0;   ///< above: not in m/s^2 (mg or m/s^2 read as g?) [g]
    double min_seconds = 2.0; ///< samples judged at least [s]
};
inline constexpr AccScaleLimits kAccScaleLimits{};

/// Sums |a|^2 of both sensors over the aligned segments as they pass (no sqrt per sample).
class AccScaleCheck {
public:
    /// A segment's samples; its sensors name the files in messages.
    void add(const AlignedSegment& segment);
    /// One sample (a live stream); `sources` first, for the rate and the names in messages.
    void add(const Eigen::Vector3d& thigh_acc_m_s2, const Eigen::Vector3d& shank_acc_m_s2) {
        thigh_sum_ += thigh_acc_m_s2.squaredNorm();
        shank_sum_ += shank_acc_m_s2.squaredNorm();
        ++samples_;
    }
    void sources(const SensorSource& thigh, const SensorSource& shank, double rate_hz);
    /// Error naming the sensor's file when its RMS magnitude is outside the limits over at least
    /// min_seconds of samples; nothing otherwise.
    void check(const AccScaleLimits& limits = kAccScaleLimits) const;

private:
    double thigh_sum_ = 0.0, shank_sum_ = 0.0;  // sum of |a|^2 [m^2/s^4]
    std::size_t samples_ = 0;
    double rate_hz_ = 0.0;
    SensorSource thigh_, shank_;
};

}  // namespace kneeimu
