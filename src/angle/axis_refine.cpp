// Joint axes from the relative orientation integrated from both gyroscopes (axis_refine.hpp).
// In the angle stage beside axis_select.cpp: it starts from a finished calibration.
#include "kneeimu/axis_refine.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// "Moving": either segment turns faster than this (CalibrationOptions::still_gyr_rad_s) [rad/s].
constexpr double kMovingGyr_rad_s = 0.15;
// Most samples entering the search (calibrate's max_fit_samples) [samples].
constexpr std::size_t kMaxSamples = 3000;
// Heading search: a coarse grid over the turn, then a fine one around its best [deg].
constexpr double kCoarseStep_deg = 2.0, kFineStep_deg = 0.1;

std::pair<std::size_t, std::size_t> zero_period(const AlignedSegment& seg, const Calibration& c) {
    std::size_t z0 = seg.size(), z1 = 0;
    for (std::size_t k = 0; k < seg.size(); ++k) {
        const double t = seg.time_s(k);
        if (t >= c.quality.zero_start_s - 1e-9 && t <= c.quality.zero_end_s + 1e-9) z0 = std::min(z0, k), z1 = k + 1;
    }
    if (z1 <= z0) throw Error("", "the calibration's zero period is not in this recording");
    return {z0, z1};
}

Vector3d mean_direction(const std::vector<Vector3d>& v, std::size_t from, std::size_t to) {
    Vector3d s = Vector3d::Zero();
    for (std::size_t k = from; k < to; ++k) s += v[k];
    return s.normalized();
}

// The moving samples after the zero pose: each sensor's orientation since then (D) and its rate.
struct Strapdown {
    std::vector<Matrix3d> D1, D2;
    std::vector<Vector3d> w1, w2;
};

Strapdown integrate(const AlignedSegment& seg, const Calibration& c, std::size_t z0) {
    const Vector3d b1 = c.quality.thigh_gyr_bias_rad_s, b2 = c.quality.shank_gyr_bias_rad_s;
    const double dt = 1.0 / seg.rate_hz;
    std::size_t moving = 0;
    for (std::size_t k = z0; k < seg.size(); ++k)
        moving += (seg.thigh_gyr_rad_s[k] - b1).norm() > kMovingGyr_rad_s || (seg.shank_gyr_rad_s[k] - b2).norm() > kMovingGyr_rad_s;
    const std::size_t step = std::max<std::size_t>(1, (moving + kMaxSamples - 1) / kMaxSamples);
    auto turn = [dt](const Vector3d& w) {
        const double n = w.norm();
        return n > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(n * dt, w / n)) : Eigen::Quaterniond::Identity();
    };
    Strapdown s;
    Eigen::Quaterniond q1 = Eigen::Quaterniond::Identity(), q2 = q1;
    std::size_t seen = 0;
    for (std::size_t k = z0; k < seg.size(); ++k) {
        const Vector3d w1 = seg.thigh_gyr_rad_s[k] - b1, w2 = seg.shank_gyr_rad_s[k] - b2;
        if ((w1.norm() > kMovingGyr_rad_s || w2.norm() > kMovingGyr_rad_s) && seen++ % step == 0) {
            s.D1.push_back(q1.toRotationMatrix());
            s.D2.push_back(q2.toRotationMatrix());
            s.w1.push_back(w1);
            s.w2.push_back(w2);
        }
        q1 = (q1 * turn(w1)).normalized();
        q2 = (q2 * turn(w2)).normalized();
    }
    return s;
}

struct HeadingScore {
    Matrix3d C;
    Vector3d j1;
    double fraction = -1.0;
};

// The relative angular velocity R w2 - w1 in the thigh frame under heading psi, and its first
// principal component.
HeadingScore score_heading(const Strapdown& s, const Matrix3d& C0, const Vector3d& up1, double psi) {
    HeadingScore h;
    h.C = Eigen::AngleAxisd(psi, up1).toRotationMatrix() * C0;
    Matrix3d M = Matrix3d::Zero();
    for (std::size_t i = 0; i < s.w1.size(); ++i) {
        const Vector3d w = s.D1[i].transpose() * (h.C * (s.D2[i] * s.w2[i])) - s.w1[i];
        M.noalias() += w * w.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Matrix3d> es(M);
    h.j1 = es.eigenvectors().col(2);
    h.fraction = M.trace() > 0 ? es.eigenvalues()(2) / M.trace() : 0.0;
    return h;
}

}  // namespace

