// Angle stage: the knee flexion angle, sample by sample (thesis 4.6), live and offline alike.
//
// In the style of VQF: a parameters struct, a state struct, an estimator with a per-sample
// update(), and a batch call built on that same update(), so offline and live give identical
// output.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/inclination.hpp"

namespace kneeimu {

/// What pulls the gyroscope angle towards the truth (issue 13.2).
enum class AngleCorrection {
    /// The accelerometer angle: the shifted accelerations of both sensors in their joint planes
    /// (thesis 4.6.2). Instantaneous, but every acceleration error of a sample enters it.
    Accelerometer,
    /// The angle between the two segments' inclinations (InclinationFilter: gyroscope strapdown
    /// pulled towards the accelerometer over seconds) in their joint planes: a hinge needs no
    /// heading, the common vector is gravity. Smooth; errs where a segment accelerates for long.
    Inclination,
    /// Per sample the more reliable of the two: the accelerometer angle where both shifted
    /// accelerations are within reliable_acc_dev_m_s2 of gravity's magnitude, else the inclination.
    Reliability,
};

struct KneeAngleParams {
    /// Time constant of the complementary filter that pulls the gyroscope angle towards the
    /// accelerometer angle [s]. Per-sample gain = dt / (tau + dt), so it behaves the same at any
    /// rate (thesis Eq. 4.12 with lambda = 0.01 at 100 Hz is tau ~ 1 s). Default chosen with the
    /// accuracy benchmark (bench/bench_accuracy): see README.
    double fusion_time_constant_s = 0.5;
    /// The accelerometer angle counts as undefined (and the gyroscope alone carries the angle,
    /// flag kFlagAccUndefined): see kDefaultMinPlaneFraction [-].
    double min_plane_fraction = kDefaultMinPlaneFraction;
    /// Estimate the gyroscope bias of the flexion rate while both segments are still (the knee
    /// angle cannot change then) and remove it from the fused angle [-].
    bool estimate_bias = true;
    double still_gyr_rad_s = 0.05;      ///< "still": |gyr| of both sensors below this [rad/s]
    double still_acc_dev_m_s2 = 0.5;    ///< "still": | |acc| - 9.81 | of both below this [m/s^2]
    double still_min_s = 0.5;           ///< still this long before the bias is learned [s]
    double bias_time_constant_s = 4.0;  ///< averaging time of the bias estimate [s]
    AngleCorrection correction = AngleCorrection::Accelerometer;
    InclinationParams inclination;        ///< the segments' inclination filters
    double reliable_acc_dev_m_s2 = 1.0;   ///< Reliability: | |shifted acc| - g | below this [m/s^2]
    /// Zero-phase (offline) fusion only: the backward pass runs over blocks of this length...
    double zero_phase_block_s = 60.0;
    /// ...each started this many fusion time constants beyond the block's end, where the backward
    /// filter's start value has decayed to (1 - dt/(tau+dt))^(n) ~ e^-20 of itself: the blocks
    /// then give the whole recording's backward pass, and the memory is bounded by block + overlap
    /// [time constants].
    double zero_phase_overlap_tau = 20.0;
};

/// One output sample.
struct KneeAngleSample {
    double fused_rad = 0.0;  ///< knee flexion, fused [rad] (flexion positive, 0 = straight)
    double target_rad = 0.0; ///< the angle the fusion was pulled towards at this sample [rad], NaN: none
    double gyr_rad = 0.0;    ///< gyroscope-only angle from the same start value [rad]
    double acc_rad = 0.0;    ///< accelerometer-only angle [rad], NaN where undefined
    double incl_rad = 0.0;   ///< inclination angle [rad] (AngleCorrection::Inclination), NaN where undefined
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
    /// Gyroscope biases learned while both segments are still (as flex_bias_rad_s) [rad/s].
    Eigen::Vector3d gyr1_bias_rad_s = Eigen::Vector3d::Zero(), gyr2_bias_rad_s = Eigen::Vector3d::Zero();
    InclinationState incl_thigh, incl_shank;  ///< the segments' inclination filters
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
    double rate_hz() const { return rate_hz_; }

private:
    Calibration cal_;
    JointPlanes planes_;
    KneeAngleParams params_;
    double rate_hz_, dt_s_, gain_, bias_gain_;
    InclinationFilter incl1_, incl2_;
    KneeAngleState state_;
};

/// The offline estimate (the default for recorded trials): the causal complementary filter run
/// forwards (KneeAngleEstimator, sample by sample), the same filter run backwards in time over the
/// same gyroscope increments and accelerometer angles, and the two averaged (wrapped). The
/// accelerometer angle's errors are low-passed without phase lag and the gyroscope bias' lag of
/// the forward filter (-b tau) cancels the backward one's (+b tau). gyr_rad, acc_rad,
/// shank_rate_rad_s and flags are the forward filter's. Memory is bounded: samples are handed out
/// in blocks of zero_phase_block_s, delayed by at most block + overlap (24 h need no more RAM than
/// 1 min). `update` appends the samples that are final to `out`; `finish` the rest.
class ZeroPhaseKneeAngleEstimator {
public:
    ZeroPhaseKneeAngleEstimator(const Calibration& calibration, double rate_hz, const KneeAngleParams& params = {});
    void update(const Eigen::Vector3d& thigh_acc_m_s2, const Eigen::Vector3d& thigh_gyr_rad_s,
                const Eigen::Vector3d& shank_acc_m_s2, const Eigen::Vector3d& shank_gyr_rad_s, std::uint8_t flags_in,
                std::vector<KneeAngleSample>& out);
    void finish(std::vector<KneeAngleSample>& out);
    /// Most samples held before they are handed out (block + overlap) [samples].
    std::size_t max_delay_samples() const { return block_ + overlap_; }

private:
    struct Held {
        KneeAngleSample forward;
        double step_rad = 0.0;  ///< the forward filter's gyroscope increment into this sample [rad]
    };
    void backward_pass(std::size_t emit, std::vector<KneeAngleSample>& out);
    KneeAngleEstimator forward_;
    double gain_;
    std::size_t block_, overlap_;
    std::deque<Held> held_;
};

/// Zero-phase offline estimate of a whole segment (ZeroPhaseKneeAngleEstimator).
std::vector<KneeAngleSample> estimate_angles_zero_phase(const AlignedSegment& seg, const Calibration& calibration,
                                                        const KneeAngleParams& params = {});

/// The causal batch path, = the live stream: runs a fresh KneeAngleEstimator over every sample of the segment.
std::vector<KneeAngleSample> estimate_angles(const AlignedSegment& seg, const Calibration& calibration,
                                             const KneeAngleParams& params = {});

/// The same with the caller's estimator, which keeps its state: the chunks of a streamed
/// recording (AlignStream) continue where the last one ended. `out` is overwritten.
void estimate_angles(const AlignedSegment& seg, KneeAngleEstimator& estimator, std::vector<KneeAngleSample>& out);

}  // namespace kneeimu
