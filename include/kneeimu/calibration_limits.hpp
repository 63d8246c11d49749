// Calibration stage: the limits on how well the calibration motion determined the knee, each a
// figure of CalibrationQuality against a threshold of CalibrationOptions. One table for the checks
// that refuse a calibration beyond them (src/calibrate/checks.cpp, one message each) and for the
// report's margins (how much of each allowance a calibration used). The other refusals (the zero
// period, the axis sign, hyperextension, thigh and shank roles) judge the zero pose, not a figure
// of the fit, and stay in checks.cpp.
//
// Header only (constexpr): the calibrate stage and the report both use it, and the report need not
// link the calibration fits for it.
#pragma once

#include <algorithm>
#include <array>
#include <string_view>

#include "kneeimu/calibration.hpp"

namespace kneeimu {

/// One limit: which figure, which threshold, which way.
struct CalibrationLimit {
    std::string_view name;     ///< the figure, in words (the report's margins table)
    std::string_view unit;     ///< of the figure and its threshold; "" for a ratio
    std::string_view meaning;  ///< what a figure beyond the limit says about the calibration motion
    bool upper;                ///< true: the figure may be at most the threshold; false: at least
    double CalibrationOptions::*threshold;        ///< the option holding it (its default: kneeimu's)
    double (*figure)(const CalibrationQuality&);  ///< the figure checked
    int decimals;              ///< how figure and threshold are shown

    double value(const CalibrationQuality& q) const { return figure(q); }
    double limit(const CalibrationOptions& opt) const { return opt.*threshold; }
    /// Whether the figure keeps to the limit; a figure that is not a number keeps to none.
    bool kept(const CalibrationQuality& q, const CalibrationOptions& opt) const {
        const double v = value(q), l = limit(opt);
        return upper ? v <= l : v >= l;
    }
};

namespace calibration_limits {

inline constexpr CalibrationLimit residual_ratio{
    "gyroscope residual / motion (hinge fit)", "",
    "the knee hinge model does not explain the motion: sensors slipped, motion too fast for the sensors, "
    "or not one leg's thigh and shank",
    true, &CalibrationOptions::max_residual_ratio, [](const CalibrationQuality& q) { return q.residual_ratio; }, 2};
inline constexpr CalibrationLimit axis_sd{
    "knee axis uncertainty (1 SD)", "deg", "the motion did not determine the knee axis (the larger of thigh and shank)",
    true, &CalibrationOptions::max_axis_sd_deg,
    [](const CalibrationQuality& q) { return std::max(q.j_thigh_sd_deg, q.j_shank_sd_deg); }, 2};
inline constexpr CalibrationLimit position_sd{
    "joint position uncertainty (1 SD)", "m", "the motion did not determine the joint centre (the larger of thigh and shank)",
    true, &CalibrationOptions::max_position_sd_m,
    [](const CalibrationQuality& q) { return std::max(q.o_thigh_sd_m, q.o_shank_sd_m); }, 3};
inline constexpr CalibrationLimit split_axis{
    "axis difference between the halves of the motion", "deg",
    "the two halves of the motion alone give different knee axes", true, &CalibrationOptions::max_split_axis_deg,
    [](const CalibrationQuality& q) { return q.split_axis_deg; }, 1};
inline constexpr CalibrationLimit split_position{
    "position difference between the halves", "m", "the two halves of the motion alone give different joint centres",
    true, &CalibrationOptions::max_split_position_m, [](const CalibrationQuality& q) { return q.split_position_m; }, 3};
inline constexpr CalibrationLimit thigh_motion{
    "thigh motion (RMS)", "rad/s", "the thigh barely moved", false, &CalibrationOptions::min_segment_motion_rad_s,
    [](const CalibrationQuality& q) { return q.thigh_motion_rms_rad_s; }, 2};
inline constexpr CalibrationLimit shank_motion{
    "shank motion (RMS)", "rad/s", "the shank barely moved", false, &CalibrationOptions::min_segment_motion_rad_s,
    [](const CalibrationQuality& q) { return q.shank_motion_rms_rad_s; }, 2};
inline constexpr CalibrationLimit relative_motion{
    "knee's own rotation (RMS)", "rad/s", "the knee hardly bent: the leg moved as one piece", false,
    &CalibrationOptions::min_relative_motion_rad_s,
    [](const CalibrationQuality& q) { return q.relative_motion_rms_rad_s; }, 2};
inline constexpr CalibrationLimit knee_range{
    "knee's range (2nd to 98th percentile)", "deg",
    "the knee bent too little to show its axis: kept straight, or both sensors on one segment", false,
    &CalibrationOptions::min_knee_range_deg,
    [](const CalibrationQuality& q) { return q.flexion_p98_deg - q.flexion_p02_deg; }, 1};

/// Every limit above, in the order the report lists them.
inline constexpr std::array<const CalibrationLimit*, 9> all{&residual_ratio, &axis_sd,         &position_sd,
                                                            &split_axis,     &split_position,  &thigh_motion,
                                                            &shank_motion,   &relative_motion, &knee_range};

}  // namespace calibration_limits
}  // namespace kneeimu
