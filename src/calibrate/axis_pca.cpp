// McGrath et al. 2018 (Sensors 18:1882): in gait the knee turns mostly about its flexion axis, so
// each segment's axis is the first principal component of its own angular rate.
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "kneeimu/calibration.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

using Eigen::Vector3d;

AxisFit fit_pca_axes(std::span<const Vector3d> g1, std::span<const Vector3d> g2) {
    // First eigenvector of the second-moment matrix, with its standard error from the gap to the
    // second eigenvalue (Anderson 1963): var = l1 l2 / (n (l1 - l2)^2).
    auto principal = [](std::span<const Vector3d> g, double& sd_deg) {
        Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
        for (const auto& x : g) C += x * x.transpose();
        const auto n = static_cast<double>(g.size());
        C /= std::max(1.0, n);
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
        const double l1 = es.eigenvalues()(2), l2 = es.eigenvalues()(1);
        sd_deg = l1 > l2 ? std::sqrt(l1 * l2 / (n * (l1 - l2) * (l1 - l2))) * kDegPerRad
                         : std::numeric_limits<double>::infinity();
        return Vector3d(es.eigenvectors().col(2).normalized());
    };
    AxisFit fit;
    fit.j1 = principal(g1, fit.j1_sd_deg);
    fit.j2 = principal(g2, fit.j2_sd_deg);
    fit.rms_rad_s = hinge_rms_rad_s(g1, g2, fit.j1, fit.j2);
    return fit;
}

}  // namespace kneeimu
