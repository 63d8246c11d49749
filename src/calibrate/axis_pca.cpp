// McGrath et al. 2018 (Sensors 18:1882): in gait the knee turns mostly about its flexion axis, so
// each segment's axis is the first principal component of its own angular rate.
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "calibrate/fit_common.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

using Eigen::Vector3d;

AxisFit fit_pca_axes(std::span<const Vector3d> g1, std::span<const Vector3d> g2) {
    auto principal = [](std::span<const Vector3d> g, double& sd_deg) {
        return detail::principal_direction<3>(g, Eigen::Matrix3d::Identity(), sd_deg);
    };
    AxisFit fit;
    fit.j1 = principal(g1, fit.j1_sd_deg);
    fit.j2 = principal(g2, fit.j2_sd_deg);
    fit.rms_rad_s = hinge_rms_rad_s(g1, g2, fit.j1, fit.j2);
    return fit;
}

}  // namespace kneeimu
