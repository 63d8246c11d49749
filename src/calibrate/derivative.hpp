// Internal: time derivatives of angular rate.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace kneeimu::detail {

/// Five-point central stencil (thesis Eq. 4.7), for offline calibration. The two samples at
/// each end use the nearest available one-sided difference.
inline std::vector<Eigen::Vector3d> derivative_5point(const std::vector<Eigen::Vector3d>& g, double rate_hz) {
    const std::size_t n = g.size();
    std::vector<Eigen::Vector3d> d(n, Eigen::Vector3d::Zero());
    if (n < 2) return d;
    for (std::size_t k = 2; k + 2 < n; ++k) {
        d[k] = (g[k - 2] - 8.0 * g[k - 1] + 8.0 * g[k + 1] - g[k + 2]) * (rate_hz / 12.0);
    }
    for (std::size_t k = 0; k < n; ++k) {
        if (k >= 2 && k + 2 < n) continue;
        const std::size_t a = k == 0 ? 0 : k - 1, b = k + 1 < n ? k + 1 : k;
        d[k] = (g[b] - g[a]) * (rate_hz / static_cast<double>(b - a));
    }
    return d;
}

/// Causal second-order backward difference (3 g_k - 4 g_k-1 + g_k-2) / (2 dt): needs no future
/// samples, so the live estimator has no delay. Its error (dt^2/3 * g''') is far below the
/// accelerometer noise at 50 Hz and above.
inline Eigen::Vector3d derivative_backward(const Eigen::Vector3d& g0, const Eigen::Vector3d& g1,
                                           const Eigen::Vector3d& g2, double rate_hz) {
    return (3.0 * g0 - 4.0 * g1 + g2) * (0.5 * rate_hz);
}

}  // namespace kneeimu::detail
