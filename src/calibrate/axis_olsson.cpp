// Olsson et al. 2020 (Sensors 20:3534): joint axes from the gyroscope constraint and the
// accelerometer constraint a1.j1 = a2.j2 together, weighted, on selected samples. Written from the
// paper; qmt's jointAxisEstHingeOlsson was read as a description of its sample selection.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <ceres/ceres.h>
#include <Eigen/Dense>

#include "calibrate/fit_common.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace {

using Eigen::Vector3d;

// sqrt(x.x) that stays differentiable at 0: the gyroscope cost has zero-rate samples.
template <typename T>
T smooth_norm(const Eigen::Matrix<T, 3, 1>& v) {
    return ceres::sqrt(v.squaredNorm() + T(1e-12));
}

// One gyroscope residual w_g (|g1 x j1| - |g2 x j2|) per sample, one accelerometer residual
// w_a (a1.j1 - a2.j2) per acceleration sample.
struct OlssonCost {
    std::span<const Vector3d> g1, g2, a1, a2;
    double wg, wa;
    template <typename T>
    bool operator()(const T* j1p, const T* j2p, T* r) const {
        const Eigen::Map<const Eigen::Matrix<T, 3, 1>> j1(j1p), j2(j2p);
        for (std::size_t i = 0; i < g1.size(); ++i) {
            r[i] = T(wg) * (smooth_norm(Eigen::Matrix<T, 3, 1>(g1[i].cast<T>().cross(j1))) -
                            smooth_norm(Eigen::Matrix<T, 3, 1>(g2[i].cast<T>().cross(j2))));
        }
        for (std::size_t i = 0; i < a1.size(); ++i) {
            r[g1.size() + i] = T(wa) * (a1[i].cast<T>().dot(j1) - a2[i].cast<T>().dot(j2));
        }
        return true;
    }
};

// The value of smallest magnitude in the centred window [k - h, k + h], clipped to the recording.
double window_min_abs(const std::vector<double>& x, std::size_t k, std::size_t h) {
    const std::size_t a = k >= h ? k - h : 0, b = std::min(x.size(), k + h + 1);
    double best = x[a];
    for (std::size_t i = a; i < b; ++i)
        if (std::abs(x[i]) < std::abs(best)) best = x[i];
    return best;
}

// Minimises `cost` (parameters j1, j2, 3 each) with both axes on the unit sphere, from j1, j2 as
// given; returns the final cost, j1 and j2 normalised. Takes ownership of cost.
double solve_on_spheres(ceres::CostFunction* cost, Vector3d& j1, Vector3d& j2) {
    ceres::Problem problem;
    problem.AddResidualBlock(cost, nullptr, j1.data(), j2.data());
    problem.SetManifold(j1.data(), new ceres::SphereManifold<3>());
    problem.SetManifold(j2.data(), new ceres::SphereManifold<3>());
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::DENSE_QR;
    o.max_num_iterations = 100;
    o.function_tolerance = 1e-12;
    o.gradient_tolerance = 1e-12;
    o.parameter_tolerance = 1e-12;
    o.logging_type = ceres::SILENT;
    o.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    j1.normalize();
    j2.normalize();
    return summary.final_cost;
}

}  // namespace

