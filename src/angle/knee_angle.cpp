#include "kneeimu/angle.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "calibrate/derivative.hpp"
#include "calibrate/plane_angle.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

KneeAngleEstimator::KneeAngleEstimator(const Calibration& calibration, double rate_hz,
                                       const KneeAngleParams& params)
    : cal_(calibration),
      planes_(JointPlanes::from(calibration.j_thigh, calibration.j_shank)),
      params_(params),
      rate_hz_(rate_hz),
      dt_s_(1.0 / rate_hz),
      incl1_(rate_hz > 0 ? rate_hz : 1.0, params.inclination),
      incl2_(rate_hz > 0 ? rate_hz : 1.0, params.inclination) {
    if (!(rate_hz > 0) || !std::isfinite(rate_hz)) {
        throw Error("", fmt::format("sample rate must be positive, got {}", rate_hz));
    }
    if (!(params.fusion_time_constant_s >= 0) || !std::isfinite(params.fusion_time_constant_s)) {
        throw Error("", fmt::format("fusion time constant must be >= 0 s, got {}", params.fusion_time_constant_s));
    }
    gain_ = dt_s_ / (params.fusion_time_constant_s + dt_s_);
    bias_gain_ = dt_s_ / (params.bias_time_constant_s + dt_s_);
    reset();
}

void KneeAngleEstimator::reset() { state_ = KneeAngleState{}; }

namespace {

// Components of v in the joint plane (x, y); false where v lies within the plane fraction of the
// axis (its angle there is undefined).
bool plane_components(const Eigen::Vector3d& v, const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                      double min_fraction, double& u, double& w) {
    u = v.dot(x);
    w = v.dot(y);
    const double len2 = v.squaredNorm();
    return len2 > 0 && detail::in_joint_plane(u, w, len2, min_fraction);
}

}  // namespace

