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
    {"toe_off_stride_share", &GaitParams::toe_off_stride_share},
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

/// A sit-to-stand repetition's fields, in the file's order.
struct RepetitionField {
    const char* name;
    double SitToStandRep::*value;
};
inline constexpr RepetitionField kRepetitionFields[] = {
    {"start_s", &SitToStandRep::start_s},       {"standing_s", &SitToStandRep::standing_s},
    {"sit_down_start_s", &SitToStandRep::sit_down_start_s}, {"end_s", &SitToStandRep::end_s},
    {"duration_s", &SitToStandRep::duration_s}, {"stand_up_duration_s", &SitToStandRep::stand_up_duration_s},
    {"peak_flexion_deg", &SitToStandRep::peak_flexion_deg}, {"standing_flexion_deg", &SitToStandRep::standing_flexion_deg},
};

/// The mean/SD objects of a stair activity's summary, in the file's order.
struct ActivityField {
    const char* name;
    MeanSd ActivitySummary::*value;
};
inline constexpr ActivityField kActivityFields[] = {
    {"stride_time_s", &ActivitySummary::stride_time_s},
    {"flexion_initial_contact_deg", &ActivitySummary::flexion_initial_contact_deg},
    {"peak_swing_flexion_deg", &ActivitySummary::peak_swing_flexion_deg},
    {"range_of_motion_deg", &ActivitySummary::range_of_motion_deg},
};

}  // namespace kneeimu::detail
