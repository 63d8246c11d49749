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

// The two axes, each on the unit sphere (4 unknowns: two tangent-plane steps).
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

// One sensor's samples as columns (one array per coordinate, so that the per-sample arithmetic
// vectorises) with their squared rates |g|^2 [rad/s, rad^2/s^2], which every evaluation needs.
struct SensorColumns {
    std::vector<double> x, y, z, n;
    explicit SensorColumns(std::span<const Vector3d> g) : x(g.size()), y(g.size()), z(g.size()), n(g.size()) {
        for (std::size_t i = 0; i < g.size(); ++i) {
            x[i] = g[i].x();
            y[i] = g[i].y();
            z[i] = g[i].z();
            n[i] = g[i].squaredNorm();
        }
    }
    std::size_t size() const { return x.size(); }
};

struct HingeSamples {
    SensorColumns g1, g2;
    HingeSamples(std::span<const Vector3d> a, std::span<const Vector3d> b) : g1(a), g2(b) {}
};

// One sensor's part of each sample's residual and Jacobian row, between the steps of an
// evaluation: g.j, |g x j| and the row's two tangent-plane components.
struct SensorTerms {
    std::vector<double> dot, len, t0, t1;
    explicit SensorTerms(std::size_t n) : dot(n), len(n), t0(n), t1(n) {}
};

// The loops below work on plain arrays that do not overlap (__restrict: without it GCC would need
// more run-time overlap checks than it makes, and vectorises none of them). Every sample on its own.

// |g x j| = sqrt(|g|^2 - (g.j)^2) for a unit j, kept from 0 for a sample along j. Two loops: with
// the max and the sqrt in one, GCC branches (it folds sqrt(0 + 1e-12)) and does not vectorise it.
void length_loops(std::size_t n, const double* __restrict x, const double* __restrict y, const double* __restrict z,
                  const double* __restrict sq, const double (&j)[3], double* __restrict dot, double* __restrict len) {
    for (std::size_t i = 0; i < n; ++i) {
        const double p = (x[i] * j[0] + y[i] * j[1]) + z[i] * j[2];
        dot[i] = p;
        len[i] = std::max(0.0, sq[i] - p * p);
    }
    for (std::size_t i = 0; i < n; ++i) len[i] = std::sqrt(len[i] + 1e-12);
}

// The gradient of |g x j|, ((g x j) x g) / |g x j| = (|g|^2 j - (g.j) g) / |g x j|, has the
// tangent-plane components -(g.j) B^T g / |g x j| (B^T j = 0); `sign` is the sign of this sensor's
// term in the residual. Written out as Eigen evaluated f * (B^T g) before, (f B^T) g summed left to
// right, so the bits are the same.
void row_loop(std::size_t n, const double* __restrict x, const double* __restrict y, const double* __restrict z,
              const double* __restrict dot, const double* __restrict len, const double (&b)[6], double sign,
              double* __restrict t0, double* __restrict t1) {
    for (std::size_t i = 0; i < n; ++i) {
        const double f = (sign * dot[i]) / len[i];
        t0[i] = ((f * b[0]) * x[i] + (f * b[1]) * y[i]) + (f * b[2]) * z[i];
        t1[i] = ((f * b[3]) * x[i] + (f * b[4]) * y[i]) + (f * b[5]) * z[i];
    }
}

void sensor_lengths(const SensorColumns& g, const Vector3d& j, SensorTerms& out) {
    const double jv[3] = {j.x(), j.y(), j.z()};
    length_loops(g.size(), g.x.data(), g.y.data(), g.z.data(), g.n.data(), jv, out.dot.data(), out.len.data());
}

void sensor_rows(const SensorColumns& g, const Vector3d& j, double sign, SensorTerms& out) {
    const Eigen::Matrix<double, 3, 2> B = householder_basis(j);
    const double bv[6] = {B(0, 0), B(1, 0), B(2, 0), B(0, 1), B(1, 1), B(2, 1)};
    row_loop(g.size(), g.x.data(), g.y.data(), g.z.data(), out.dot.data(), out.len.data(), bv, sign, out.t0.data(),
             out.t1.data());
}

