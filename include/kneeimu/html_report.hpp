// Report stage: one self-contained HTML page per trial (uPlot inlined, opens offline in any
// browser, prints to a clean PDF) and static SVG figures beside it, built from the files the
// earlier stages wrote (angles.csv, gait.json, calibration.json). Nothing is recomputed: the
// report reads those files and shows their numbers.
#pragma once

#include <cstddef>
#include <string>

namespace kneeimu {

struct ReportInputs {
    std::string angles_csv;        ///< angles.csv from `kneeimu angle` (required)
    std::string angles_right_csv;  ///< the other leg's angles.csv (optional: its faint stride curves)
    std::string gait_json;         ///< gait.json from `kneeimu gait` (optional)
    std::string calibration_json;  ///< calibration.json from `kneeimu calibrate` (optional)
    std::string title;             ///< page title; default: the angles file's name
};

/// What write_report wrote.
struct ReportFiles {
    std::string html;
    std::string angle_svg;  ///< knee flexion over time
    std::string cycle_svg;  ///< gait-cycle curve with SD and normative band; empty without gait.json
};

/// `report.html` -> `report_angle.svg` / `report_cycle.svg` beside it.
std::string report_figure_path(const std::string& html_path, const std::string& suffix);

/// Reads the inputs, then writes the HTML page and the SVG figures, each atomically. Every input
/// is read and checked before anything is written: a missing or malformed file throws
/// kneeimu::Error("FILE[:LINE]", reason) and leaves no output.
ReportFiles write_report(const ReportInputs& inputs, const std::string& html_path);

/// Approximate normative knee flexion of healthy adults over the gait cycle (mean and 1 SD),
/// summarised from Kadaba et al. 1990 and Perry & Burnfield 2010 (see kNormativeSource).
struct NormativePoint {
    double percent, mean_deg, sd_deg;
};
extern const NormativePoint kNormativeKnee[];
extern const std::size_t kNormativeKneeCount;
extern const char* const kNormativeSource;
/// kNormativeKnee linearly interpolated at `percent` (0..100).
NormativePoint normative_at(double percent);

}  // namespace kneeimu