KneeAngleSample KneeAngleEstimator::update(const Eigen::Vector3d& acc1, const Eigen::Vector3d& gyr1,
                                           const Eigen::Vector3d& acc2, const Eigen::Vector3d& gyr2,
                                           std::uint8_t flags_in) {
    KneeAngleState& s = state_;
    KneeAngleSample out;
    out.flags = flags_in;

    // Angular acceleration for the tangential term, causal so that live output has no delay.
    Eigen::Vector3d dg1 = Eigen::Vector3d::Zero(), dg2 = Eigen::Vector3d::Zero();
    if (s.samples >= 2) {
        dg1 = detail::derivative_backward(gyr1, s.prev_gyr1[0], s.prev_gyr1[1], rate_hz_);
        dg2 = detail::derivative_backward(gyr2, s.prev_gyr2[0], s.prev_gyr2[1], rate_hz_);
    } else if (s.samples == 1) {
        dg1 = (gyr1 - s.prev_gyr1[0]) * rate_hz_;
        dg2 = (gyr2 - s.prev_gyr2[0]) * rate_hz_;
    }

    const double raw = raw_acc_angle_rad(cal_, planes_, acc1, gyr1, dg1, acc2, gyr2, dg2,
                                         params_.min_plane_fraction);
    const double acc = std::isfinite(raw) ? wrap_pi(raw - cal_.zero_offset_rad)
                                          : std::numeric_limits<double>::quiet_NaN();
    out.acc_rad = acc;
    if (!std::isfinite(acc)) out.flags |= kFlagAccUndefined;
    // The segments' inclinations, from the gyroscopes less the biases learned at rest; their angle
    // in the joint planes is the knee angle as the accelerometer angle's is (the common vector is
    // gravity instead of the joint centre's acceleration).
    double incl = std::numeric_limits<double>::quiet_NaN();
    if (params_.correction != AngleCorrection::Accelerometer) {
        incl1_.set_state(s.incl_thigh);
        incl2_.set_state(s.incl_shank);
        const Eigen::Vector3d& up1 = incl1_.update(gyr1 - s.gyr1_bias_rad_s, acc1);
        const Eigen::Vector3d& up2 = incl2_.update(gyr2 - s.gyr2_bias_rad_s, acc2);
        s.incl_thigh = incl1_.state();
        s.incl_shank = incl2_.state();
        double u1 = 0, w1 = 0, u2 = 0, w2 = 0;
        if (plane_components(up1, planes_.x1, planes_.y1, params_.min_plane_fraction, u1, w1) &&
            plane_components(up2, planes_.x2, planes_.y2, params_.min_plane_fraction, u2, w2)) {
            incl = wrap_pi(detail::angle_difference_rad(u1, w1, u2, w2) - cal_.zero_offset_rad);
        }
    }
    out.incl_rad = incl;
    double target = acc;  // AngleCorrection::Accelerometer
    if (params_.correction == AngleCorrection::Inclination) {
        target = incl;
    } else if (params_.correction == AngleCorrection::Reliability) {
        const Eigen::Vector3d s1 = acc1 - gyr1.cross(gyr1.cross(cal_.o_thigh_m)) - dg1.cross(cal_.o_thigh_m);
        const Eigen::Vector3d s2 = acc2 - gyr2.cross(gyr2.cross(cal_.o_shank_m)) - dg2.cross(cal_.o_shank_m);
        const bool acc_reliable = std::abs(s1.norm() - kNominalGravity_m_s2) < params_.reliable_acc_dev_m_s2 &&
                                  std::abs(s2.norm() - kNominalGravity_m_s2) < params_.reliable_acc_dev_m_s2;
        target = acc_reliable && std::isfinite(acc) ? acc : incl;
    }

    // Gyroscope increment (Eq. 4.8, trapezoidal).
    const double rate1 = gyr1.dot(cal_.j_thigh), rate2 = gyr2.dot(cal_.j_shank);
    const double flex_rate = rate1 - rate2;

    // While both segments are still the knee angle cannot change: what the gyroscopes report
    // about the axis is bias. Averaged (1/k, then exponential) and removed from the fused angle.
    if (params_.estimate_bias) {
        const double g0 = kNominalGravity_m_s2;
        const bool still = gyr1.norm() < params_.still_gyr_rad_s && gyr2.norm() < params_.still_gyr_rad_s &&
                           std::abs(acc1.norm() - g0) < params_.still_acc_dev_m_s2 &&
                           std::abs(acc2.norm() - g0) < params_.still_acc_dev_m_s2;
        s.still_samples = still ? s.still_samples + 1 : 0;
        if (static_cast<double>(s.still_samples) >= params_.still_min_s * rate_hz_) {
            const double k = static_cast<double>(++s.bias_samples);
            const double g = std::max(bias_gain_, 1.0 / k);
            s.flex_bias_rad_s += g * (flex_rate - s.flex_bias_rad_s);
            s.gyr1_bias_rad_s += g * (gyr1 - s.gyr1_bias_rad_s);
            s.gyr2_bias_rad_s += g * (gyr2 - s.gyr2_bias_rad_s);
        }
    }
    if (s.samples > 0) {
        const double step = 0.5 * (flex_rate + s.last_rate_rad_s.z()) * dt_s_;
        s.fused_rad += step - s.flex_bias_rad_s * dt_s_;
        s.gyr_rad += step;
    }

    if (std::isfinite(target)) {
        // Until tau has passed, average the accelerometer angles seen so far (gain 1/k): the
        // start value is then not one noisy sample. Wrapped difference: never unwrap.
        const double k = static_cast<double>(s.acc_samples + 1);
        const double g = std::max(gain_, 1.0 / k);
        const double correction = g * wrap_pi(target - s.fused_rad);
        s.fused_rad += correction;
        if (s.acc_samples == 0) s.gyr_rad = s.fused_rad;
        ++s.acc_samples;
    }

    s.prev_gyr1[1] = s.prev_gyr1[0];
    s.prev_gyr1[0] = gyr1;
    s.prev_gyr2[1] = s.prev_gyr2[0];
    s.prev_gyr2[0] = gyr2;
    s.last_rate_rad_s = Eigen::Vector3d(rate1, rate2, flex_rate);
    ++s.samples;

    out.target_rad = target;
    out.fused_rad = s.fused_rad;
    out.gyr_rad = s.gyr_rad;
    out.shank_rate_rad_s = rate2;
    return out;
}

std::vector<KneeAngleSample> estimate_angles(const AlignedSegment& seg, const Calibration& calibration,
                                             const KneeAngleParams& params) {
    KneeAngleEstimator est(calibration, seg.rate_hz, params);
    std::vector<KneeAngleSample> out;
    estimate_angles(seg, est, out);
    return out;
}

void estimate_angles(const AlignedSegment& seg, KneeAngleEstimator& estimator, std::vector<KneeAngleSample>& out) {
    out.clear();
    out.reserve(seg.size());
    for (std::size_t k = 0; k < seg.size(); ++k) {
        out.push_back(estimator.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k],
                                       seg.shank_gyr_rad_s[k], seg.flags[k]));
    }
}

}  // namespace kneeimu
