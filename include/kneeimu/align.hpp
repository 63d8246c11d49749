// Align stage: two recordings in, one common, repaired, flagged sample grid out.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/recording.hpp"

namespace kneeimu {

/// Per-sample flags, shared by the align and angle stages (bit mask).
enum SampleFlag : std::uint8_t {
    kFlagLostPacket = 1,    ///< a lost packet of either sensor was bridged by interpolation
    kFlagBadValue = 2,      ///< a NaN/Inf/blank value of either sensor was bridged by interpolation
    kFlagAccUndefined = 4,  ///< accelerometer angle undefined here: the gyroscope alone carried it
};

struct AlignOptions {
    /// Longest run of lost or bad samples bridged by linear interpolation [s]. Longer runs are an
    /// error naming where they are, unless `split` is set.
    double max_gap_s = 0.25;
    /// Split at gaps longer than max_gap_s into separate segments instead of failing.
    bool split = false;
};

/// Thigh and shank samples on one grid: sample k of every vector belongs to the same instant.
struct AlignedSegment {
    double rate_hz = 0.0;
    double t0_s = 0.0;               ///< time of sample 0 since the first common sample [s]
    std::int64_t first_counter = 0;  ///< unwrapped packet counter of sample 0
    std::vector<Eigen::Vector3d> thigh_acc_m_s2, thigh_gyr_rad_s;
    std::vector<Eigen::Vector3d> shank_acc_m_s2, shank_gyr_rad_s;
    std::vector<std::uint8_t> flags;  ///< SampleFlag bits per sample

    std::size_t size() const { return flags.size(); }
    double time_s(std::size_t k) const { return t0_s + static_cast<double>(k) / rate_hz; }
};

/// Aligns by packet counter (wrap-aware), keeps the samples both sensors cover, and repairs lost
/// packets and non-finite values by linear interpolation with a flag. Throws kneeimu::Error for
/// mismatched rates, no overlap, or a gap longer than options.max_gap_s (unless options.split).
std::vector<AlignedSegment> align(const ImuRecording& thigh, const ImuRecording& shank,
                                  const AlignOptions& options = {});

}  // namespace kneeimu
