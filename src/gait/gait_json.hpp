// Internal to the gait stage: what gait.json's writer (gait_io.cpp) and reader
// (gait_json_load.cpp) share.
#pragma once

#include "kneeimu/gait.hpp"

namespace kneeimu::detail {

/// gait.json's "parameters": the analysis settings it records, in the file's order. One of
/// `real` and `whole` is set; neither: heel_strike_rule (a word).
struct GaitSetting {
    const char* name;
    double GaitParams::*real = nullptr;
    int GaitParams::*whole = nullptr;
};
inline constexpr GaitSetting kGaitSettings[] = {
    {"smoothing_window_s", &GaitParams::smoothing_window_s},
    {"min_swing_peak_deg_s", &GaitParams::min_swing_peak_deg_s},
    {"peak_half_window_s", &GaitParams::peak_half_window_s},
    {"heel_strike_window_s", &GaitParams::heel_strike_window_s},
    {"heel_strike_rule"},
    {"toe_off_window_s", &GaitParams::toe_off_window_s},
    {"min_half_window_s", &GaitParams::min_half_window_s},
    {"min_stride_s", &GaitParams::min_stride_s},
    {"max_stride_s", &GaitParams::max_stride_s},
    {"min_bout_strides", nullptr, &GaitParams::min_bout_strides},
    {"min_swing_flexion_deg", &GaitParams::min_swing_flexion_deg},
    {"min_stance_percent", &GaitParams::min_stance_percent},
    {"max_stance_percent", &GaitParams::max_stance_percent},
    {"loading_response_percent", &GaitParams::loading_response_percent},
    {"trend_window_s", &GaitParams::trend_window_s},
    {"stair_ascent_min_contact_deg", &GaitParams::stair_ascent_min_contact_deg},
    {"stair_ascent_min_extension_deg", &GaitParams::stair_ascent_min_extension_deg},
    {"stair_descent_max_contact_deg", &GaitParams::stair_descent_max_contact_deg},
    {"stair_descent_min_loaded_flexion_deg", &GaitParams::stair_descent_min_loaded_flexion_deg},
    {"stair_descent_window_start_percent", &GaitParams::stair_descent_window_start_percent},
    {"stair_descent_window_end_percent", &GaitParams::stair_descent_window_end_percent},
    {"min_stair_bout_strides", nullptr, &GaitParams::min_stair_bout_strides},
};

}  // namespace kneeimu::detail
