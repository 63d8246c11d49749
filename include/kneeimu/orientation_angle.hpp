// Orientation-based knee angle (issue 13.2): each segment's orientation from a drift-free 6D
// filter (gyroscope strapdown, inclination pulled towards the accelerometer as in VQF, Laidig &
// Seel 2023), the heading offset between thigh and shank from the hinge constraint (both segments
// see the joint axis as one direction in the world: Laidig et al. 2017, the 1D joint case), and
// the knee angle as the relative rotation about the joint axis. Fused per sample with the
// accelerometer angle by how reliable that one is at that moment. One update() per sample; the
// batch call runs the same update(), so live and offline are identical.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"

namespace kneeimu {

/// What the orientation estimator outputs as its fused angle.
enum class OrientationFusion {
    /// The orientation angle alone (drift-free by the 6D filters and the heading estimate).
    Orientation,
    /// Gyroscope angle pulled towards the accelerometer angle (weight by its reliability) and
    /// towards the orientation angle (constant weight).
    Fused,
    /// Gyroscope angle pulled towards the accelerometer angle only, weighted per sample by its
    /// reliability (the accelerometer-constraint residual): no orientation.
    WeightedAccelerometer,
};

struct OrientationAngleParams {
    /// The 6D filters' inclination follows the accelerometer with this time constant (VQF's
    /// tauAcc default) [s]; samples with | |acc| - g | above max_acc_dev_m_s2 do not correct it.
    double acc_time_constant_s = 3.0;
    double max_acc_dev_m_s2 = 4.0;
    /// The heading offset between the two filters is the weighted mean of the per-sample hinge
    /// mismatch over this time constant (the 6D filters' headings drift only by gyroscope bias) [s].
    double heading_time_constant_s = 5.0;
    OrientationFusion fusion = OrientationFusion::Fused;
    /// Time constant of the pull towards the accelerometer angle at full reliability [s].
    double acc_fusion_time_constant_s = 0.5;
    /// Time constant of the pull towards the orientation angle [s].
    double orientation_fusion_time_constant_s = 2.0;
    /// Reliability of the accelerometer angle: 1 / (1 + (r / scale)^2), r = |a~1| - |a~2| the
    /// accelerometer-constraint residual of the shifted accelerations (0 for a rigid hinge) [m/s^2].
    double acc_residual_scale_m_s2 = 1.0;
    /// See kDefaultMinPlaneFraction [-].
    double min_plane_fraction = kDefaultMinPlaneFraction;
};

struct OrientationAngleSample {
    double fused_rad = 0.0;        ///< knee flexion as OrientationAngleParams::fusion says [rad]
    double orientation_rad = 0.0;  ///< orientation angle [rad], NaN before both filters started
    double acc_rad = 0.0;          ///< accelerometer angle [rad], NaN where undefined
    double acc_weight = 0.0;       ///< reliability of the accelerometer angle at this sample [0..1]
    double heading_offset_rad = 0.0;  ///< heading of the shank filter's world in the thigh's [rad]
};

/// Everything carried from one sample to the next.
struct OrientationAngleState {
    Eigen::Quaterniond q_thigh = Eigen::Quaterniond::Identity(), q_shank = Eigen::Quaterniond::Identity();
    std::uint64_t acc_thigh = 0, acc_shank = 0;  ///< accelerometer samples that corrected each filter
    Eigen::Vector2d heading_sum = Eigen::Vector2d::Zero();  ///< low-passed weighted (cos, sin) of the offset
    std::uint64_t heading_samples = 0;
    double fused_rad = 0.0;
    std::uint64_t samples = 0, corrections = 0;
    double last_flex_rate_rad_s = 0.0;
    Eigen::Vector3d prev_gyr1[2], prev_gyr2[2];
};

/// One segment's orientation (sensor to world, z up) from gyroscope and accelerometer: strapdown,
/// tilt pulled towards the accelerometer's "up" with gain dt / (tau + dt) (1/k at the start).
/// Heading is free (no magnetometer) and drifts with the gyroscope bias.
Eigen::Quaterniond orientation_6d_step(const Eigen::Quaterniond& q, const Eigen::Vector3d& gyr_rad_s,
                                       const Eigen::Vector3d& acc_m_s2, double dt_s, double gain,
                                       double max_acc_dev_m_s2, std::uint64_t& acc_samples);

/// Heading offset [rad] that turns the shank's world into the thigh's so that both see the joint
/// axis as one direction, from one sample: angle of h1 against h2, the horizontal parts of
/// q_thigh j_thigh and q_shank j_shank; returned with the weight |h1| |h2| as (w cos, w sin).
Eigen::Vector2d heading_mismatch(const Eigen::Quaterniond& q_thigh, const Eigen::Vector3d& j_thigh,
                                 const Eigen::Quaterniond& q_shank, const Eigen::Vector3d& j_shank);

class OrientationAngleEstimator {
public:
    OrientationAngleEstimator(const Calibration& calibration, double rate_hz, const OrientationAngleParams& params = {});
    OrientationAngleSample update(const Eigen::Vector3d& thigh_acc_m_s2, const Eigen::Vector3d& thigh_gyr_rad_s,
                                  const Eigen::Vector3d& shank_acc_m_s2, const Eigen::Vector3d& shank_gyr_rad_s);
    const OrientationAngleState& state() const { return state_; }
    void set_state(const OrientationAngleState& s) { state_ = s; }

private:
    double orientation_angle(const Eigen::Vector3d& gyr1, const Eigen::Vector3d& acc1, const Eigen::Vector3d& gyr2,
                             const Eigen::Vector3d& acc2, OrientationAngleSample& out);
    Calibration cal_;
    JointPlanes planes_;
    OrientationAngleParams params_;
    double rate_hz_, dt_s_, incl_gain_, heading_gain_, acc_gain_, orient_gain_;
    OrientationAngleState state_;
};

/// The batch path: a fresh estimator over every sample of the segment (= the live path).
std::vector<OrientationAngleSample> estimate_orientation_angles(const AlignedSegment& seg, const Calibration& calibration,
                                                                const OrientationAngleParams& params = {});

}  // namespace kneeimu
