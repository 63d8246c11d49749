// Joint-centre positions from the accelerometer constraint (thesis Eq. 4.4-4.6).
#include <cmath>
#include <span>

#include <Eigen/Dense>

#include "calibrate/fit_common.hpp"

namespace kneeimu::detail {

using Eigen::Vector3d;

// Accelerometer constraint, thesis Eq. 4.4: |a1 - G1 o1| - |a2 - G2 o2| = 0, with a Huber loss
// of width h on each sample's residual (h = 0: plain least squares): impacts and skin motion give
// a few large residuals that plain least squares follows. Cost 0.5 sum rho(e^2) as Ceres' loss
// functions define it, normal equations weighted by rho'(e^2) (the minimiser is the same).
detail::NormalEquations<6> position_equations(const FitSpan& d, double h, const Eigen::Matrix<double, 6, 1>& o) {
    const Vector3d o1 = o.head<3>(), o2 = o.tail<3>();
    detail::NormalEquations<6> ne;
    for (std::size_t i = 0; i < d.size(); ++i) {
        const Vector3d s1 = d.a1[i] - d.G1[i] * o1, s2 = d.a2[i] - d.G2[i] * o2;
        const double l1 = std::sqrt(s1.squaredNorm() + 1e-12), l2 = std::sqrt(s2.squaredNorm() + 1e-12);
        const double r = l1 - l2, r2 = r * r;
        Eigen::Matrix<double, 6, 1> row;
        row << -(d.G1[i].transpose() * s1) / l1, (d.G2[i].transpose() * s2) / l2;
        // Huber: rho(s) = s for s <= h^2, 2 h sqrt(s) - h^2 beyond; rho'(s) = min(1, h / sqrt(s)).
        const bool outer = h > 0 && r2 > h * h;
        const double w = outer ? h / std::abs(r) : 1.0;
        ne.cost += 0.5 * (outer ? 2.0 * h * std::abs(r) - h * h : r2);
        ne.JtJ.noalias() += (w * row) * row.transpose();
        ne.Jtr += (w * r) * row;
    }
    return ne;
}

std::pair<Vector3d, Vector3d> fit_positions(const FitSpan& d, double huber_m_s2) {
    const double h = std::max(0.0, huber_m_s2);
    using X = Eigen::Matrix<double, 6, 1>;
    X o = X::Zero();
    const auto eval = [&](const X& x) { return position_equations(d, h, x); };
    WholeEquations<6, X, decltype(eval)> problem{eval, {}};
    levenberg_marquardt<6>(o, problem, [](const X& x, const X& delta) { return X(x + delta); });
    return {o.head<3>(), o.tail<3>()};
}

}  // namespace kneeimu::detail
