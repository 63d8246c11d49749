// Calibrate stage: whether a trial's files are the calibration's thigh and shank, when no device
// id says so (renamed files, old headers, simulated files). Exchanged files give a knee angle of
// the wrong sign and shape without a word: on the real walk -22..25 deg instead of -2..66.
//
// Seel's joint-centre constraint: both sensors feel the same joint-centre acceleration, so
// | |a1 - Gamma1 o1| - |a2 - Gamma2 o2| | is small when the calibration's positions o1, o2 sit in
// the right sensors' frames (Gamma: the rotation terms from the rate and its derivative). It is
// judged against the same quantity with the two files' data exchanged, on the same trial: a ratio,
// so no absolute residual (which depends on the motion and on soft tissue) is fitted to data. The
// gyroscope's hinge residual cannot tell the two apart (similar mountings make it symmetric).
// Measured (2026-12-22, 468 simulated trials of walking, stairs and sit-to-stand over 13 mountings,
// both legs, 60-200 Hz, plain and realistic sensors, and both pairs of ../shared's real walk):
// exchanged/given ratio at least 1.81 (real 1.81 / 2.09, simulated minimum 2.69) where the files
// were exchanged; at most 0.55 where they were not.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/joint_centre.hpp"

namespace kneeimu {

/// Which samples are judged and when the roles are refused.
struct RoleCheckLimits {
    double min_rate_rad_s = 1.0;  ///< judged: samples where either segment turns faster [rad/s]
    double min_seconds = 2.0;     ///< at least this much of them, or nothing is judged [s]
    /// Only the first this much of them (the first 30 s gave the whole trial's ratio in every
    /// case measured), so an hour costs what a minute does [s].
    double max_seconds = 60.0;
    /// Refused when the given roles' median residual is at least this many times the exchanged
    /// roles' (measured: exchanged files 1.81 or more, files as calibrated 0.55 or less) [-].
    double max_ratio = 1.5;
};
inline constexpr RoleCheckLimits kRoleCheckLimits{};

/// Collects the joint-centre residual of both role assignments over the chunks of a trial as
/// they pass (a centred five-point derivative of the rates, carried across chunk boundaries).
class RoleCheck {
public:
    RoleCheck(const Calibration& calibration, double rate_hz, const RoleCheckLimits& limits = kRoleCheckLimits);
    /// continues: AlignedChunk::continues (the derivative's window restarts at a new segment).
    void add(const AlignedSegment& segment, bool continues);
    /// One sample (flags: SampleFlag bits; restart: a new segment starts here).
    void add(const Eigen::Vector3d& thigh_gyr_rad_s, const Eigen::Vector3d& shank_gyr_rad_s,
             const Eigen::Vector3d& thigh_acc_m_s2, const Eigen::Vector3d& shank_acc_m_s2, std::uint8_t flags,
             bool restart);
    /// Error naming `where` (the thigh's file) when the exchanged roles fit by max_ratio or more;
    /// nothing when they do not, or when fewer than min_seconds of fast samples were seen.
    void check(const std::string& where) const;
    /// Median residuals so far, given and exchanged roles [m/s^2]; NaN before any sample.
    std::array<double, 2> medians() const;
    /// max_seconds of fast samples were judged: later samples change nothing.
    bool full() const { return given_.size() >= max_samples_; }

private:
    void judge();
    Eigen::Vector3d o_thigh_m_, o_shank_m_;
    RoleCheckLimits limits_;
    double rate_hz_;
    std::size_t max_samples_;
    FivePointWindow window_;
    std::vector<double> given_, exchanged_;  // |residual| per judged sample [m/s^2]
    mutable std::vector<double> scratch_;    // for the medians
};

}  // namespace kneeimu
