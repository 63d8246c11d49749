// Orientation-based knee angle: two 6D filters, the hinge's heading constraint, the relative
// rotation about the joint axis; fused with the accelerometer angle by its reliability.
#include "kneeimu/orientation_angle.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "calibrate/derivative.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double gain_of(double tau_s, double dt_s) { return dt_s / (tau_s + dt_s); }

// Pulls `angle` towards `target` with gain g (wrapped: never unwrap).
void pull(double& angle, double target, double g) {
    if (std::isfinite(target) && g > 0) angle += g * wrap_pi(target - angle);
}

}  // namespace

Quaterniond orientation_6d_step(const Quaterniond& q0, const Vector3d& gyr, const Vector3d& acc, double dt_s,
                                double gain, double max_acc_dev_m_s2, std::uint64_t& acc_samples) {
    Quaterniond q = q0;
    const double w = gyr.norm();
    if (acc_samples > 0 && w > 0) q = q * Quaterniond(Eigen::AngleAxisd(w * dt_s, gyr / w));
    const double a = acc.norm();
    if (!(a > 0) || std::abs(a - kNominalGravity_m_s2) > max_acc_dev_m_s2) return q.normalized();
    const Vector3d up_world = q * (acc / a);
    if (acc_samples == 0) {
        ++acc_samples;
        return Quaterniond::FromTwoVectors(up_world, Vector3d::UnitZ()) * q;
    }
    // Tilt towards "up": the rotation of the measured up onto the world's z, by the gain's share
    // (until tau has passed, 1/k: the start is the mean of the directions seen).
    const double g = std::max(gain, 1.0 / static_cast<double>(++acc_samples));
    const Vector3d axis = up_world.cross(Vector3d::UnitZ());
    const double s = axis.norm(), c = up_world.z();
    if (s > 1e-12) q = Quaterniond(Eigen::AngleAxisd(g * std::atan2(s, c), axis / s)) * q;
    return q.normalized();
}

Vector2d heading_mismatch(const Quaterniond& q1, const Vector3d& j1, const Quaterniond& q2, const Vector3d& j2) {
    const Vector3d a1 = q1 * j1, a2 = q2 * j2;
    // (h1 conj(h2)) as complex numbers: angle = heading of h1 minus that of h2, length |h1| |h2|
    // (a vertical axis tells nothing about heading and weighs nothing).
    return {a1.x() * a2.x() + a1.y() * a2.y(), a1.y() * a2.x() - a1.x() * a2.y()};
}

OrientationAngleEstimator::OrientationAngleEstimator(const Calibration& calibration, double rate_hz,
                                                     const OrientationAngleParams& params)
    : cal_(calibration), planes_(JointPlanes::from(calibration.j_thigh, calibration.j_shank)), params_(params) {
    if (!(rate_hz > 0) || !std::isfinite(rate_hz)) throw Error("", fmt::format("sample rate must be positive, got {}", rate_hz));
    for (double tau : {params.acc_time_constant_s, params.heading_time_constant_s, params.acc_fusion_time_constant_s,
                       params.orientation_fusion_time_constant_s}) {
        if (!(tau >= 0) || !std::isfinite(tau)) throw Error("", fmt::format("time constant must be >= 0 s, got {}", tau));
    }
    rate_hz_ = rate_hz;
    dt_s_ = 1.0 / rate_hz;
    incl_gain_ = gain_of(params.acc_time_constant_s, dt_s_);
    heading_gain_ = gain_of(params.heading_time_constant_s, dt_s_);
    acc_gain_ = gain_of(params.acc_fusion_time_constant_s, dt_s_);
    orient_gain_ = gain_of(params.orientation_fusion_time_constant_s, dt_s_);
    for (auto* v : {&state_.prev_gyr1[0], &state_.prev_gyr1[1], &state_.prev_gyr2[0], &state_.prev_gyr2[1]}) v->setZero();
}

