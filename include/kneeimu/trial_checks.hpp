// Angle stage: a trial's physics, judged as its samples and angles pass, offline (TrialAngles:
// angle, batch) and live (the stream's angle writer). Five checks, each needing no threshold
// fitted to data: the accelerometers' scale against gravity (AccScaleCheck), the gyroscopes' scale
// against the accelerometers' angle (GyrScaleCheck), a flexion no knee reaches, thigh and shank
// paired at different instants (TimingCheck), and thigh and shank exchanged (RoleCheck, where
// device ids do not confirm the roles).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/acc_scale.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/gyr_scale_check.hpp"
#include "kneeimu/role_check.hpp"
#include "kneeimu/timing_check.hpp"

namespace kneeimu {

/// No knee reaches these: a fused flexion beyond them means the data does not fit the calibration
/// (a gyroscope in deg/s read as rad/s, a time column in ms read as s, other sensors), and every
/// angle of the trial is suspect. Wide on purpose: hyperextension stops near -20 deg and deep
/// flexion near 160 deg, so a strap that slipped or a knock does not reach them.
inline constexpr double kMinPlausibleFlexion_deg = -60.0, kMaxPlausibleFlexion_deg = 200.0;
/// Beyond straight for more than 2 % of a trial (its 2nd percentile below this, as the calibration's
/// own limit, CalibrationOptions::max_hyperextension_deg) is a warning, not an error: a knee can
/// hyperextend, but a sensor turned on its segment since the calibration (re-strapped, slipped)
/// shifts every angle by the turn, and reads so (15 deg about the knee axis: -15 deg standing) [deg].
inline constexpr double kTrialHyperextensionWarning_deg = -10.0;
/// Live: the checks are judged this often (and at once on a flexion beyond the bounds) [s].
inline constexpr double kLiveCheckInterval_s = 10.0;

class TrialChecks {
public:
    /// check_roles: judge thigh and shank against the calibration's joint centre (RoleCheck);
    /// check_timing: judge the instants they are paired at the same way (TimingCheck), and the
    /// gyroscopes' scale (GyrScaleCheck): both off with --force, as the data fitting the
    /// calibration as given.
    TrialChecks(const Calibration& calibration, double rate_hz, bool check_roles, bool check_timing);
    /// One segment (offline: a chunk) and its angles; continues: AlignedChunk::continues.
    void add(const AlignedSegment& segment, bool continues, std::span<const KneeAngleSample> angles);
    /// One live sample and its angle; true when the checks should be judged now (a flexion beyond
    /// the bounds, or kLiveCheckInterval_s since the last time).
    bool add(double time_s, const Eigen::Vector3d& thigh_acc_m_s2, const Eigen::Vector3d& thigh_gyr_rad_s,
             const Eigen::Vector3d& shank_acc_m_s2, const Eigen::Vector3d& shank_gyr_rad_s, std::uint8_t flags,
             bool restart, const KneeAngleSample& angle);
    /// The names in messages (a live stream has no files); add(segment) takes them from it.
    void sources(const SensorSource& thigh, const SensorSource& shank);
    /// The trial has ended: what was seen is all there is (TimingCheck::finish).
    void finish() {
        if (timing_) timing_->finish();
    }
    /// Throws the first Error of: accelerometer scale, gyroscope scale, flexion beyond the bounds (naming the
    /// thigh's file, the value and its time), then thigh and shank exchanged or paired at
    /// different instants (only on angles a knee can make: data beyond them fits no pairing),
    /// the one whose better fit has the lower residual first.
    void check() const;
    /// What the angles suggest but do not prove (a knee beyond straight for more than 2 % of the
    /// trial): one line each, for the caller to say beside the numbers.
    std::vector<std::string> warnings() const;

private:
    void extremes(double fused_rad, double time_s);
    /// The best shifted pairing fits better than the roles exchanged (both judged).
    bool instants_explain_better() const;
    AccScaleCheck acc_scale_;
    std::optional<GyrScaleCheck> gyr_scale_;
    std::optional<RoleCheck> roles_;
    std::optional<TimingCheck> timing_;
    double rate_hz_;
    double lowest_rad_ = 0.0, highest_rad_ = 0.0, lowest_t_s_ = 0.0, highest_t_s_ = 0.0;  // fused flexion
    std::string thigh_file_;
    // Fused flexion in kHistogramStep_deg bins over the plausible range, for its percentiles.
    static constexpr double kHistogramStep_deg = 0.5;
    static constexpr std::size_t kHistogramBins =
        static_cast<std::size_t>((kMaxPlausibleFlexion_deg - kMinPlausibleFlexion_deg) / kHistogramStep_deg) + 1;
    std::array<std::uint32_t, kHistogramBins> histogram_{};
    std::size_t histogram_samples_ = 0;
    std::size_t since_judged_ = 0;  // live samples since the last judgement
};

}  // namespace kneeimu
