// Internal to the calibration stage: what the axis, position and check steps share.
#pragma once

#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include <algorithm>
#include <cmath>
#include <limits>

#include <ceres/ceres.h>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "kneeimu/calibration.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::detail {

// sqrt(x.x) that stays differentiable at 0: the gyroscope cost has zero-rate samples.
template <typename T>
T smooth_norm(const Eigen::Matrix<T, 3, 1>& v) {
    return ceres::sqrt(v.squaredNorm() + T(1e-12));
}

/// Rotation-induced acceleration at a point o of a rigid body: g x (g x o) + dg x o (Eq. 4.4).
Eigen::Matrix3d gamma_matrix(const Eigen::Vector3d& g, const Eigen::Vector3d& dg);
/// Orthonormal basis of the tangent plane of the unit sphere at j.
Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& j);
/// Covariance sigma^2 (J^T J)^-1 of a least-squares solution, `null_space` directions projected
/// out; +inf entries where the problem is (nearly) singular.
Eigen::MatrixXd covariance(const Eigen::MatrixXd& J, double sigma2, const Eigen::MatrixXd& null_space);
/// Largest 1-sigma along any direction of a covariance block.
double max_sd(const Eigen::MatrixXd& cov_block);
ceres::Solver::Options solver_options();
/// Minimises `cost` (parameters j1, j2, 3 each) with both axes on the unit sphere, from j1, j2 as
/// given; returns the final cost, j1 and j2 normalised. Takes ownership of cost.
double solve_on_spheres(ceres::CostFunction* cost, Eigen::Vector3d& j1, Eigen::Vector3d& j2);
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

/// Part of v perpendicular to the unit axis j.
Eigen::Vector3d perpendicular(const Eigen::Vector3d& v, const Eigen::Vector3d& j);
/// Angle between two lines (sign-free) [deg].
double axis_angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

/// The moving samples that enter the fits, with what each fit needs.
struct FitData {
    std::vector<Eigen::Vector3d> g1, g2, a1, a2;
    std::vector<Eigen::Matrix3d> G1, G2;
    std::vector<std::size_t> sample;  ///< index of each in the recording
    std::size_t size() const { return g1.size(); }
    FitData part(std::size_t from, std::size_t to) const;
};

/// Positions from the accelerometer constraint (thesis Eq. 4.4), independent of the axis signs.
std::pair<Eigen::Vector3d, Eigen::Vector3d> fit_positions(const FitData& d, double huber_m_s2);

}  // namespace kneeimu::detail
