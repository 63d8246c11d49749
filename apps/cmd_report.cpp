// kneeimu report: one self-contained HTML page (and SVG figures) of a trial from the files the
// earlier stages wrote; nothing is recomputed (include/kneeimu/html_report.hpp).
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cli.hpp"

namespace kneeimu::cli {
namespace {
struct Options {
    ReportInputs in;
    std::string out;
};
}  // namespace

void register_report(CLI::App& app) {
    auto* cmd = app.add_subcommand("report", "HTML report (offline, printable) and SVG figures of a trial");
    auto o = std::make_shared<Options>();  // owned by the callback: lives as long as the command
    cmd->add_option("--angles", o->in.angles_csv, "angles.csv from 'kneeimu angle'")->required();
    cmd->add_option("--angles-right", o->in.angles_right_csv,
                    "angles.csv of the right leg (its strides, with a two-sided gait.json)");
    cmd->add_option("--gait", o->in.gait_json, "gait.json from 'kneeimu gait'");
    cmd->add_option("--calibration", o->in.calibration_json, "calibration.json from 'kneeimu calibrate'");
    cmd->add_option("--title", o->in.title,
                    "Title of the page [default: the angles file's name, or its folder's for a file called angles.csv]");
    cmd->add_option("--side", o->in.side, "Knee side, named in the heading: left or right [default: side unknown]")
        ->check(one_of({"left", "right"}));
    cmd->add_option("-o,--output", o->out, "report.html to write (report_angle.svg, report_cycle.svg beside it)")
        ->required();
    cmd->callback([o] { fmt::print("{}", report_text(write_report(o->in, o->out))); });
}

}  // namespace kneeimu::cli
