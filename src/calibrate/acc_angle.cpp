// The accelerometer knee angle of one sample (thesis 4.6.2) and its joint-plane bases.
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Geometry>

#include "calibrate/plane_angle.hpp"
#include "kneeimu/calibration.hpp"

namespace kneeimu {

using Eigen::Vector3d;

double wrap_pi(double a) {
    // Nearly always in range already: returned unchanged, as std::remainder would.
    if (a > -std::numbers::pi && a <= std::numbers::pi) return a;
    a = std::remainder(a, 2.0 * std::numbers::pi);
    return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

JointPlanes JointPlanes::from(const Vector3d& j1, const Vector3d& j2) {
    auto plane = [](const Vector3d& j, Vector3d& x, Vector3d& y) {
        // The sensor axis least aligned with j: never parallel, unlike a fixed c = [1 0 0].
        Eigen::Index k;
        j.cwiseAbs().minCoeff(&k);
        x = j.cross(Vector3d::Unit(k)).normalized();
        y = j.cross(x);
    };
    JointPlanes p;
    plane(j1, p.x1, p.y1);
    plane(j2, p.x2, p.y2);
    return p;
}

double raw_acc_angle_rad(const Calibration& c, const JointPlanes& p, const Vector3d& acc1,
                         const Vector3d& gyr1, const Vector3d& dgyr1, const Vector3d& acc2,
                         const Vector3d& gyr2, const Vector3d& dgyr2, double min_plane_fraction) {
    // Shift both accelerations to the joint centre (Eq. 4.9): one physical vector, seen in two
    // frames that differ by the knee angle about the axis.
    const Vector3d s1 = acc1 - gyr1.cross(gyr1.cross(c.o_thigh_m)) - dgyr1.cross(c.o_thigh_m);
    const Vector3d s2 = acc2 - gyr2.cross(gyr2.cross(c.o_shank_m)) - dgyr2.cross(c.o_shank_m);
    const double u1 = s1.dot(p.x1), v1 = s1.dot(p.y1);
    const double u2 = s2.dot(p.x2), v2 = s2.dot(p.y2);
    if (!detail::in_joint_plane(u1, v1, s1.squaredNorm(), min_plane_fraction) ||
        !detail::in_joint_plane(u2, v2, s2.squaredNorm(), min_plane_fraction) || !(u1 * u1 + v1 * v1 >= 1.0) ||
        !(u2 * u2 + v2 * v2 >= 1.0)) {
        return std::numeric_limits<double>::quiet_NaN();
    }
    // Angle of the shank's view minus the thigh's view, matching the sign of the gyroscope angle
    // integral of g1.j1 - g2.j2 (Eq. 4.8): the argument of z2 conj(z1), z = u + iv, is that
    // difference already wrapped, in one atan2.
    return detail::angle_difference_rad(u1, v1, u2, v2);
}

}  // namespace kneeimu