AxisFit fit_olsson_axes(std::span<const Vector3d> gyr1, std::span<const Vector3d> gyr2,
                        std::span<const Vector3d> acc1, std::span<const Vector3d> acc2, double rate_hz,
                        const AxisFit& start, const OlssonParams& p) {
    const std::size_t n = std::min({gyr1.size(), gyr2.size(), acc1.size(), acc2.size()});
    const auto h = static_cast<std::size_t>(std::max(0.0, std::round(0.5 * p.window_s * rate_hz)));
    // Gyroscope samples: the difference of the rate magnitudes, filtered to its smallest value in
    // the window (one spike does not count), tells the axes apart; the largest positive and the
    // largest negative differences carry the most information.
    std::vector<double> delta(n), filt(n), energy(n);
    for (std::size_t k = 0; k < n; ++k) delta[k] = gyr1[k].norm() - gyr2[k].norm();
    for (std::size_t k = 0; k < n; ++k) filt[k] = window_min_abs(delta, k, h);
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return filt[a] > filt[b]; });
    std::vector<std::size_t> gsel;
    if (n > p.max_samples) {
        gsel.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(p.max_samples / 2));
        gsel.insert(gsel.end(), order.end() - static_cast<std::ptrdiff_t>(p.max_samples / 2), order.end());
    } else {
        gsel = order;
    }
    // Accelerometer samples: where both segments turn least (mean squared rate over the window),
    // the rotational accelerations that a1.j1 = a2.j2 leaves out are smallest.
    for (std::size_t k = 0; k < n; ++k) {
        const std::size_t a = k >= h ? k - h : 0, b = std::min(n, k + h + 1);
        double e1 = 0, e2 = 0;
        for (std::size_t i = a; i < b; ++i) {
            e1 += gyr1[i].squaredNorm();
            e2 += gyr2[i].squaredNorm();
        }
        energy[k] = std::min(e1, e2) / static_cast<double>(b - a);
    }
    std::vector<std::size_t> asel;
    for (std::size_t k = 0; k < n; ++k)
        if (energy[k] <= p.max_acc_energy_rad2_s2) asel.push_back(k);
    std::stable_sort(asel.begin(), asel.end(), [&](std::size_t a, std::size_t b) { return energy[a] < energy[b]; });
    if (asel.size() > p.max_samples) asel.resize(p.max_samples);

    std::vector<Vector3d> g1, g2, a1, a2;
    for (std::size_t k : gsel) {
        g1.push_back(gyr1[k]);
        g2.push_back(gyr2[k]);
    }
    for (std::size_t k : asel) {
        a1.push_back(acc1[k]);
        a2.push_back(acc2[k]);
    }
    const double wg = std::sqrt(p.gyr_to_acc_weight), wa = 1.0 / std::sqrt(p.gyr_to_acc_weight);
    const int m = static_cast<int>(g1.size() + a1.size());
    // The accelerometer term has two minima only (j, -j together): start from the hinge fit with
    // either relative sign and keep the lower cost.
    double best_cost = std::numeric_limits<double>::infinity();
    AxisFit fit = start;
    for (double s : {1.0, -1.0}) {
        Vector3d j1 = start.j1, j2 = s * start.j2;
        const double cost = solve_on_spheres(
            new ceres::AutoDiffCostFunction<OlssonCost, ceres::DYNAMIC, 3, 3>(new OlssonCost{g1, g2, a1, a2, wg, wa}, m),
            j1, j2);
        if (cost < best_cost) {
            best_cost = cost;
            fit.j1 = j1;
            fit.j2 = j2;
        }
    }
    // Uncertainty from the Jacobian of both residuals in the tangent planes.
    const auto B1 = detail::tangent_basis(fit.j1), B2 = detail::tangent_basis(fit.j2);
    Eigen::MatrixXd J(m, 4);
    for (std::size_t i = 0; i < g1.size(); ++i) {
        const Vector3d c1 = g1[i].cross(fit.j1), c2 = g2[i].cross(fit.j2);
        const double l1 = std::sqrt(c1.squaredNorm() + 1e-12), l2 = std::sqrt(c2.squaredNorm() + 1e-12);
        J.block<1, 2>(static_cast<Eigen::Index>(i), 0) = wg * (c1.cross(g1[i]) / l1).transpose() * B1;
        J.block<1, 2>(static_cast<Eigen::Index>(i), 2) = -wg * (c2.cross(g2[i]) / l2).transpose() * B2;
    }
    for (std::size_t i = 0; i < a1.size(); ++i) {
        const auto row = static_cast<Eigen::Index>(g1.size() + i);
        J.block<1, 2>(row, 0) = wa * a1[i].transpose() * B1;
        J.block<1, 2>(row, 2) = -wa * a2[i].transpose() * B2;
    }
    const Eigen::MatrixXd cov = detail::covariance(J, 2.0 * best_cost / std::max(1, m - 4), Eigen::MatrixXd(4, 0));
    fit.j1_sd_deg = detail::max_sd(cov.block(0, 0, 2, 2)) * kDegPerRad;
    fit.j2_sd_deg = detail::max_sd(cov.block(2, 2, 2, 2)) * kDegPerRad;
    return fit;
}

}  // namespace kneeimu
