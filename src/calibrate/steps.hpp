// Internal to the calibration stage: the named steps calibrate() runs, in order.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "calibrate/fit_common.hpp"
#include "kneeimu/calibration.hpp"

namespace kneeimu::detail {

/// The still, straight-leg period that defines 0 deg, and what it measures.
struct ZeroPose {
    std::size_t z0 = 0, z1 = 0;  ///< samples [z0, z1)
    Eigen::Vector3d bias1 = Eigen::Vector3d::Zero(), bias2 = Eigen::Vector3d::Zero();  ///< gyr bias [rad/s]
    Eigen::Vector3d up1 = Eigen::Vector3d::UnitZ(), up2 = Eigen::Vector3d::UnitZ();  ///< unit "up", sensor frames
    double still_fraction = 1.0;  ///< share of the period's samples that are still [-]
};

/// The recording with the biases removed, its angular accelerations and the samples of motion.
struct Motion {
    std::vector<Eigen::Vector3d> gyr1, gyr2, dg1, dg2;  ///< [rad/s], [rad/s^2], every sample
    std::vector<std::size_t> moving;                    ///< samples where a segment turns
    FitData fit;                                        ///< the (subsampled) moving samples
    double motion_s = 0.0;                              ///< seconds of motion [s]
};

bool is_still(const AlignedSegment& seg, std::size_t k, const CalibrationOptions& opt);
ZeroPose estimate_zero_pose(const AlignedSegment& seg, const CalibrationOptions& opt, const std::string& where);
Motion collect_motion(const AlignedSegment& seg, const ZeroPose& zero, const CalibrationOptions& opt,
                      const std::string& where);

/// Best rotation R with g1 ~ R g2 (Kabsch); the RMS of what it leaves: the knee's own rotation.
double relative_motion_rms(std::span<const Eigen::Vector3d> g1, std::span<const Eigen::Vector3d> g2);

/// Axes by opt.axis_method (signs not decided); fills the axis fields of q.
AxisFit estimate_axes(const AlignedSegment& seg, const Motion& mo, const ZeroPose& zero, const CalibrationOptions& opt,
                      CalibrationQuality& q);
/// One method on the fit samples d, whose recording samples span [from, to) (split-half check).
AxisFit fit_axes_with(AxisMethod used, const AlignedSegment& seg, const Motion& mo, const FitSpan& d,
                      std::size_t from, std::size_t to, const ZeroPose& zero, const CalibrationOptions& opt);

/// Positions (accelerometer constraint); from them the relative axis sign (flips j2 where needed,
/// q.sign_agreement); then shifted along the axes to the point nearest the sensors (Eq. 4.6), with
/// their uncertainty into q.
std::pair<Eigen::Vector3d, Eigen::Vector3d> fit_joint_positions(const AlignedSegment& seg, const Motion& mo,
                                                                 const Eigen::Vector3d& j1, Eigen::Vector3d& j2,
                                                                 const CalibrationOptions& opt, CalibrationQuality& q);

/// Relative sign from the joint-centre accelerations: flips j2 where needed, returns the agreement.
double decide_relative_sign(const AlignedSegment& seg, const Motion& mo, const Eigen::Vector3d& o1,
                            const Eigen::Vector3d& o2, const Eigen::Vector3d& j1, Eigen::Vector3d& j2,
                            double lowpass_s);

/// Split-half check: the same fits (method `used`) on each half of the motion alone...
struct SplitFits {
    AxisFit axes_a, axes_b;
    std::pair<Eigen::Vector3d, Eigen::Vector3d> positions_a, positions_b;
};
SplitFits split_half_fits(const AlignedSegment& seg, const Motion& mo, AxisMethod used, const ZeroPose& zero,
                          const CalibrationOptions& opt);
/// ...and how far they differ, into q (positions perpendicular to the final axes j1, j2).
void split_half(const SplitFits& f, const Eigen::Vector3d& j1, const Eigen::Vector3d& j2, CalibrationQuality& q);

/// Zero offset, global and (where the accelerations are unclear) relative sign, the knee's range:
/// flexion positive, 0 = the zero pose. Fills cal's axes and zero, q's range and sign fields.
void resolve_axis_signs(const AlignedSegment& seg, const Motion& mo, const ZeroPose& zero,
                        const CalibrationOptions& opt, const std::string& where, Calibration& cal);

/// Cosine between "up" and the sensor's offset from the joint centre in the joint plane (NaN: too short).
double offset_cosine(const Eigen::Vector3d& o, const Eigen::Vector3d& up, const Eigen::Vector3d& j,
                     double min_offset_m);
/// Knee flexion of the zero pose from its geometry alone [rad] (NaN unless both offsets are long enough).
double zero_pose_geometric_flexion_rad(const Calibration& c, double raw_zero_rad, double min_offset_m);

/// Refusal reasons in words a clinician can act on; sets the verdict, throws unless opt.force.
void judge_calibration(CalibrationQuality& q, double motion_s, const CalibrationOptions& opt, const std::string& where);

}  // namespace kneeimu::detail
