// kneeimu report: one self-contained HTML page (and SVG figures) of a trial from the files the
// earlier stages wrote; nothing is recomputed (include/kneeimu/html_report.hpp).
#include <string>

#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/html_report.hpp"

namespace kneeimu::cli {

ReportFiles run_report(const ReportInputs& in, const std::string& out) {
    const ReportFiles f = write_report(in, out);
    fmt::print("report written to {} (figures {}{}{})\n", f.html, f.angle_svg, f.cycle_svg.empty() ? "" : ", ",
               f.cycle_svg);
    return f;
}

void register_report(CLI::App& app) {
    auto* cmd = app.add_subcommand("report", "HTML report (offline, printable) and SVG figures of a trial");
    static ReportInputs in;
    static std::string out;
    cmd->add_option("--angles", in.angles_csv, "angles.csv from 'kneeimu angle'")->required();
    cmd->add_option("--angles-right", in.angles_right_csv, "angles.csv of the right leg (its strides, with a two-sided gait.json)");
    cmd->add_option("--gait", in.gait_json, "gait.json from 'kneeimu gait'");
    cmd->add_option("--calibration", in.calibration_json, "calibration.json from 'kneeimu calibrate'");
    cmd->add_option("--title", in.title, "Title of the page [default: the angles file's name]");
    cmd->add_option("-o,--output", out, "report.html to write (report_angle.svg, report_cycle.svg beside it)")->required();
    cmd->callback([] { run_report(in, out); });
}

}  // namespace kneeimu::cli
