// Internal to the calibration and angle stages: the per-sample pieces of an angle in the joint
// planes, without square roots and with one atan2 (the live estimator runs them every sample).
#pragma once

#include <cmath>
#include <numbers>

namespace kneeimu::detail {

/// Whether a vector with components (u, v) in a joint plane and squared length len2 lies outside
/// the cone of half-angle acos(min_plane_fraction) about the axis: |(u, v)| >= fraction * length,
/// compared squared.
inline bool in_joint_plane(double u, double v, double len2, double min_plane_fraction) {
    const double f2 = min_plane_fraction > 0 ? min_plane_fraction * min_plane_fraction : 0.0;
    return u * u + v * v >= f2 * len2;
}

/// atan2(v2, u2) - atan2(v1, u1) wrapped to (-pi, pi], in one atan2: the argument of z2 conj(z1)
/// with z = u + iv.
inline double angle_difference_rad(double u1, double v1, double u2, double v2) {
    const double a = std::atan2(v2 * u1 - u2 * v1, u2 * u1 + v2 * v1);
    return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

}  // namespace kneeimu::detail
