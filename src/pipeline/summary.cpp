// The batch summary's columns: ONE table per source (the trial's row, its calibration, its
// recording, its gait), each column's name next to the value it takes, in summary.csv's order.
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/gait_parameters.hpp"
#include "pipeline/batch_internal.hpp"

namespace kneeimu::detail {

std::string num(double x) { return std::isfinite(x) ? fmt::format("{}", x) : std::string(); }

std::string one_line(std::string s) {
    for (auto& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    return s;
}

namespace {

template <class T>
struct Column {
    const char* name;
    std::string (*value)(const T&);
};

std::string count(std::size_t n) { return std::to_string(n); }

// Written by base_row and by the trial's outcome (status, error).
// "notes": what `angle` says on its terminal beside the numbers (ends left out, rates), joined by "; ".
const char* const kTrialColumns[] = {"row",   "patient", "visit", "side",  "trial",           "status",
                                     "error", "notes",   "thigh", "shank", "calibration_from"};

const Column<Calibration> kCalibrationColumns[] = {
    {"calibration_verdict", [](const Calibration& c) { return std::string(to_string(c.quality.verdict)); }},
    {"calibration_method", [](const Calibration& c) { return std::string(to_string(c.quality.axis_method)); }},
    {"j_thigh_sd_deg", [](const Calibration& c) { return num(c.quality.j_thigh_sd_deg); }},
    {"j_shank_sd_deg", [](const Calibration& c) { return num(c.quality.j_shank_sd_deg); }},
    {"o_thigh_sd_m", [](const Calibration& c) { return num(c.quality.o_thigh_sd_m); }},
    {"o_shank_sd_m", [](const Calibration& c) { return num(c.quality.o_shank_sd_m); }},
    {"axis_rms_rad_s", [](const Calibration& c) { return num(c.quality.axis_rms_rad_s); }},
    {"calibration_samples_used", [](const Calibration& c) { return count(c.quality.samples_used); }},
    {"calibration_problems",
     [](const Calibration& c) {
         std::string p;
         for (const auto& x : c.quality.problems) p += (p.empty() ? "" : "; ") + one_line(x);
         return p;
     }},
};

const Column<TrialStats> kRecordingColumns[] = {
    {"rate_hz", [](const TrialStats& s) { return num(s.rate_hz); }},
    {"duration_s", [](const TrialStats& s) { return num(s.duration_s); }},
    {"samples", [](const TrialStats& s) { return count(s.samples); }},
    {"segments", [](const TrialStats& s) { return count(s.segments); }},
    {"lost_packets", [](const TrialStats& s) { return count(s.lost_packets); }},
    {"bad_values", [](const TrialStats& s) { return count(s.bad_values); }},
    {"acc_undefined_samples", [](const TrialStats& s) { return count(s.acc_undefined_samples); }},
};

// docs/gait.md; means over the accepted strides. The per-stride parameters come from the gait
// stage's one table (kGaitParameters: NAME_mean, and NAME_sd for those a study compares), between these.
const Column<GaitSide> kGaitLeadColumns[] = {
    {"bout_count", [](const GaitSide& s) { return std::to_string(s.bout_count); }},
    {"stride_count", [](const GaitSide& s) { return count(s.strides.size()); }},
    {"excluded_stride_count", [](const GaitSide& s) { return count(s.excluded.size()); }},
    {"cadence_steps_per_min", [](const GaitSide& s) { return num(s.cadence_steps_per_min); }},
};
const Column<GaitSide> kGaitTailColumns[] = {
    {"sit_to_stand_count", [](const GaitSide& s) { return count(s.sit_to_stand.repetitions.size()); }},
};

/// The table's columns, each with the parameter it shows and whether it is the SD.
struct TableColumn {
    std::string name;
    const GaitParameter* parameter;
    bool sd;
};
const std::vector<TableColumn>& gait_table_columns() {
    static const std::vector<TableColumn> cols = [] {
        std::vector<TableColumn> c;
        for (const auto& g : kGaitParameters) {
            c.push_back({std::string(g.name) + "_mean", &g, false});
            if (g.symmetry) c.push_back({std::string(g.name) + "_sd", &g, true});
        }
        return c;
    }();
    return cols;
}

template <class T, std::size_t N>
void fill(SummaryRow& r, const Column<T> (&cols)[N], const T& x) {
    for (const auto& c : cols) r[c.name] = c.value(x);
}

}  // namespace

SummaryRow base_row(const BatchTrial& t) {
    SummaryRow r;
    r["row"] = std::to_string(t.row);
    r["patient"] = t.patient;
    r["visit"] = t.visit;
    if (t.side) r["side"] = to_string(*t.side);
    r["trial"] = t.name;
    r["thigh"] = t.thigh;
    r["shank"] = t.shank;
    r["calibration_from"] = !t.calibration.empty() ? "file" : !t.cal_thigh.empty() ? "recording" : "trial";
    return r;
}

void fill_calibration(SummaryRow& r, const Calibration& c) {
    fill(r, kCalibrationColumns, c);
    if (c.side) r["side"] = to_string(*c.side);  // the manifest's, else a calibration file's
}
void fill_recording(SummaryRow& r, const TrialStats& s) { fill(r, kRecordingColumns, s); }
void fill_gait(SummaryRow& r, const GaitSide& s) {
    fill(r, kGaitLeadColumns, s);
    for (const auto& c : gait_table_columns()) {
        const MeanSd& m = s.*(c.parameter->summary);
        r[c.name] = num(c.sd ? m.sd : m.mean);
    }
    fill(r, kGaitTailColumns, s);
}

}  // namespace kneeimu::detail

namespace kneeimu {

const std::vector<std::string>& summary_columns() {
    static const std::vector<std::string> cols = [] {
        std::vector<std::string> c(std::begin(detail::kTrialColumns), std::end(detail::kTrialColumns));
        for (const auto& x : detail::kCalibrationColumns) c.push_back(x.name);
        for (const auto& x : detail::kRecordingColumns) c.push_back(x.name);
        for (const auto& x : detail::kGaitLeadColumns) c.push_back(x.name);
        for (const auto& x : detail::gait_table_columns()) c.push_back(x.name);
        for (const auto& x : detail::kGaitTailColumns) c.push_back(x.name);
        return c;
    }();
    return cols;
}

}  // namespace kneeimu
