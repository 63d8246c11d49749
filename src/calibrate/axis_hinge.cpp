// Seel's gyroscope constraint |g1 x j1| = |g2 x j2| (Seel 2012; thesis Eq. 4.1-4.2), and the
// "level" fit of the axes in the zero pose's horizontal plane.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "calibrate/fit_common.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace {

using Eigen::Vector3d;

// Gyroscope constraint, thesis Eq. 4.1: |g1 x j1| - |g2 x j2| = 0 for every sample; cost
// 0.5 sum e^2 with the analytic Jacobian in the tangent planes of both axes (4 unknowns).
struct Axes {
    Vector3d j1, j2;
};

// The tangent basis of the sphere at unit x as Ceres' SphereManifold has it (the first columns
// of the Householder reflection taking x to the last axis), and its step (exponential map): the
// multi-start search then follows the paths it followed with Ceres.
Eigen::Matrix<double, 3, 2> householder_basis(const Vector3d& x) {
    const double sigma = x.head<2>().squaredNorm(), pivot = x.z();
    Vector3d v(x.x(), x.y(), 1.0);
    double beta = 0.0;
    if (sigma <= std::numeric_limits<double>::epsilon()) {
        beta = pivot < 0 ? 2.0 : 0.0;
    } else {
        const double mu = std::sqrt(pivot * pivot + sigma);
        const double vp = pivot <= 0 ? pivot - mu : -sigma / (pivot + mu);
        beta = 2.0 * vp * vp / (sigma + vp * vp);
        v.head<2>() /= vp;
    }
    const Eigen::Matrix3d H = Eigen::Matrix3d::Identity() - beta * v * v.transpose();
    return H.leftCols<2>();
}

// The samples with their squared rates, which every evaluation needs.
struct HingeSamples {
    std::span<const Vector3d> g1, g2;
    std::vector<double> n1, n2;  ///< |g1|^2, |g2|^2 [rad^2/s^2]
    HingeSamples(std::span<const Vector3d> a, std::span<const Vector3d> b) : g1(a), g2(b) {
        n1.reserve(a.size());
        n2.reserve(b.size());
        for (const auto& g : a) n1.push_back(g.squaredNorm());
        for (const auto& g : b) n2.push_back(g.squaredNorm());
    }
};

// |g x j|^2 = |g|^2 - (g.j)^2 for a unit j, and its gradient ((g x j) x g) / |g x j| = (|g|^2 j -
// (g.j) g) / |g x j| has the tangent-plane components -(g.j) B^T g / |g x j| (B^T j = 0).
detail::NormalEquations<4> hinge_equations(const HingeSamples& d, const Axes& x) {
    const Eigen::Matrix<double, 3, 2> B1 = householder_basis(x.j1), B2 = householder_basis(x.j2);
    detail::NormalEquations<4> ne;
    for (std::size_t i = 0; i < d.g1.size(); ++i) {
        const double p1 = d.g1[i].dot(x.j1), p2 = d.g2[i].dot(x.j2);
        const double l1 = std::sqrt(std::max(0.0, d.n1[i] - p1 * p1) + 1e-12);
        const double l2 = std::sqrt(std::max(0.0, d.n2[i] - p2 * p2) + 1e-12);
        const double r = l1 - l2;
        Eigen::Matrix<double, 4, 1> row;
        row << (-p1 / l1) * (B1.transpose() * d.g1[i]), (p2 / l2) * (B2.transpose() * d.g2[i]);
        ne.cost += 0.5 * r * r;
        ne.JtJ.noalias() += row * row.transpose();
        ne.Jtr += r * row;
    }
    return ne;
}

Vector3d sphere_step(const Vector3d& x, const Eigen::Vector2d& d) {
    const double t = d.norm();
    if (t == 0.0) return x;
    return std::cos(t) * x + (std::sin(t) / t) * (householder_basis(x) * d);
}

Axes hinge_step(const Axes& x, const Eigen::Matrix<double, 4, 1>& d) {
    return {sphere_step(x.j1, d.head<2>()), sphere_step(x.j2, d.tail<2>())};
}

// The local minimum of the gyroscope cost nearest the start; returns its cost, x the minimiser.
double refine_axes(const HingeSamples& d, Axes& x) {
    return detail::levenberg_marquardt<4>(x, [&](const Axes& a) { return hinge_equations(d, a); }, hinge_step);
}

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
    // Every start pair, each refined on all samples; the lowest cost wins. The starts stay: a
    // closed-form start (the squared constraint is linear in j j^T) searched from on a subsample
    // moved the axes in 13 of 266 cases of bench_calibration's grid (issue 16.3).
    const HingeSamples samples(g1, g2);
    const auto dirs = hemisphere_directions(std::max(1, start_directions));
    double best_cost = std::numeric_limits<double>::infinity();
    Axes best{Vector3d::UnitZ(), Vector3d::UnitZ()};
    for (const auto& d1 : dirs) {
        for (const auto& d2 : dirs) {
            Axes x{d1, d2};
            const double cost = refine_axes(samples, x);
            if (cost < best_cost) {
                best_cost = cost;
                best = x;
            }
        }
    }
    AxisFit fit;
    fit.j1 = best.j1;
    fit.j2 = best.j2;
    fit.rms_rad_s = std::sqrt(2.0 * best_cost / n);
    // Uncertainty from the Jacobian in the tangent planes of both axes.
    const double sigma2 = 2.0 * best_cost / std::max(1, n - 4);
    const Eigen::MatrixXd cov =
        detail::covariance_from_normal(hinge_equations(samples, best).JtJ, sigma2, Eigen::MatrixXd(4, 0));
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
