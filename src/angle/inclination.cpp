// Drift-free inclination per segment (VQF-style, 6D): gyroscope strapdown of "up", pulled towards
// the accelerometer's direction.
#include "kneeimu/inclination.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

InclinationFilter::InclinationFilter(double rate_hz, const InclinationParams& params) : params_(params) {
    if (!(rate_hz > 0) || !std::isfinite(rate_hz)) throw Error("", fmt::format("sample rate must be positive, got {}", rate_hz));
    if (!(params.acc_time_constant_s >= 0)) throw Error("", "inclination time constant must be >= 0 s");
    dt_s_ = 1.0 / rate_hz;
    gain_ = dt_s_ / (params.acc_time_constant_s + dt_s_);
}

namespace {

// sin and cos of a small angle by their Taylor series, to rounding (the first term left out is
// below 3e-19 of the result for |x| <= 0.1 rad); std::sin/cos beyond. At 100 Hz, 0.1 rad per
// sample is 10 rad/s: the gyroscope's own range is reached first in most motions.
void small_sincos(double x, double& s, double& c) {
    if (std::abs(x) > 0.1) {
        s = std::sin(x);
        c = std::cos(x);
        return;
    }
    const double x2 = x * x;
    s = x * (1 - x2 / 6 * (1 - x2 / 20 * (1 - x2 / 42 * (1 - x2 / 72 * (1 - x2 / 110)))));
    c = 1 - x2 / 2 * (1 - x2 / 12 * (1 - x2 / 30 * (1 - x2 / 56 * (1 - x2 / 90 * (1 - x2 / 132)))));
}

}  // namespace

const Eigen::Vector3d& InclinationFilter::update(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc) {
    auto& s = state_;
    // A direction fixed in the world, seen from a frame turning at gyr: d(up)/dt = -gyr x up; over
    // one sample the exact rotation by -|gyr| dt about gyr.
    const double w = gyr.norm();
    if (s.up.squaredNorm() > 0 && w > 0) {
        // Rodrigues' formula, rotation by -w dt about k = gyr / w.
        double sn = 0, cs = 1;
        small_sincos(-w * dt_s_, sn, cs);
        const Eigen::Vector3d k = gyr / w;
        s.up = s.up * cs + k.cross(s.up) * sn + k * (k.dot(s.up) * (1 - cs));
    }
    const double a = acc.norm();
    if (std::abs(a - kNominalGravity_m_s2) <= params_.max_acc_dev_m_s2 && a > 0) {
        // Until tau has passed, the mean of the directions seen so far (gain 1/k): the start is
        // not one noisy sample.
        const double g = std::max(gain_, 1.0 / static_cast<double>(++s.acc_samples));
        s.up = s.up.squaredNorm() > 0 ? Eigen::Vector3d(s.up + g * (acc / a - s.up)) : Eigen::Vector3d(acc / a);
        s.up.normalize();
    }
    return s.up;
}

std::vector<Eigen::Vector3d> estimate_inclination(const std::vector<Eigen::Vector3d>& gyr,
                                                  const std::vector<Eigen::Vector3d>& acc, double rate_hz,
                                                  const InclinationParams& params) {
    InclinationFilter f(rate_hz, params);
    std::vector<Eigen::Vector3d> out;
    out.reserve(gyr.size());
    for (std::size_t k = 0; k < gyr.size() && k < acc.size(); ++k) out.push_back(f.update(gyr[k], acc[k]));
    return out;
}

}  // namespace kneeimu
