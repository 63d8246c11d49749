// Axis signs and the zero (METHOD-NOTES "Axis signs"): relative sign from the joint-centre
// accelerations, global sign so that flexion is positive, the knee's range as further evidence.
#include <algorithm>
#include <cmath>
#include <utility>

#include "calibrate/steps.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::detail {
namespace {

using Eigen::Vector3d;

double circular_mean(const std::vector<double>& a) {
    double s = 0, c = 0;
    for (double x : a) {
        if (std::isfinite(x)) {
            s += std::sin(x);
            c += std::cos(x);
        }
    }
    return std::atan2(s, c);
}

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0.0;
    const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
}

// Centred moving sum window [a, b) of half-width `half` around k, clipped to [0, n).
std::pair<std::size_t, std::size_t> window(std::size_t k, std::size_t half, std::size_t n) {
    return {k >= half ? k - half : 0, std::min(n, k + half + 1)};
}

}  // namespace

// Olsson 2019: the shifted accelerations are one physical vector, so their components along the
// axis agree only when j1 and j2 point the same way. The components are low-passed first (centred
// moving average of lowpass_s over the contiguous recording): the wobble of the skin after each
// heel strike (10-20 Hz) shakes each sensor on its own and drowned the common signal in
// simulation (issue 12: one axis flipped in about half of the walks).
double decide_relative_sign(const AlignedSegment& seg, const Motion& mo, const Vector3d& o1, const Vector3d& o2,
                            const Vector3d& j1, Vector3d& j2, double lowpass_s) {
    const std::size_t n = seg.size();
    std::vector<double> p1(n, 0.0), p2(n, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
        p1[k] = (seg.thigh_acc_m_s2[k] - gamma_matrix(mo.gyr1[k], mo.dg1[k]) * o1).dot(j1);
        p2[k] = (seg.shank_acc_m_s2[k] - gamma_matrix(mo.gyr2[k], mo.dg2[k]) * o2).dot(j2);
    }
    const auto half = static_cast<std::size_t>(std::max(0.0, std::round(0.5 * lowpass_s * seg.rate_hz)));
    auto smooth = [&](const std::vector<double>& x) {
        std::vector<double> c(n + 1, 0.0), y(n);
        for (std::size_t k = 0; k < n; ++k) c[k + 1] = c[k] + x[k];
        for (std::size_t k = 0; k < n; ++k) {
            const auto [a, b] = window(k, half, n);
            y[k] = (c[b] - c[a]) / static_cast<double>(b - a);
        }
        return y;
    };
    const auto q1 = smooth(p1), q2 = smooth(p2);
    double same = 0, flipped = 0, s11 = 0, s22 = 0, s12 = 0;
    for (std::size_t k : mo.moving) {
        same += (q1[k] - q2[k]) * (q1[k] - q2[k]);
        flipped += (q1[k] + q2[k]) * (q1[k] + q2[k]);
        s11 += q1[k] * q1[k];
        s22 += q2[k] * q2[k];
        s12 += q1[k] * q2[k];
    }
    if (flipped < same) {
        j2 = -j2;
        s12 = -s12;
    }
    return s12 / std::sqrt(std::max(1e-300, s11 * s22));
}

