// Joint axes from the relative orientation of thigh and shank, integrated from both gyroscopes
// (issue 13; METHOD-NOTES lists it as unexplored). A research call beside calibrate(), not its
// default: docs/accuracy.md has the figures.
//
// The knee is a hinge between the segments, not within each: the shank's rotation relative to the
// thigh, expressed in the thigh's frame, is about the one axis j1, whatever the segments do in
// space. Its frame needs the relative orientation R(t) = D1(t)^T C D2(t): D1, D2 each sensor's
// strapdown orientation since the standing zero pose, C the relative orientation while standing.
// Gravity fixes C up to a turn psi about "up" (C up2 = up1); psi is chosen where the relative
// angular velocity is most nearly about a single axis (its first principal component's share of
// the variance), j1 is that component and j2 = C^T j1 (the axis in the zero pose).
#pragma once

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"

namespace kneeimu {

struct RelativeAxisFit {
    Eigen::Vector3d j_thigh = Eigen::Vector3d::UnitZ(), j_shank = Eigen::Vector3d::UnitZ();
    double heading_rad = 0.0;     ///< psi, the relative heading of the zero pose [rad]
    /// Share of the relative angular velocity's variance about j_thigh [-]: 1 for a perfect hinge.
    double hinge_fraction = 0.0;
};

/// The axes from the relative orientation (above), on the motion after the zero pose of `base`
/// (its biases removed). The relative sign is `base`'s (decided from the accelerations: the
/// heading psi + 180 deg gives the other sign and is not searched), the global sign too.
RelativeAxisFit fit_relative_orientation_axes(const AlignedSegment& seg, const Calibration& base);

/// `base` with other axes and positions: the positions moved along the new axes to the point
/// nearest the sensors (thesis Eq. 4.6), the axes' signs those nearest base's, the zero recomputed
/// from base's zero period as calibrate() does. The quality fields stay base's.
Calibration calibration_with_axes(const AlignedSegment& seg, const Calibration& base, const Eigen::Vector3d& j_thigh,
                                  const Eigen::Vector3d& j_shank, const Eigen::Vector3d& o_thigh_m,
                                  const Eigen::Vector3d& o_shank_m);

/// calibrate() (axes and signs by `options`), then the axes replaced by fit_relative_orientation_axes.
Calibration calibrate_relative_orientation(const AlignedSegment& seg, const CalibrationOptions& options = {},
                                           std::vector<std::string> sources = {});

}  // namespace kneeimu
