// Joint-centre positions from the accelerometer constraint (thesis Eq. 4.4-4.6).
#include <cmath>
#include <span>

#include <ceres/ceres.h>
#include <Eigen/Dense>

#include "calibrate/fit_common.hpp"

namespace kneeimu::detail {
namespace {

using Eigen::Vector3d;

// Accelerometer constraint, thesis Eq. 4.4: |a1 - G1 o1| - |a2 - G2 o2| = 0.
struct PositionCost {
    std::span<const Vector3d> a1, a2;
    std::span<const Eigen::Matrix3d> G1, G2;
    template <typename T>
    bool operator()(const T* o1p, const T* o2p, T* r) const {
        const Eigen::Map<const Eigen::Matrix<T, 3, 1>> o1(o1p), o2(o2p);
        for (std::size_t i = 0; i < a1.size(); ++i) {
            const Eigen::Matrix<T, 3, 1> s1 = a1[i].cast<T>() - G1[i].cast<T>() * o1;
            const Eigen::Matrix<T, 3, 1> s2 = a2[i].cast<T>() - G2[i].cast<T>() * o2;
            r[i] = smooth_norm(s1) - smooth_norm(s2);
        }
        return true;
    }
};

}  // namespace

std::pair<Vector3d, Vector3d> fit_positions(const FitData& d, double huber_m_s2) {
    Vector3d o1 = Vector3d::Zero(), o2 = Vector3d::Zero();
    const int m = static_cast<int>(d.size());
    // With a robust loss, one residual block per sample, so the loss acts on each sample's
    // residual: impacts and skin motion give a few large residuals that plain least squares
    // follows. The loss outlives the problem, which does not own it.
    ceres::HuberLoss huber(huber_m_s2 > 0 ? huber_m_s2 : 1.0);
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    if (huber_m_s2 > 0) {
        for (int i = 0; i < m; ++i) {
            const auto one = [&](const auto& v) { return std::span(v).subspan(static_cast<std::size_t>(i), 1); };
            auto* cost = new ceres::AutoDiffCostFunction<PositionCost, 1, 3, 3>(
                new PositionCost{one(d.a1), one(d.a2), one(d.G1), one(d.G2)});
            problem.AddResidualBlock(cost, &huber, o1.data(), o2.data());
        }
    } else {
        auto* cost = new ceres::AutoDiffCostFunction<PositionCost, ceres::DYNAMIC, 3, 3>(
            new PositionCost{d.a1, d.a2, d.G1, d.G2}, m);
        problem.AddResidualBlock(cost, nullptr, o1.data(), o2.data());
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options(), &problem, &summary);
    return {o1, o2};
}

}  // namespace kneeimu::detail
