// Joint axis and position identification (Seel et al. 2012; thesis 4.5) and the angle zero:
// calibrate() runs the named steps of steps.hpp in order.
#include "kneeimu/acc_scale.hpp"
#include "kneeimu/calibration.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "calibrate/derivative.hpp"
#include "calibrate/olsson_module.hpp"
#include "calibrate/steps.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace detail {

using Eigen::Vector3d;

namespace {

// Fewest seconds of motion the fits are attempted on at all (below, calibrate() throws; the
// refusal threshold CalibrationOptions::min_motion_s judges what is fitted) [s].
constexpr double kMinFitMotion_s = 0.5;
// The axis fit needs at least this many samples whatever the rate [samples].
constexpr std::size_t kMinFitSamples = 10;

double tilt_deg(const Vector3d& j, const Vector3d& up) {
    return std::asin(std::min(1.0, std::abs(j.normalized().dot(up.normalized())))) * kDegPerRad;
}

// The still, straight-leg period [z0, z1) that defines 0 deg: given, or the first still run.
std::pair<std::size_t, std::size_t> find_zero(const AlignedSegment& seg, const CalibrationOptions& opt,
                                              const std::string& where) {
    const std::size_t n = seg.size();
    const double rate = seg.rate_hz;
    if (opt.zero_s) {
        const auto [t0, t1] = *opt.zero_s;
        const double first = seg.time_s(0), last = seg.time_s(n - 1);
        if (!(t1 > t0) || t0 < first - 1e-9 || t1 > last + 1e-9) {
            throw Error(where, fmt::format("--zero {}:{} is not a time range inside the recording "
                                           "({:.2f} s to {:.2f} s)", t0, t1, first, last));
        }
        const auto z0 = static_cast<std::size_t>(std::ceil((t0 - seg.t0_s) * rate - 1e-9));
        const auto z1 = std::min(n, static_cast<std::size_t>(std::floor((t1 - seg.t0_s) * rate + 1e-9)) + 1);
        if (z1 <= z0) throw Error(where, "the --zero period holds no samples");
        return {z0, z1};
    }
    auto still = [&](std::size_t k) { return is_still(seg, k, opt); };
    const auto need = static_cast<std::size_t>(std::ceil(opt.min_still_s * rate));
    const auto search_end = std::min(n, static_cast<std::size_t>(opt.zero_search_s * rate));
    for (std::size_t k = 0; k < search_end; ++k) {
        if (!still(k)) continue;
        std::size_t e = k;
        while (e < n && still(e)) ++e;
        if (e - k >= need) return {k, e};
        k = e;
    }
    throw Error(where, fmt::format(
        "no still, straight-leg period of {:.1f} s in the first {:.0f} s: start the recording "
        "standing still with the leg straight for 2 s, or name the straight-leg period with "
        "--zero START:END (seconds)", opt.min_still_s, opt.zero_search_s));
}

}  // namespace

namespace {
// Both accelerometers read gravity alone at sample k (the accelerometers' half of is_still).
bool acc_still(const AlignedSegment& seg, std::size_t k, const CalibrationOptions& opt) {
    return std::abs(seg.thigh_acc_m_s2[k].norm() - kNominalGravity_m_s2) < opt.still_acc_dev_m_s2 &&
           std::abs(seg.shank_acc_m_s2[k].norm() - kNominalGravity_m_s2) < opt.still_acc_dev_m_s2;
}
}  // namespace

bool is_still(const AlignedSegment& seg, std::size_t k, const CalibrationOptions& opt) {
    return seg.thigh_gyr_rad_s[k].norm() < opt.still_gyr_rad_s && seg.shank_gyr_rad_s[k].norm() < opt.still_gyr_rad_s &&
           acc_still(seg, k, opt);
}

// The zero pose gives the gyroscope biases and the direction of gravity in each sensor while the
// leg stands straight.
ZeroPose estimate_zero_pose(const AlignedSegment& seg, const CalibrationOptions& opt, const std::string& where) {
    ZeroPose z;
    std::tie(z.z0, z.z1) = find_zero(seg, opt, where);
    Vector3d up1 = Vector3d::Zero(), up2 = Vector3d::Zero();
    std::size_t still_in_zero = 0;
    for (std::size_t k = z.z0; k < z.z1; ++k) {
        z.bias1 += seg.thigh_gyr_rad_s[k];
        z.bias2 += seg.shank_gyr_rad_s[k];
        up1 += seg.thigh_acc_m_s2[k];
        up2 += seg.shank_acc_m_s2[k];
        still_in_zero += is_still(seg, k, opt) ? 1 : 0;
    }
    const auto count = static_cast<double>(z.z1 - z.z0);
    z.bias1 /= count;
    z.bias2 /= count;
    z.up1 = up1.normalized();
    z.up2 = up2.normalized();
    // A hand-given zero period need not be still; only a still one measures the bias.
    if (z.bias1.norm() > opt.still_gyr_rad_s || z.bias2.norm() > opt.still_gyr_rad_s) {
        z.bias1.setZero();
        z.bias2.setZero();
    }
    z.still_fraction = static_cast<double>(still_in_zero) / count;
    return z;
}