RelativeAxisFit fit_relative_orientation_axes(const AlignedSegment& seg, const Calibration& base) {
    const auto [z0, z1] = zero_period(seg, base);
    const Vector3d up1 = mean_direction(seg.thigh_acc_m_s2, z0, z1), up2 = mean_direction(seg.shank_acc_m_s2, z0, z1);
    const Strapdown s = integrate(seg, base, z0);
    if (s.w1.size() < 10) throw Error("", "too little motion after the zero pose for the relative-orientation axes");
    const Matrix3d C0 = Eigen::Quaterniond::FromTwoVectors(up2, up1).toRotationMatrix();
    RelativeAxisFit best;
    best.hinge_fraction = -1.0;
    // Only headings that keep base's relative sign: psi + 180 deg turns j2 = C^T j1 the other way
    // and gives the sum of the segments' rotations instead of the knee's, as well concentrated.
    auto consider = [&](double psi) {
        const HeadingScore h = score_heading(s, C0, up1, psi);
        const Vector3d j1 = h.j1.dot(base.j_thigh) < 0 ? Vector3d(-h.j1) : h.j1;
        const Vector3d j2 = h.C.transpose() * j1;
        if (j2.dot(base.j_shank) <= 0 || h.fraction <= best.hinge_fraction) return;
        best = {j1, j2.normalized(), psi, h.fraction};
    };
    for (double d = -180.0; d < 180.0; d += kCoarseStep_deg) consider(d * kRadPerDeg);
    if (best.hinge_fraction < 0) throw Error("", "no relative heading keeps the calibration's axis signs");
    const double centre = best.heading_rad * kDegPerRad;
    for (double d = centre - kCoarseStep_deg; d <= centre + kCoarseStep_deg; d += kFineStep_deg) consider(d * kRadPerDeg);
    return best;
}

Calibration calibration_with_axes(const AlignedSegment& seg, const Calibration& base, const Vector3d& j_thigh,
                                  const Vector3d& j_shank, const Vector3d& o_thigh_m, const Vector3d& o_shank_m) {
    Calibration c = base;
    c.j_thigh = j_thigh.normalized() * (j_thigh.dot(base.j_thigh) < 0 ? -1.0 : 1.0);
    c.j_shank = j_shank.normalized() * (j_shank.dot(base.j_shank) < 0 ? -1.0 : 1.0);
    const double shift = 0.5 * (o_thigh_m.dot(c.j_thigh) + o_shank_m.dot(c.j_shank));
    c.o_thigh_m = o_thigh_m - shift * c.j_thigh;
    c.o_shank_m = o_shank_m - shift * c.j_shank;
    // The zero period is still: its raw accelerometer angles need no rotation terms.
    const auto [z0, z1] = zero_period(seg, base);
    const JointPlanes planes = JointPlanes::from(c.j_thigh, c.j_shank);
    const Vector3d none = Vector3d::Zero();
    double sn = 0, cs = 0;
    for (std::size_t k = z0; k < z1; ++k) {
        const double a = raw_acc_angle_rad(c, planes, seg.thigh_acc_m_s2[k], none, none, seg.shank_acc_m_s2[k], none, none,
                                           kDefaultMinPlaneFraction);
        if (std::isfinite(a)) sn += std::sin(a), cs += std::cos(a);
    }
    if (sn == 0 && cs == 0) throw Error("", "the accelerometer angle is undefined throughout the zero period");
    c.zero_offset_rad = std::atan2(sn, cs);
    return c;
}

Calibration calibrate_relative_orientation(const AlignedSegment& seg, const CalibrationOptions& options,
                                           std::vector<std::string> sources) {
    const Calibration base = calibrate(seg, options, std::move(sources));
    const RelativeAxisFit f = fit_relative_orientation_axes(seg, base);
    return calibration_with_axes(seg, base, f.j_thigh, f.j_shank, base.o_thigh_m, base.o_shank_m);
}

}  // namespace kneeimu
