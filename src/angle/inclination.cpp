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

const Eigen::Vector3d& InclinationFilter::update(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc) {
    auto& s = state_;
    // A direction fixed in the world, seen from a frame turning at gyr: d(up)/dt = -gyr x up; over
    // one sample the exact rotation by -|gyr| dt about gyr.
    const double w = gyr.norm();
    if (s.up.squaredNorm() > 0 && w > 0) {
        s.up = Eigen::AngleAxisd(-w * dt_s_, gyr / w) * s.up;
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