// Samples that carry information about the axes: at least one segment turning. Still periods
// only add noise and bias to the fits.
Motion collect_motion(const AlignedSegment& seg, const ZeroPose& zero, const CalibrationOptions& opt,
                      const std::string& where) {
    const std::size_t n = seg.size();
    const double rate = seg.rate_hz;
    Motion mo;
    mo.moving.reserve(n);
    mo.gyr1.resize(n);
    mo.gyr2.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
        mo.gyr1[k] = seg.thigh_gyr_rad_s[k] - zero.bias1;
        mo.gyr2[k] = seg.shank_gyr_rad_s[k] - zero.bias2;
    }
    mo.dg1 = derivative_5point(mo.gyr1, rate);
    mo.dg2 = derivative_5point(mo.gyr2, rate);
    for (std::size_t k = 2; k + 2 < n; ++k) {
        if (mo.gyr1[k].norm() > opt.still_gyr_rad_s || mo.gyr2[k].norm() > opt.still_gyr_rad_s) mo.moving.push_back(k);
    }
    mo.motion_s = static_cast<double>(mo.moving.size()) / rate;
    if (mo.motion_s < kMinFitMotion_s || mo.moving.size() < kMinFitSamples) {
        // The accelerometers can show the motion the gyroscopes do not: a gyroscope in rad/s read
        // as deg/s reads 57 times too little (the leg "still" while it walks).
        std::size_t acc_moving = 0;
        for (std::size_t k = 0; k < n; ++k) acc_moving += acc_still(seg, k, opt) ? 0 : 1;
        const double acc_moving_s = static_cast<double>(acc_moving) / rate;
        throw Error(where, fmt::format(
            "only {:.1f} s of leg motion in {:.1f} s of recording{}", mo.motion_s, static_cast<double>(n) / rate,
            acc_moving_s >= 5.0 * std::max(mo.motion_s, kMinFitMotion_s)
                ? fmt::format(" by the gyroscopes, while the accelerometers show {:.1f} s of it: a gyroscope in rad/s "
                              "read as deg/s (57 times too small)? check --gyr-unit or the file's unit",
                              acc_moving_s)
                : std::string(": repeat the calibration, moving the whole leg (thigh and shank) and bending the "
                              "knee")));
    }
    const std::size_t step =
        std::max<std::size_t>(1, (mo.moving.size() + opt.max_fit_samples - 1) / opt.max_fit_samples);
    const std::size_t m = (mo.moving.size() + step - 1) / step;
    for (auto* v : {&mo.fit.g1, &mo.fit.g2, &mo.fit.a1, &mo.fit.a2}) v->reserve(m);
    mo.fit.G1.reserve(m);
    mo.fit.G2.reserve(m);
    mo.fit.sample.reserve(m);
    for (std::size_t i = 0; i < mo.moving.size(); i += step) {
        const std::size_t k = mo.moving[i];
        mo.fit.g1.push_back(mo.gyr1[k]);
        mo.fit.g2.push_back(mo.gyr2[k]);
        mo.fit.a1.push_back(seg.thigh_acc_m_s2[k]);
        mo.fit.a2.push_back(seg.shank_acc_m_s2[k]);
        mo.fit.G1.push_back(gamma_matrix(mo.gyr1[k], mo.dg1[k]));
        mo.fit.G2.push_back(gamma_matrix(mo.gyr2[k], mo.dg2[k]));
        mo.fit.sample.push_back(k);
    }
    return mo;
}

// Kabsch; a rigid leg (constant knee angle) leaves only noise.
double relative_motion_rms(std::span<const Vector3d> g1, std::span<const Vector3d> g2) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < g1.size(); ++i) H += g1[i] * g2[i].transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
    double se = 0;
    for (std::size_t i = 0; i < g1.size(); ++i) se += (g1[i] - R * g2[i]).squaredNorm();
    return std::sqrt(se / static_cast<double>(std::max<std::size_t>(1, g1.size())));
}

