// Seel's gyroscope constraint |g1 x j1| = |g2 x j2| (Seel 2012; thesis Eq. 4.1-4.2), and the
// "level" fit of the axes in the zero pose's horizontal plane.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <ceres/ceres.h>
#include <Eigen/Dense>
#include <fmt/format.h>

#include "calibrate/fit_common.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace {

using Eigen::Vector3d;
using detail::smooth_norm;

// Gyroscope constraint, thesis Eq. 4.1: |g1 x j1| - |g2 x j2| = 0 for every sample.
struct AxisCost {
    std::span<const Vector3d> g1, g2;
    template <typename T>
    bool operator()(const T* j1p, const T* j2p, T* r) const {
        const Eigen::Map<const Eigen::Matrix<T, 3, 1>> j1(j1p), j2(j2p);
        for (std::size_t i = 0; i < g1.size(); ++i) {
            const Eigen::Matrix<T, 3, 1> c1 = g1[i].cast<T>().cross(j1);
            const Eigen::Matrix<T, 3, 1> c2 = g2[i].cast<T>().cross(j2);
            r[i] = smooth_norm(c1) - smooth_norm(c2);
        }
        return true;
    }
};

// Evenly spread unit vectors on the upper hemisphere (Fibonacci lattice); the lower half is
// redundant because j and -j give the same cost.
std::vector<Vector3d> hemisphere_directions(int n) {
    std::vector<Vector3d> dirs;
    const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - (i + 0.5) / n;
        const double r = std::sqrt(1.0 - z * z);
        const double phi = golden * i + 0.3;
        dirs.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
    }
    return dirs;
}

}  // namespace

AxisFit fit_joint_axes(std::span<const Vector3d> g1, std::span<const Vector3d> g2, int start_directions) {
    if (g1.size() != g2.size() || g1.size() < 10) {
        throw Error("", fmt::format("axis fit needs at least 10 samples of both sensors, got {}", g1.size()));
    }
    const int n = static_cast<int>(g1.size());
    const auto dirs = hemisphere_directions(std::max(1, start_directions));
    double best_cost = std::numeric_limits<double>::infinity();
    Vector3d best1 = Vector3d::UnitZ(), best2 = Vector3d::UnitZ();
    for (const auto& d1 : dirs) {
        for (const auto& d2 : dirs) {
            Vector3d j1 = d1, j2 = d2;
            const double cost = detail::solve_on_spheres(
                new ceres::AutoDiffCostFunction<AxisCost, ceres::DYNAMIC, 3, 3>(new AxisCost{g1, g2}, n), j1, j2);
            if (cost < best_cost) {
                best_cost = cost;
                best1 = j1;
                best2 = j2;
            }
        }
    }
    AxisFit fit;
    fit.j1 = best1;
    fit.j2 = best2;
    fit.rms_rad_s = std::sqrt(2.0 * best_cost / n);
    // Uncertainty from the Jacobian in the tangent planes of both axes.
    const auto B1 = detail::tangent_basis(best1), B2 = detail::tangent_basis(best2);
    Eigen::MatrixXd J(n, 4);
    for (int i = 0; i < n; ++i) {
        const Vector3d c1 = g1[i].cross(best1), c2 = g2[i].cross(best2);
        const double l1 = std::sqrt(c1.squaredNorm() + 1e-12), l2 = std::sqrt(c2.squaredNorm() + 1e-12);
        // d|g x j|/dj = ((g x j) x g) / |g x j|.
        const Vector3d d1 = (c1.cross(g1[i])) / l1;
        const Vector3d d2 = -(c2.cross(g2[i])) / l2;
        J.block<1, 2>(i, 0) = d1.transpose() * B1;
        J.block<1, 2>(i, 2) = d2.transpose() * B2;
    }
    const double sigma2 = 2.0 * best_cost / std::max(1, n - 4);
    const Eigen::MatrixXd cov = detail::covariance(J, sigma2, Eigen::MatrixXd(4, 0));
    fit.j1_sd_deg = detail::max_sd(cov.block(0, 0, 2, 2)) * kDegPerRad;
    fit.j2_sd_deg = detail::max_sd(cov.block(2, 2, 2, 2)) * kDegPerRad;
    return fit;
}

double hinge_rms_rad_s(std::span<const Vector3d> g1, std::span<const Vector3d> g2, const Vector3d& j1,
                       const Vector3d& j2) {
    double se = 0;
    for (std::size_t i = 0; i < g1.size(); ++i) {
        const double e = g1[i].cross(j1).norm() - g2[i].cross(j2).norm();
        se += e * e;
    }
    return std::sqrt(se / static_cast<double>(std::max<std::size_t>(1, g1.size())));
}

AxisFit fit_level_axes(std::span<const Vector3d> g1, std::span<const Vector3d> g2, const Vector3d& up1,
                       const Vector3d& up2) {
    // Principal direction of the angular rate projected into the plane perpendicular to `up`.
    auto principal = [](std::span<const Vector3d> g, const Vector3d& up, double& sd_deg) {
        return detail::principal_direction<2>(g, detail::tangent_basis(up.normalized()), sd_deg);
    };
    AxisFit fit;
    fit.j1 = principal(g1, up1, fit.j1_sd_deg);
    fit.j2 = principal(g2, up2, fit.j2_sd_deg);
    fit.rms_rad_s = hinge_rms_rad_s(g1, g2, fit.j1, fit.j2);
    return fit;
}

}  // namespace kneeimu
