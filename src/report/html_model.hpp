// Internal to the report stage (html*.cpp, svg*.cpp): the inputs as read from the files of the
// earlier stages, and the pieces the HTML page and the SVG figures share.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "kneeimu/html_report.hpp"

namespace kneeimu::detail {

// uPlot, inlined at build time (cmake/report_assets.cmake, generated report_assets.cpp).
std::string_view uplot_js();
std::string_view uplot_css();
std::string_view uplot_version();

// The page's own style and script (html_assets.cpp).
std::string_view report_css();
std::string_view report_js();

/// angles.csv as written by the angle stage; columns by name. time_s and knee_flexion_deg are
/// required, gyr_only_deg, acc_only_deg (empty = undefined -> NaN) and flags optional.
struct AngleData {
    std::string path;
    std::vector<double> time_s, fused_deg, gyr_deg, acc_deg;
    std::vector<std::uint8_t> flags;
    bool has_gyr = false, has_acc = false, has_flags = false;
    std::size_t size() const { return time_s.size(); }
};
AngleData read_report_angles(const std::string& path);

/// gait.json as written by the gait stage; checked for the fields the report shows.
nlohmann::json read_report_gait(const std::string& path);

/// A run of consecutive samples whose flags have any bit of a mask.
struct Stretch {
    double start_s = 0.0, end_s = 0.0;
    std::size_t samples = 0;
};
std::vector<Stretch> flagged_stretches(const AngleData& a, std::uint8_t mask);

/// The knee curve of each accepted stride of a gait.json side (its start_s/end_s), resampled
/// at 101 points from angles.csv with the gait stage's own normalised_curve_deg.
std::vector<std::vector<double>> stride_curves(const AngleData& a, const nlohmann::json& side);

/// One knee's gait cycle, for the figures.
struct CycleSide {
    std::string name;  ///< "left", "right" or "" (one side)
    std::vector<double> mean_deg, sd_deg;
    std::vector<std::vector<double>> strides;
};

std::string svg_angle_figure(const AngleData& a, const std::string& title);
std::string svg_cycle_figure(const std::vector<CycleSide>& sides, const std::string& title);

/// Text safe inside HTML/SVG element content and attribute values.
std::string xml_escape(std::string_view s);
/// A JSON value as the page shows it: fixed `decimals`, "–" for null.
std::string format_value(const nlohmann::json& v, int decimals);

}  // namespace kneeimu::detail