AxisFit fit_axes_with(AxisMethod used, const AlignedSegment& seg, const Motion& mo, const FitSpan& d,
                      std::size_t from, std::size_t to, const ZeroPose& zero, const CalibrationOptions& opt) {
    switch (used) {
        case AxisMethod::Level: return fit_level_axes(d.g1, d.g2, zero.up1, zero.up2);
        case AxisMethod::Pca: return fit_pca_axes(d.g1, d.g2);
        case AxisMethod::Olsson: {
            const AxisFit hinge = fit_joint_axes(d.g1, d.g2, opt.axis_start_directions);
            auto part = [&](const std::vector<Vector3d>& v) { return std::span(v).subspan(from, to - from); };
            AxisFit f = fit_olsson_axes(part(mo.gyr1), part(mo.gyr2), part(seg.thigh_acc_m_s2), part(seg.shank_acc_m_s2),
                                        seg.rate_hz, hinge, opt.olsson);
            f.rms_rad_s = hinge_rms_rad_s(d.g1, d.g2, f.j1, f.j2);
            return f;
        }
        case AxisMethod::Hinge:
        case AxisMethod::Auto: break;
    }
    return fit_joint_axes(d.g1, d.g2, opt.axis_start_directions);
}

// The gyroscope constraint first; where its axes contradict anatomy (a knee axis far from
// horizontal while standing straight), the motion did not pin them down and the level principal
// axes are used instead (Auto). The other methods when asked for.
AxisFit estimate_axes(const AlignedSegment& seg, const Motion& mo, const ZeroPose& zero, const CalibrationOptions& opt,
                      CalibrationQuality& q) {
    const FitData& d = mo.fit;
    const AxisFit hinge = fit_joint_axes(d.g1, d.g2, opt.axis_start_directions);
    q.hinge_tilt_deg = std::max(tilt_deg(hinge.j1, zero.up1), tilt_deg(hinge.j2, zero.up2));
    AxisMethod used = opt.axis_method;
    if (used == AxisMethod::Auto) used = q.hinge_tilt_deg > opt.max_level_tilt_deg ? AxisMethod::Level : AxisMethod::Hinge;
    q.axis_method = used;
    const AxisFit axes = used == AxisMethod::Hinge ? hinge : fit_axes_with(used, seg, mo, d, 0, seg.size(), zero, opt);
    q.axis_rms_rad_s = axes.rms_rad_s;
    q.residual_ratio = q.axis_rms_rad_s / std::max(1e-12, q.motion_rms_rad_s);
    q.j_thigh_sd_deg = axes.j1_sd_deg;
    q.j_shank_sd_deg = axes.j2_sd_deg;
    return axes;
}

// The positions do not depend on the axis signs; the relative sign is decided from them (it
// flips j2 where needed) before they are placed on the axes.
std::pair<Vector3d, Vector3d> fit_joint_positions(const AlignedSegment& seg, const Motion& mo, const Vector3d& j1,
                                                  Vector3d& j2, const CalibrationOptions& opt, CalibrationQuality& q) {
    const FitData& d = mo.fit;
    auto [o1, o2] = fit_positions(d, opt.position_huber_m_s2);
    q.sign_agreement = decide_relative_sign(seg, mo, o1, o2, j1, j2, opt.sign_lowpass_s);
    // Only the part perpendicular to the axis is observable: the point nearest the sensors.
    const double shift = 0.5 * (o1.dot(j1) + o2.dot(j2));
    o1 -= shift * j1;
    o2 -= shift * j2;
    // Uncertainty: Jacobian of the accelerometer residuals, the unobservable slide along the axis
    // projected out.
    const int m = static_cast<int>(d.size());
    Eigen::Matrix<double, 6, 1> o;
    o << o1, o2;
    const NormalEquations<6> ne = position_equations(d, 0.0, o);
    const double cost = 2.0 * ne.cost;  // sum of squared residuals
    Eigen::MatrixXd null(6, 1);
    null << j1, j2;
    q.position_rms_m_s2 = std::sqrt(cost / m);
    const Eigen::MatrixXd cov = covariance_from_normal(ne.JtJ, cost / std::max(1, m - 5), null);
    q.o_thigh_sd_m = max_sd(cov.block(0, 0, 3, 3));
    q.o_shank_sd_m = max_sd(cov.block(3, 3, 3, 3));
    return {o1, o2};
}

// Axes or positions that move between the halves by more than the noise explains were not
// determined by the motion, whatever the Jacobian says (its uncertainty assumes the model is
// right and the residuals independent).
SplitFits split_half_fits(const AlignedSegment& seg, const Motion& mo, AxisMethod used, const ZeroPose& zero,
                          const CalibrationOptions& opt) {
    const FitSpan d = mo.fit;
    const std::size_t half = d.size() / 2, cut = d.sample[half];
    const FitSpan a = d.part(0, half), b = d.part(half, d.size());
    SplitFits f;
    f.axes_a = fit_axes_with(used, seg, mo, a, 0, cut, zero, opt);
    f.axes_b = fit_axes_with(used, seg, mo, b, cut, seg.size(), zero, opt);
    f.positions_a = fit_positions(a, opt.position_huber_m_s2);
    f.positions_b = fit_positions(b, opt.position_huber_m_s2);
    return f;
}