// Gyroscope constraint, thesis Eq. 4.1: residual r = |g1 x j1| - |g2 x j2| per sample, cost
// 0.5 sum r^2, for levenberg_marquardt: cost() first, the normal equations of the Jacobian rows
// (d r / d tangent of j1, of j2) only when asked, from the lengths cost() left.
class HingeProblem {
public:
    explicit HingeProblem(const HingeSamples& d) : d_(d), s1_(d.g1.size()), s2_(d.g2.size()) {}

    double cost(const Axes& x) {
        at_ = x;
        sensor_lengths(d_.g1, x.j1, s1_);
        sensor_lengths(d_.g2, x.j2, s2_);
        const double *l1 = s1_.len.data(), *l2 = s2_.len.data();
        double c = 0;
        for (std::size_t i = 0; i < d_.g1.size(); ++i) {
            const double r = l1[i] - l2[i];
            c += 0.5 * r * r;
        }
        return cost_ = c;
    }

    // Summed in the order of the samples; JtJ is symmetric: its upper triangle is summed and mirrored.
    detail::NormalEquations<4> equations() {
        sensor_rows(d_.g1, at_.j1, -1.0, s1_);
        sensor_rows(d_.g2, at_.j2, 1.0, s2_);
        const double *l1 = s1_.len.data(), *l2 = s2_.len.data();
        const double *a0 = s1_.t0.data(), *a1 = s1_.t1.data(), *b0 = s2_.t0.data(), *b1 = s2_.t1.data();
        double h00 = 0, h01 = 0, h02 = 0, h03 = 0, h11 = 0, h12 = 0, h13 = 0, h22 = 0, h23 = 0, h33 = 0;
        double g0 = 0, g1 = 0, g2 = 0, g3 = 0;
        for (std::size_t i = 0; i < d_.g1.size(); ++i) {
            const double r = l1[i] - l2[i], u0 = a0[i], u1 = a1[i], u2 = b0[i], u3 = b1[i];
            h00 += u0 * u0;
            h01 += u0 * u1;
            h02 += u0 * u2;
            h03 += u0 * u3;
            h11 += u1 * u1;
            h12 += u1 * u2;
            h13 += u1 * u3;
            h22 += u2 * u2;
            h23 += u2 * u3;
            h33 += u3 * u3;
            g0 += r * u0;
            g1 += r * u1;
            g2 += r * u2;
            g3 += r * u3;
        }
        detail::NormalEquations<4> ne;
        ne.cost = cost_;
        ne.JtJ << h00, h01, h02, h03, h01, h11, h12, h13, h02, h12, h22, h23, h03, h13, h23, h33;
        ne.Jtr << g0, g1, g2, g3;
        return ne;
    }

private:
    const HingeSamples& d_;
    SensorTerms s1_, s2_;
    Axes at_;
    double cost_ = 0;
};

Vector3d sphere_step(const Vector3d& x, const Eigen::Vector2d& d) {
    const double t = d.norm();
    if (t == 0.0) return x;
    return std::cos(t) * x + (std::sin(t) / t) * (householder_basis(x) * d);
}

Axes hinge_step(const Axes& x, const Eigen::Matrix<double, 4, 1>& d) {
    return {sphere_step(x.j1, d.head<2>()), sphere_step(x.j2, d.tail<2>())};
}

// The local minimum of the gyroscope cost nearest the start; returns its cost, x the minimiser.
double refine_axes(HingeProblem& problem, Axes& x) {
    return detail::levenberg_marquardt<4>(x, problem, hinge_step);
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
    HingeProblem problem(samples);
    const auto dirs = hemisphere_directions(std::max(1, start_directions));
    double best_cost = std::numeric_limits<double>::infinity();
    Axes best{Vector3d::UnitZ(), Vector3d::UnitZ()};
    for (const auto& d1 : dirs) {
        for (const auto& d2 : dirs) {
            Axes x{d1, d2};
            const double cost = refine_axes(problem, x);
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
    problem.cost(best);
    const Eigen::MatrixXd cov = detail::covariance_from_normal(problem.equations().JtJ, sigma2, Eigen::MatrixXd(4, 0));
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
