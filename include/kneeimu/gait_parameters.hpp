// Gait stage: the one table of the per-stride gait parameters. It drives gait.json (the side's
// mean/SD objects, the stride objects, symmetry), gait_strides.csv's columns, the report's
// parameter table and the batch summary's columns: a new parameter is one Stride member, one
// GaitSide member and one row here.
#pragma once

#include <cstddef>
#include <iterator>

#include "kneeimu/gait.hpp"

namespace kneeimu {

struct GaitParameter {
    const char* name;          ///< key in gait.json (side and stride), column of gait_strides.csv and of the summary
    const char* label;         ///< the report's row label
    const char* unit;          ///< the report's unit column
    double Stride::*stride;    ///< the value of one stride
    MeanSd GaitSide::*summary; ///< mean and SD over the level strides (analyse_gait)
    int report_decimals;       ///< decimals the report shows
    int csv_decimals;          ///< decimals in gait_strides.csv
    /// Healthy adults, approximate (Perry & Burnfield 2010; UTF-8), for the report; "" if none.
    const char* typical;
    /// Key in gait.json's symmetry_index_percent (both sides), or nullptr: the parameters a study
    /// compares, which the batch summary also gives with their SD (`NAME_sd`).
    const char* symmetry;
};

/// In gait.json's order (each side's mean/SD objects, each stride's values).
inline constexpr GaitParameter kGaitParameters[] = {
    {"stride_time_s", "Stride time", "s", &Stride::stride_time_s, &GaitSide::stride_time_s, 3, 4, "", "stride_time"},
    {"stance_percent", "Stance", "% of stride", &Stride::stance_percent, &GaitSide::stance_percent, 1, 2,
     "\xE2\x89\x88 60", "stance_percent"},
    {"swing_percent", "Swing", "% of stride", &Stride::swing_percent, &GaitSide::swing_percent, 1, 2, "\xE2\x89\x88 40",
     nullptr},
    {"flexion_initial_contact_deg", "Flexion at initial contact", "deg", &Stride::flexion_initial_contact_deg,
     &GaitSide::flexion_initial_contact_deg, 1, 2, "0\xE2\x80\x93" "5", nullptr},
    {"loading_response_peak_deg", "Loading-response peak flexion", "deg", &Stride::loading_response_peak_deg,
     &GaitSide::loading_response_peak_deg, 1, 2, "15\xE2\x80\x93" "20", nullptr},
    {"stance_min_flexion_deg", "Least flexion in stance", "deg", &Stride::stance_min_flexion_deg,
     &GaitSide::stance_min_flexion_deg, 1, 2, "0\xE2\x80\x93" "5", nullptr},
    {"flexion_toe_off_deg", "Flexion at toe-off", "deg", &Stride::flexion_toe_off_deg, &GaitSide::flexion_toe_off_deg, 1,
     2, "35\xE2\x80\x93" "40", nullptr},
    {"peak_swing_flexion_deg", "Peak swing flexion", "deg", &Stride::peak_swing_flexion_deg,
     &GaitSide::peak_swing_flexion_deg, 1, 2, "60\xE2\x80\x93" "65", "peak_swing_flexion"},
    {"peak_swing_time_percent", "Time of peak swing flexion", "% of stride", &Stride::peak_swing_time_percent,
     &GaitSide::peak_swing_time_percent, 1, 2, "70\xE2\x80\x93" "75", nullptr},
    {"range_of_motion_deg", "Range of motion over the stride", "deg", &Stride::range_of_motion_deg,
     &GaitSide::range_of_motion_deg, 1, 2, "", "range_of_motion"},
};
inline constexpr std::size_t kGaitParameterCount = std::size(kGaitParameters);

}  // namespace kneeimu
