// Internal to the calibration stage: what the axis, position and check steps share.
#pragma once

#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include <ceres/ceres.h>
#include <Eigen/Core>

#include "kneeimu/calibration.hpp"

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
