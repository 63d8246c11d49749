// Calibrate stage: whether a trial's two files are paired at the same instants. Files without
// packet counters are paired from their first rows, files with time columns on their clocks; a
// sensor switched on late, a file trimmed by hand or two devices' clocks apart pair every thigh
// sample with a shank sample from another instant, and the knee angle comes out wrong without a
// word (a generic CSV pair 1.5 s apart: 33 deg RMS from the truth).
//
// Seel's joint-centre constraint again (RoleCheck): |a1 - Gamma1 o1| and |a2 - Gamma2 o2| are the
// same joint-centre acceleration only at the same instant. Their median difference as paired is
// judged against its least value over the other pairings within +-max_lag_s, on the same trial: a
// ratio, no absolute residual fitted to data. Measured (2026-12-22; bench_calibration --timing):
// as recorded, ratio <= 1.06 on both real walk pairs (PacketCounter-synchronised Awinda sensors);
// the real walk offset by 0.1 s 1.6-1.9, by 0.5 s 2.9-3.6; simulated trials far apart (below).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/joint_centre.hpp"

namespace kneeimu {

/// Which samples are judged, the pairings searched, and when the pairing as given is refused.
struct TimingCheckLimits {
    double min_rate_rad_s = 1.0;  ///< judged: samples where either segment turns faster [rad/s]
    double min_seconds = 2.0;     ///< at least this much of them, or nothing is judged [s]
    double max_seconds = 60.0;    ///< at most this much of them, the first ones [s]
    /// Samples held: the first this much of the trial's first segment (bounded memory; a trial
    /// that does not move in it is not judged) [s].
    double held_seconds = 130.0;
    double max_lag_s = 5.0;   ///< other pairings searched: the shank up to this much earlier or later [s]
    /// Offsets this small are not told from none: the ratio is taken against the best pairing
    /// at least this far off (two samples at 100 Hz) [s].
    double min_lag_s = 0.02;
    /// Refused when the median residual as paired is at least this many times the best other
    /// pairing's (measured: as recorded <= 1.06, offset by 0.1 s or more >= 1.6) [-].
    double max_ratio = 1.5;
    /// Not refused when the median residual as paired is below this: the joint-centre
    /// accelerations then agree to within what slow motion (mostly gravity, the same magnitude at
    /// any instant) and noise leave, and no shift can be told from that. Measured: simulated trials
    /// as recorded <= 0.22; a realistic sit-to-stand as recorded 0.175, fitted 2.1x better 2.4 s
    /// off; the real walk as recorded 0.73-0.87, offset 1.2-2.0 [m/s^2].
    double min_residual_m_s2 = 0.3;
};
inline constexpr TimingCheckLimits kTimingCheckLimits{};

/// Holds the joint-centre accelerations of the trial's first samples as they pass; judges the
/// pairing on demand.
class TimingCheck {
public:
    TimingCheck(const Calibration& calibration, double rate_hz, const TimingCheckLimits& limits = kTimingCheckLimits);
    /// continues: AlignedChunk::continues (a new segment ends what is held).
    void add(const AlignedSegment& segment, bool continues);
    /// One sample (flags: SampleFlag bits; restart: a new segment starts here).
    void add(const Eigen::Vector3d& thigh_gyr_rad_s, const Eigen::Vector3d& shank_gyr_rad_s,
             const Eigen::Vector3d& thigh_acc_m_s2, const Eigen::Vector3d& shank_acc_m_s2, std::uint8_t flags,
             bool restart);
    struct Result {
        double as_paired_m_s2;  ///< median residual as paired [m/s^2]
        double best_m_s2;       ///< the least median residual at least min_lag_s off [m/s^2]
        double best_lag_s;      ///< there: thigh sample n with shank sample n + best_lag_s * rate [s]
        double judged_s;        ///< judged samples [s]
        double ratio() const { return as_paired_m_s2 / best_m_s2; }
    };
    /// The trial has ended: a trial shorter than 4 max_lag_s is judged on the shifts it allows.
    void finish() { done_ = true; }
    /// nullopt when fewer than min_seconds of fast samples are held, or while the trial goes on
    /// (no finish()) and what is held does not allow every shift of +-max_lag_s yet (a live stream's
    /// first seconds would name the best of the shorter shifts).
    std::optional<Result> judge() const;
    /// Whether the pairing as given is refused (a Result at or above max_ratio, and a residual as
    /// paired of at least min_residual_m_s2).
    bool refuses(const Result& r) const {
        return r.as_paired_m_s2 >= limits_.min_residual_m_s2 && r.as_paired_m_s2 >= limits_.max_ratio * r.best_m_s2;
    }
    /// Error naming `where` (the thigh's file) when refuses(judge()).
    void check(const std::string& where) const;
    /// Nothing more is held: later samples change nothing.
    bool full() const { return done_ || x1_.size() >= max_held_; }

private:
    void hold(double x1, double x2, bool usable, bool fast);
    Eigen::Vector3d o_thigh_m_, o_shank_m_;
    TimingCheckLimits limits_;
    double rate_hz_;
    std::size_t max_held_, max_judged_;
    FivePointWindow window_;
    bool started_ = false, done_ = false;
    // Per held sample (the window's centre, contiguous on the trial's grid): each sensor's
    // joint-centre acceleration [m/s^2], usable (finite, no interpolated sample in its window),
    // fast (either segment turns faster than min_rate_rad_s).
    std::vector<double> x1_, x2_;
    std::vector<std::uint8_t> usable_, fast_;
    mutable std::vector<std::int64_t> judged_;  // the thigh samples judged
    mutable std::vector<double> scratch_;       // one pairing's differences
    mutable std::optional<Result> result_;      // once full: judged once
};

}  // namespace kneeimu
