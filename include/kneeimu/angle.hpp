// Angle stage: the knee flexion angle, sample by sample (thesis 4.6), live and offline alike.
//
// In the style of VQF: a parameters struct, a state struct, an estimator with a per-sample
// update(), and a batch call built on that same update(), so offline and live give identical
// output.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"

namespace kneeimu {

struct KneeAngleParams {
    /// Time constant of the complementary filter that pulls the gyroscope angle towards the
    /// accelerometer angle [s]. Per-sample gain = dt / (tau + dt), so it behaves the same at any
    /// rate (thesis Eq. 4.12 with lambda = 0.01 at 100 Hz is tau ~ 1 s). Default chosen with the
    /// accuracy benchmark (bench/bench_accuracy): see README.
    double fusion_time_constant_s = 0.5;
    /// The accelerometer angle counts as undefined (and the gyroscope alone carries the angle,
    /// flag kFlagAccUndefined) where the shifted acceleration's part in the joint plane is below
    /// this fraction of its length, i.e. within ~asin(0.2) = 11.5 deg of the axis [-].
    double min_plane_fraction = 0.2;
    /// Estimate the gyroscope bias of the flexion rate while both segments are still (the knee
    /// angle cannot change then) and remove it from the fused angle [-].
    bool estimate_bias = true;
    double still_gyr_rad_s = 0.05;      ///< "still": |gyr| of both sensors below this [rad/s]
    double still_acc_dev_m_s2 = 0.5;    ///< "still": | |acc| - 9.81 | of both below this [m/s^2]
    double still_min_s = 0.5;           ///< still this long before the bias is learned [s]
    double bias_time_constant_s = 4.0;  ///< averaging time of the bias estimate [s]
};

/// One output sample.
struct KneeAngleSample {
    double fused_rad = 0.0;  ///< knee flexion, fused [rad] (flexion positive, 0 = straight)
    double gyr_rad = 0.0;    ///< gyroscope-only angle from the same start value [rad]
    double acc_rad = 0.0;    ///< accelerometer-only angle [rad], NaN where undefined
    double shank_rate_rad_s = 0.0;  ///< shank angular rate about the joint axis, g2.j2 [rad/s]
    std::uint8_t flags = 0;  ///< SampleFlag bits: input flags plus kFlagAccUndefined
};

/// Everything the estimator carries from one sample to the next (save it to resume later).
struct KneeAngleState {
    double fused_rad = 0.0;
    double gyr_rad = 0.0;
    std::uint64_t samples = 0;       ///< samples seen since reset
    std::uint64_t acc_samples = 0;   ///< samples with a defined accelerometer angle
    std::uint64_t still_samples = 0; ///< consecutive still samples up to now
    std::uint64_t bias_samples = 0;  ///< samples that entered the bias estimate
    double flex_bias_rad_s = 0.0;    ///< estimated bias of the flexion rate g1.j1 - g2.j2 [rad/s]
    std::array<Eigen::Vector3d, 2> prev_gyr1{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  ///< last two thigh gyr [rad/s]
    std::array<Eigen::Vector3d, 2> prev_gyr2{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  ///< last two shank gyr [rad/s]
    Eigen::Vector3d last_rate_rad_s = Eigen::Vector3d::Zero();  ///< (g1.j1, g2.j2, flexion rate)
};

class KneeAngleEstimator {
public:
    KneeAngleEstimator(const Calibration& calibration, double rate_hz, const KneeAngleParams& params = {});

    /// Processes one aligned sample of both sensors and returns the angle at that instant.
    /// `flags_in` are the align stage's flags of this sample; they are passed through.
    KneeAngleSample update(const Eigen::Vector3d& thigh_acc_m_s2, const Eigen::Vector3d& thigh_gyr_rad_s,
                           const Eigen::Vector3d& shank_acc_m_s2, const Eigen::Vector3d& shank_gyr_rad_s,
                           std::uint8_t flags_in = 0);

    /// Forgets the past: the next sample starts from its accelerometer angle.
    void reset();
    const KneeAngleState& state() const { return state_; }
    void set_state(const KneeAngleState& s) { state_ = s; }
    const KneeAngleParams& params() const { return params_; }

private:
    Calibration cal_;
    JointPlanes planes_;
    KneeAngleParams params_;
    double rate_hz_, dt_s_, gain_, bias_gain_;
    KneeAngleState state_;
};

/// The batch path: runs a fresh KneeAngleEstimator over every sample of the segment.
std::vector<KneeAngleSample> estimate_angles(const AlignedSegment& seg, const Calibration& calibration,
                                             const KneeAngleParams& params = {});

/// The same with the caller's estimator, which keeps its state: the chunks of a streamed
/// recording (AlignStream) continue where the last one ended. `out` is overwritten.
void estimate_angles(const AlignedSegment& seg, KneeAngleEstimator& estimator, std::vector<KneeAngleSample>& out);

}  // namespace kneeimu