void resolve_axis_signs(const AlignedSegment& seg, const Motion& mo, const ZeroPose& zero,
                        const CalibrationOptions& opt, const std::string& where, Calibration& cal) {
    const std::size_t n = seg.size();
    auto& q = cal.quality;
    // Raw accelerometer angles of samples [from, to) under calibration c.
    auto raw_angles = [&](const Calibration& c, std::size_t from, std::size_t to) {
        const JointPlanes planes = JointPlanes::from(c.j_thigh, c.j_shank);
        std::vector<double> out;
        for (std::size_t k = from; k < to; ++k) {
            out.push_back(raw_acc_angle_rad(c, planes, seg.thigh_acc_m_s2[k], mo.gyr1[k], mo.dg1[k],
                                            seg.shank_acc_m_s2[k], mo.gyr2[k], mo.dg2[k], opt.min_plane_fraction));
        }
        return out;
    };
    // Zero, from the raw accelerometer angles of the zero period (still: no rotation terms).
    auto zero_of = [&](const Calibration& c) { return circular_mean(raw_angles(c, zero.z0, zero.z1)); };
    cal.zero_offset_rad = zero_of(cal);
    if (!std::isfinite(cal.zero_offset_rad)) {
        throw Error(where, "the accelerometer angle is undefined throughout the zero period "
                           "(knee axis vertical?): give another --zero period");
    }

    // Global sign: flexion positive. A knee bends far one way and hyperextends little.
    // The knee's range over the recording under a sign choice: 2nd and 98th percentile [rad].
    // The accelerometer angle is smoothed first (centred circular mean over range_smoothing_s):
    // skin wobble after heel strikes puts tens of degrees of spikes on it (realistic simulation:
    // the unsmoothed 2nd percentile read 16 deg beyond straight on correct calibrations).
    const auto half = static_cast<std::size_t>(std::round(0.5 * opt.range_smoothing_s * seg.rate_hz));
    auto range_of = [&](const Calibration& c) {
        const auto raw = raw_angles(c, 0, n);
        std::vector<double> cs(n + 1, 0.0), sn(n + 1, 0.0), cnt(n + 1, 0.0);
        for (std::size_t k = 0; k < n; ++k) {
            const bool ok = std::isfinite(raw[k]);
            const double a = ok ? wrap_pi(raw[k] - c.zero_offset_rad) : 0.0;
            cs[k + 1] = cs[k] + (ok ? std::cos(a) : 0.0);
            sn[k + 1] = sn[k] + (ok ? std::sin(a) : 0.0);
            cnt[k + 1] = cnt[k] + (ok ? 1.0 : 0.0);
        }
        std::vector<double> rel;
        for (std::size_t k = 0; k < n; ++k) {
            const auto [a, b] = window(k, half, n);
            if (cnt[b] - cnt[a] > 0) rel.push_back(std::atan2(sn[b] - sn[a], cs[b] - cs[a]));
        }
        return std::make_pair(percentile(rel, 0.02), percentile(rel, 0.98));
    };
    // Flips both axes where the knee bends the other way; returns the range with the sign chosen.
    auto flexion_positive = [&](Calibration& c) {
        auto r = range_of(c);
        if (-r.first > r.second) {
            c.j_thigh = -c.j_thigh;
            c.j_shank = -c.j_shank;
            c.zero_offset_rad = zero_of(c);
            r = range_of(c);
        }
        return r;
    };
    auto [lo, hi] = flexion_positive(cal);
    q.flexion_p02_deg = lo * kDegPerRad;
    q.flexion_p98_deg = hi * kDegPerRad;
    q.zero_pose_flexion_deg =
        zero_pose_geometric_flexion_rad(cal, cal.zero_offset_rad, opt.min_upright_offset_m) * kDegPerRad;
    // Weak acceleration evidence for the relative sign (real gait: little acceleration along the
    // knee axis) is confirmed by the knee's range: with j2 the other way round the "knee angle"
    // is thigh plus shank rotation, which swings far to both sides of the zero pose.
    q.relative_sign_confirmed = q.sign_agreement >= opt.min_sign_agreement;
    if (q.relative_sign_confirmed) return;
    // The knee's range decides where exactly one sign gives a plausible knee (at most
    // max_hyperextension_deg beyond straight) and the other swings more than twice that far.
    Calibration other = cal;
    other.j_shank = -other.j_shank;
    other.zero_offset_rad = zero_of(other);
    const auto [olo, ohi] = flexion_positive(other);
    const double lim = opt.max_hyperextension_deg * kRadPerDeg;
    const bool this_plausible = -lo <= lim, other_plausible = -olo <= lim;
    if (this_plausible && -olo > 2 * lim) {
        q.relative_sign_confirmed = true;
    } else if (other_plausible && -lo > 2 * lim) {
        cal = other;
        cal.quality.flexion_p02_deg = olo * kDegPerRad;
        cal.quality.flexion_p98_deg = ohi * kDegPerRad;
        cal.quality.relative_sign_confirmed = true;
        cal.quality.relative_sign_from_range = true;
    }
}

}  // namespace kneeimu::detail