double OrientationAngleEstimator::orientation_angle(const Vector3d& gyr1, const Vector3d& acc1, const Vector3d& gyr2,
                                                    const Vector3d& acc2, OrientationAngleSample& out) {
    auto& s = state_;
    s.q_thigh = orientation_6d_step(s.q_thigh, gyr1, acc1, dt_s_, incl_gain_, params_.max_acc_dev_m_s2, s.acc_thigh);
    s.q_shank = orientation_6d_step(s.q_shank, gyr2, acc2, dt_s_, incl_gain_, params_.max_acc_dev_m_s2, s.acc_shank);
    if (s.acc_thigh == 0 || s.acc_shank == 0) return kNaN;
    const Vector2d m = heading_mismatch(s.q_thigh, cal_.j_thigh, s.q_shank, cal_.j_shank);
    const double g = std::max(heading_gain_, 1.0 / static_cast<double>(++s.heading_samples));
    s.heading_sum += g * (m - s.heading_sum);
    const double delta = std::atan2(s.heading_sum.y(), s.heading_sum.x());
    out.heading_offset_rad = delta;
    // Relative rotation shank -> thigh with the shank's world turned into the thigh's; the knee
    // angle is where it takes the shank plane's x axis in the thigh's joint plane, with the sign
    // and zero of the accelerometer angle (raw = -that angle, raw_acc_angle_rad's convention).
    const Quaterniond rel = s.q_thigh.conjugate() * Quaterniond(Eigen::AngleAxisd(delta, Vector3d::UnitZ())) * s.q_shank;
    const Vector3d x = rel * planes_.x2;
    const double u = x.dot(planes_.x1), v = x.dot(planes_.y1);
    if (!(std::hypot(u, v) >= params_.min_plane_fraction)) return kNaN;
    return wrap_pi(-std::atan2(v, u) - cal_.zero_offset_rad);
}

OrientationAngleSample OrientationAngleEstimator::update(const Vector3d& acc1, const Vector3d& gyr1, const Vector3d& acc2,
                                                         const Vector3d& gyr2) {
    auto& s = state_;
    OrientationAngleSample out;
    Vector3d dg1 = Vector3d::Zero(), dg2 = Vector3d::Zero();
    if (s.samples >= 2) {
        dg1 = detail::derivative_backward(gyr1, s.prev_gyr1[0], s.prev_gyr1[1], rate_hz_);
        dg2 = detail::derivative_backward(gyr2, s.prev_gyr2[0], s.prev_gyr2[1], rate_hz_);
    }
    const double raw = raw_acc_angle_rad(cal_, planes_, acc1, gyr1, dg1, acc2, gyr2, dg2, params_.min_plane_fraction);
    out.acc_rad = std::isfinite(raw) ? wrap_pi(raw - cal_.zero_offset_rad) : kNaN;
    // The accelerometer constraint: both shifted accelerations are one vector, so their lengths
    // agree; where they do not (impacts, skin motion), the angle between them is unreliable too.
    const Vector3d s1 = acc1 - gyr1.cross(gyr1.cross(cal_.o_thigh_m)) - dg1.cross(cal_.o_thigh_m);
    const Vector3d s2 = acc2 - gyr2.cross(gyr2.cross(cal_.o_shank_m)) - dg2.cross(cal_.o_shank_m);
    const double r = (s1.norm() - s2.norm()) / params_.acc_residual_scale_m_s2;
    out.acc_weight = std::isfinite(out.acc_rad) ? 1.0 / (1.0 + r * r) : 0.0;
    out.orientation_rad = orientation_angle(gyr1, acc1, gyr2, acc2, out);

    const double flex_rate = gyr1.dot(cal_.j_thigh) - gyr2.dot(cal_.j_shank);
    if (s.corrections == 0) {
        // The start: the first defined angle, the orientation's if the accelerometer's is not.
        const double start = std::isfinite(out.acc_rad) ? out.acc_rad : out.orientation_rad;
        if (std::isfinite(start)) s.fused_rad = start, ++s.corrections;
    } else {
        s.fused_rad += 0.5 * (flex_rate + s.last_flex_rate_rad_s) * dt_s_;
        if (params_.fusion != OrientationFusion::Orientation) pull(s.fused_rad, out.acc_rad, acc_gain_ * out.acc_weight);
        if (params_.fusion == OrientationFusion::Fused) pull(s.fused_rad, out.orientation_rad, orient_gain_);
    }
    out.fused_rad = params_.fusion == OrientationFusion::Orientation ? out.orientation_rad : s.fused_rad;
    s.prev_gyr1[1] = s.prev_gyr1[0];
    s.prev_gyr1[0] = gyr1;
    s.prev_gyr2[1] = s.prev_gyr2[0];
    s.prev_gyr2[0] = gyr2;
    s.last_flex_rate_rad_s = flex_rate;
    ++s.samples;
    return out;
}

std::vector<OrientationAngleSample> estimate_orientation_angles(const AlignedSegment& seg, const Calibration& calibration,
                                                                const OrientationAngleParams& params) {
    OrientationAngleEstimator est(calibration, seg.rate_hz, params);
    std::vector<OrientationAngleSample> out;
    out.reserve(seg.size());
    for (std::size_t k = 0; k < seg.size(); ++k) {
        out.push_back(est.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k], seg.shank_gyr_rad_s[k]));
    }
    return out;
}

}  // namespace kneeimu
