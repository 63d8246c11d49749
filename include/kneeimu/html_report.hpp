// Report stage: one self-contained HTML page per trial (uPlot inlined, opens offline in any
// browser, prints to a clean PDF) and static SVG figures beside it, built from the files the
// earlier stages wrote (angles.csv, gait.json, calibration.json). Nothing is recomputed: the
// report reads those files and shows their numbers.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "kneeimu/output_files.hpp"

namespace kneeimu {

struct ReportInputs {
    std::string angles_csv;        ///< angles.csv from `kneeimu angle` (required)
    std::string angles_right_csv;  ///< the other leg's angles.csv (optional: its faint stride curves)
    std::string gait_json;         ///< gait.json from `kneeimu gait` (optional)
    std::string calibration_json;  ///< calibration.json from `kneeimu calibrate` (optional)
    /// Page title (batch: the manifest's patient and visit; `angle --report`: the recording's
    /// name). Empty: the recording's name as the angles file tells it, see default_report_title.
    std::string title;
    /// "left" or "right" when known (the heading names the knee); empty: "side unknown" (two
    /// sides: left and right).
    std::string side;
    /// The names the page shows for the inputs; empty: their paths. For a writer that reads its
    /// own staged temporaries (batch) and shows the files as they will be called.
    struct Shown {
        std::string angles, gait, calibration;
    } shown;
};

/// The title of a report without one: the angles file's name, or its folder's when the file has
/// the generic name "angles" (batch writes OUTDIR/<patient>_<visit>/angles.csv).
std::string default_report_title(const std::string& angles_csv);

/// The name of a recording from its sensor files (or an Xsens PREFIX): their longest common
/// file-name stem, with an Xsens export's "-000_DEVICEID" ending and separators trimmed;
/// empty when the files have nothing in common.
std::string recording_title(const std::vector<std::string>& files);

/// What write_report wrote.
struct ReportFiles {
    std::string html;
    std::string angle_svg;  ///< knee flexion over time
    std::string cycle_svg;  ///< gait-cycle curve with SD and normative band; empty without gait.json
};

/// `report.html` -> `report_angle.svg` / `report_cycle.svg` beside it.
std::string report_figure_path(const std::string& html_path, const std::string& suffix);

/// Whether `path` is a regular file (not a link) that write_report wrote: a page with kneeimu's
/// generator line, or a figure that opens as kneeimu's do. For a writer that removes its own
/// earlier report (batch) and must leave a user's file of the same name alone.
bool is_kneeimu_report_file(const std::string& path);

/// The checks write_report makes of its outputs before reading anything: each path's folder
/// exists, no directory or other non-file is there, none is one of `inputs`. For a command that
/// writes its own outputs first (angle --report, gait --report): a report that could not be
/// written is refused before anything is.
void check_report_outputs(const std::string& html_path, bool with_gait, const std::vector<std::string>& inputs = {});

/// Reads the inputs, then writes the HTML page and the SVG figures, each atomically. Every input
/// is read and checked before anything is written: a missing or malformed file throws
/// kneeimu::Error("FILE[:LINE]", reason) and leaves no output.
ReportFiles write_report(const ReportInputs& inputs, const std::string& html_path);

/// The same files made in memory (every input read and checked first), for a writer that commits
/// them together with other outputs (batch --report); paths as in ReportFiles, the page first.
std::vector<detail::OutputFile> report_outputs(const ReportInputs& inputs, const std::string& html_path);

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
