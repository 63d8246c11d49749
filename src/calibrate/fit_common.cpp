// Shared pieces of the calibration fits: Jacobian covariance, tangent bases, the fit samples.
#include "calibrate/fit_common.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "kneeimu/units.hpp"

namespace kneeimu::detail {

using Eigen::Vector3d;

Eigen::Matrix3d gamma_matrix(const Vector3d& g, const Vector3d& dg) {
    auto skew = [](const Vector3d& v) {
        Eigen::Matrix3d s;
        s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
        return s;
    };
    const Eigen::Matrix3d g_x = skew(g);
    return g_x * g_x + skew(dg);
}

Eigen::Matrix<double, 3, 2> tangent_basis(const Vector3d& j) {
    const Vector3d any = std::abs(j.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
    const Vector3d t1 = j.cross(any).normalized();
    Eigen::Matrix<double, 3, 2> b;
    b << t1, j.cross(t1);
    return b;
}

// Directions listed in `null_space` (unobservable by construction) are projected out first.
// Returns +inf entries where the problem is (nearly) singular: the data do not determine that
// unknown.
Eigen::MatrixXd covariance(const Eigen::MatrixXd& J, double sigma2, const Eigen::MatrixXd& null_space) {
    return covariance_from_normal(J.transpose() * J, sigma2, null_space);
}

Eigen::MatrixXd covariance_from_normal(const Eigen::MatrixXd& JtJ, double sigma2, const Eigen::MatrixXd& null_space) {
    const auto n = JtJ.rows();
    Eigen::MatrixXd P = Eigen::MatrixXd::Identity(n, n);
    if (null_space.cols() > 0) {
        const Eigen::MatrixXd Q = null_space.householderQr().householderQ() *
                                  Eigen::MatrixXd::Identity(n, null_space.cols());
        P -= Q * Q.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P * JtJ * P);
    const double max_ev = es.eigenvalues().maxCoeff();
    Eigen::MatrixXd inv = Eigen::MatrixXd::Zero(n, n);
    const auto keep = n - null_space.cols();
    // Eigenvalues ascend; the first null_space.cols() belong to the projected-out directions.
    for (Eigen::Index k = n - keep; k < n; ++k) {
        const double ev = es.eigenvalues()(k);
        if (!(ev > 1e-12 * max_ev) || !(ev > 0)) {
            return Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::infinity());
        }
        inv += es.eigenvectors().col(k) * es.eigenvectors().col(k).transpose() / ev;
    }
    return sigma2 * inv;
}

double max_sd(const Eigen::MatrixXd& cov_block) {
    if (!cov_block.allFinite()) return std::numeric_limits<double>::infinity();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov_block);
    return std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
}

Vector3d perpendicular(const Vector3d& v, const Vector3d& j) { return v - v.dot(j) * j; }

double axis_angle_deg(const Vector3d& a, const Vector3d& b) {
    return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) * kDegPerRad;
}

FitSpan FitSpan::part(std::size_t from, std::size_t to) const {
    const std::size_t n = to - from;
    return {g1.subspan(from, n), g2.subspan(from, n), a1.subspan(from, n), a2.subspan(from, n),
            G1.subspan(from, n), G2.subspan(from, n), sample.subspan(from, n)};
}

}  // namespace kneeimu::detail