void split_half(const SplitFits& f, const Eigen::Vector3d& j1, const Eigen::Vector3d& j2, CalibrationQuality& q) {
    q.split_axis_deg = std::max(axis_angle_deg(f.axes_a.j1, f.axes_b.j1), axis_angle_deg(f.axes_a.j2, f.axes_b.j2));
    const auto& [oa1, oa2] = f.positions_a;
    const auto& [ob1, ob2] = f.positions_b;
    q.split_position_m = std::max(perpendicular(oa1 - ob1, j1).norm(), perpendicular(oa2 - ob2, j2).norm());
}

}  // namespace detail

Calibration calibrate(const AlignedSegment& seg, const CalibrationOptions& opt, std::vector<std::string> sources) {
    using namespace detail;
    const std::string where = sources.empty() ? std::string("calibration") : sources.front();
    const std::size_t n = seg.size();
    if (n < 5 || !(seg.rate_hz > 0)) {
        throw Error(where, fmt::format("calibration recording has only {} samples", n));
    }
    {  // Accelerometers in g read as m/s^2 (or the reverse): refused, --force or not (acc_scale.hpp).
        AccScaleCheck scale;
        scale.add(seg);
        scale.check();
    }
    // Too short to hold what calibrate needs: say that, not which of the needs failed first.
    const double duration_s = static_cast<double>(n) / seg.rate_hz;
    const double needed_s = (opt.zero_s ? 0.0 : opt.min_still_s) + opt.min_motion_s;
    if (duration_s < needed_s) {
        throw Error(where, fmt::format("calibration recording too short: {:.2f} s; at least {:.1f} s needed ({}{:.1f} s "
                                       "of leg motion)",
                                       duration_s, needed_s,
                                       opt.zero_s ? "" : fmt::format("{:.1f} s standing still with the leg straight, then ",
                                                                     opt.min_still_s),
                                       opt.min_motion_s));
    }
    // Olsson's fit is a module: one that cannot be loaded is an error naming the recording.
    if (opt.axis_method == AxisMethod::Olsson) olsson_module(where);
    const ZeroPose zero = estimate_zero_pose(seg, opt, where);
    const Motion mo = collect_motion(seg, zero, opt, where);
    const FitData& d = mo.fit;

    Calibration cal;
    cal.rate_hz = seg.rate_hz;
    cal.sources = std::move(sources);
    cal.thigh_sensor = seg.thigh_sensor;
    cal.shank_sensor = seg.shank_sensor;
    auto& q = cal.quality;
    double sq1 = 0, sq2 = 0;
    for (std::size_t i = 0; i < d.size(); ++i) {
        sq1 += d.g1[i].squaredNorm();
        sq2 += d.g2[i].squaredNorm();
    }
    const auto m = static_cast<double>(d.size());
    q.samples_total = n;
    q.samples_used = d.size();
    q.thigh_motion_rms_rad_s = std::sqrt(sq1 / m);
    q.shank_motion_rms_rad_s = std::sqrt(sq2 / m);
    q.motion_rms_rad_s = std::sqrt(0.5 * (sq1 + sq2) / m);
    q.relative_motion_rms_rad_s = relative_motion_rms(d.g1, d.g2);
    q.thigh_gyr_bias_rad_s = zero.bias1;
    q.shank_gyr_bias_rad_s = zero.bias2;
    q.zero_start_s = seg.time_s(zero.z0);
    q.zero_end_s = seg.time_s(zero.z1 - 1);
    q.zero_still_fraction = zero.still_fraction;

    const AxisFit axes = estimate_axes(seg, mo, zero, opt, q);
    Vector3d j1 = axes.j1, j2 = axes.j2;
    const auto [o1, o2] = fit_joint_positions(seg, mo, j1, j2, opt, q);
    // On this thread: a second one cost more CPU time (its own malloc arena, all fresh pages) than
    // the 1-2 ms of wall time it saved (farm-bench, issue 16.3).
    const SplitFits split = split_half_fits(seg, mo, q.axis_method, zero, opt);
    split_half(split, j1, j2, q);
    // Standing: the joint centre lies below the thigh sensor and above the shank sensor.
    q.thigh_sensor_above_knee = offset_cosine(o1, zero.up1, j1, opt.min_geometry_offset_m);
    q.shank_sensor_below_knee = -offset_cosine(o2, zero.up2, j2, opt.min_geometry_offset_m);
    q.thigh_offset_m = perpendicular(o1, j1).norm();
    q.shank_offset_m = perpendicular(o2, j2).norm();
    cal.j_thigh = j1;
    cal.j_shank = j2;
    cal.o_thigh_m = o1;
    cal.o_shank_m = o2;

    resolve_axis_signs(seg, mo, zero, opt, where, cal);
    judge_calibration(cal.quality, mo.motion_s, opt, where);
    return cal;
}

}  // namespace kneeimu
