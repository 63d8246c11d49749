// Internal to the calibration stage: what the axis, position and check steps share.
#pragma once

#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "kneeimu/calibration.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::detail {

/// Rotation-induced acceleration at a point o of a rigid body: g x (g x o) + dg x o (Eq. 4.4).
Eigen::Matrix3d gamma_matrix(const Eigen::Vector3d& g, const Eigen::Vector3d& dg);
/// Orthonormal basis of the tangent plane of the unit sphere at j.
Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& j);
/// Covariance sigma^2 (J^T J)^-1 of a least-squares solution, `null_space` directions projected
/// out; +inf entries where the problem is (nearly) singular.
Eigen::MatrixXd covariance(const Eigen::MatrixXd& J, double sigma2, const Eigen::MatrixXd& null_space);
/// The same from the normal matrix J^T J.
Eigen::MatrixXd covariance_from_normal(const Eigen::MatrixXd& JtJ, double sigma2, const Eigen::MatrixXd& null_space);
/// Largest 1-sigma along any direction of a covariance block.
double max_sd(const Eigen::MatrixXd& cov_block);
/// First principal direction of the rates g within the subspace spanned by the orthonormal columns
/// of B (sensor frame), with its standard error from the eigenvalue gap (Anderson 1963):
/// var = l1 l2 / (n (l1 - l2)^2) [deg].
template <int D>
Eigen::Vector3d principal_direction(std::span<const Eigen::Vector3d> g, const Eigen::Matrix<double, 3, D>& B,
                                    double& sd_deg) {
    Eigen::Matrix<double, D, D> C = Eigen::Matrix<double, D, D>::Zero();
    for (const auto& x : g) {
        const Eigen::Matrix<double, D, 1> p = B.transpose() * x;
        C += p * p.transpose();
    }
    const auto n = static_cast<double>(g.size());
    C /= std::max(1.0, n);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>> es(C);
    const double l1 = es.eigenvalues()(D - 1), l2 = es.eigenvalues()(D - 2);
    sd_deg = l1 > l2 ? std::sqrt(l1 * l2 / (n * (l1 - l2) * (l1 - l2))) * kDegPerRad
                     : std::numeric_limits<double>::infinity();
    return Eigen::Vector3d((B * es.eigenvectors().col(D - 1)).normalized());
}

/// A least-squares problem linearised at one point: cost = 0.5 sum of the (robustified) squared
/// residuals, and the (weighted) Gauss-Newton normal equations J^T J, J^T r.
template <int N>
struct NormalEquations {
    double cost = 0.0;
    Eigen::Matrix<double, N, N> JtJ = Eigen::Matrix<double, N, N>::Zero();
    Eigen::Matrix<double, N, 1> Jtr = Eigen::Matrix<double, N, 1>::Zero();
};

/// Levenberg-Marquardt for the small fits, with analytic Jacobians (Ceres' per-problem set-up and
/// automatic differentiation cost far more than these fits). It takes the steps Ceres' trust
/// region minimiser takes with the options the fits used before (Jacobi scaling, LM diagonal,
/// radius updates; tolerances 1e-12), so a multi-start search ends in the same local minima.
/// `problem.cost(x)` gives the cost at x, `problem.equations()` the normal equations at the x of
/// the last cost() call: they are asked for only where a step is taken and the search goes on (a
/// quarter of the hinge fit's trial steps are rejected). `step(x, delta)` is x moved by delta (a
/// retraction on a manifold). Returns the final cost; x is the minimiser.
template <int N, typename X, typename Problem, typename Step>
double levenberg_marquardt(X& x, Problem& problem, const Step& step, int max_iterations = 100) {
    using Vec = Eigen::Matrix<double, N, 1>;
    constexpr double kTolerance = 1e-12;
    problem.cost(x);
    NormalEquations<N> cur = problem.equations();
    // Jacobi scaling from the first Jacobian's column norms (Ceres: jacobi_scaling).
    const Vec scale = (Vec::Ones() + cur.JtJ.diagonal().cwiseSqrt()).cwiseInverse();
    double radius = 1e4, decrease_factor = 2.0;
    for (int it = 0; it < max_iterations; ++it) {
        const Eigen::Matrix<double, N, N> H = scale.asDiagonal() * cur.JtJ * scale.asDiagonal();
        const Vec g = scale.cwiseProduct(cur.Jtr);
        if (cur.Jtr.template lpNorm<Eigen::Infinity>() <= kTolerance) break;
        Eigen::Matrix<double, N, N> A = H;
        A.diagonal() += H.diagonal().cwiseMax(1e-6).cwiseMin(1e32) / radius;
        const Vec ds = A.ldlt().solve(-g);
        const Vec delta = scale.cwiseProduct(ds);
        if (!delta.allFinite()) break;
        const double model_decrease = -(ds.dot(g) + 0.5 * ds.dot(H * ds));
        const X trial = step(x, delta);
        const double next_cost = problem.cost(trial);
        const double decrease = cur.cost - next_cost;
        if (model_decrease > 0 && decrease / model_decrease > 1e-3) {
            const double rho = decrease / model_decrease;
            x = trial;
            radius = std::min(1e16, radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3)));
            decrease_factor = 2.0;
            if (decrease <= kTolerance * (next_cost + decrease) || delta.norm() <= kTolerance) return next_cost;
            cur = problem.equations();
        } else {
            radius /= decrease_factor;
            decrease_factor *= 2.0;
            if (radius < 1e-32 || delta.norm() <= kTolerance) break;
        }
    }
    return cur.cost;
}

/// A problem for levenberg_marquardt from a function giving the normal equations at x whole.
template <int N, typename X, typename Eval>
struct WholeEquations {
    const Eval& eval;
    NormalEquations<N> at;
    double cost(const X& x) {
        at = eval(x);
        return at.cost;
    }
    const NormalEquations<N>& equations() const { return at; }
};

/// Part of v perpendicular to the unit axis j.
Eigen::Vector3d perpendicular(const Eigen::Vector3d& v, const Eigen::Vector3d& j);
/// Angle between two lines (sign-free) [deg].
double axis_angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

/// A run of the fit samples, all of them or a half (split-half check), without copying them.
struct FitSpan {
    std::span<const Eigen::Vector3d> g1, g2, a1, a2;
    std::span<const Eigen::Matrix3d> G1, G2;
    std::span<const std::size_t> sample;  ///< index of each in the recording
    std::size_t size() const { return g1.size(); }
    FitSpan part(std::size_t from, std::size_t to) const;
};

/// The moving samples that enter the fits, with what each fit needs.
struct FitData {
    std::vector<Eigen::Vector3d> g1, g2, a1, a2;
    std::vector<Eigen::Matrix3d> G1, G2;
    std::vector<std::size_t> sample;  ///< index of each in the recording
    std::size_t size() const { return g1.size(); }
    operator FitSpan() const { return {g1, g2, a1, a2, G1, G2, sample}; }
};

/// The accelerometer constraint's normal equations at o = (o1, o2) [m], with a Huber loss of width
/// huber_m_s2 on each residual (0: plain least squares; then cost = 0.5 sum of squares).
NormalEquations<6> position_equations(const FitSpan& d, double huber_m_s2, const Eigen::Matrix<double, 6, 1>& o);
/// Positions from the accelerometer constraint (thesis Eq. 4.4), independent of the axis signs.
std::pair<Eigen::Vector3d, Eigen::Vector3d> fit_positions(const FitSpan& d, double huber_m_s2);

}  // namespace kneeimu::detail
