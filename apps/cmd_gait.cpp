// kneeimu gait: gait events, strides, their knee-angle parameters and the clinical tests from an
// angles.csv (docs/gait.md).
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cli.hpp"
#include "progress.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu::cli {
namespace {
struct Options {
    GaitRunParams p;
    std::string report, polarity = "auto", heel_strike = "zero-crossing", side;
};
}  // namespace

void register_gait(CLI::App& app) {
    auto* cmd = app.add_subcommand("gait", "Gait events, strides and clinical tests from an angles.csv");
    auto o = std::make_shared<Options>();  // owned by the callback: lives as long as the command
    GaitRunParams& r = o->p;
    GaitParams& p = r.gait;
    auto deg = [](double hi) { return in_range(0.0, hi, "deg"); };
    cmd->add_option("--angles", r.angles_path, "angles.csv from 'kneeimu angle'")->required();
    auto* right = cmd->add_option("--angles-right", r.angles_right_path,
                                  "angles.csv of the other (right) leg: both sides and symmetry");
    cmd->add_option("--side", o->side, "Leg of --angles: left | right (the strides CSV's side column, gait.json's side)")
        ->check(one_of({"left", "right"}))
        ->excludes(right);
    cmd->add_option("-o,--output", r.gait_json_path, "gait.json to write")->required();
    cmd->add_option("--strides", r.strides_path, "Strides CSV to write [default: beside gait.json, NAME_strides.csv]");
    cmd->add_option("--min-swing-peak", p.min_swing_peak_deg_s, "Least mid-swing shank rate [deg/s]")
        ->capture_default_str()->check(in_range(1.0, 2000.0, "deg/s"));
    cmd->add_option("--min-bout-strides", p.min_bout_strides, "Strides a walking bout needs")
        ->capture_default_str()->check(in_range(1, 1000));
    cmd->add_option("--min-stride", p.min_stride_s, "Shortest plausible stride [s]")
        ->capture_default_str()->check(in_range(0.1, 10.0, "s"));
    cmd->add_option("--max-stride", p.max_stride_s, "Longest plausible stride [s]")
        ->capture_default_str()->check(in_range(0.1, 20.0, "s"));
    cmd->add_option("--stair-ascent-contact", p.stair_ascent_min_contact_deg,
                    "Stair ascent: least knee flexion at initial contact [deg]")->capture_default_str()->check(deg(180));
    cmd->add_option("--stair-ascent-extension", p.stair_ascent_min_extension_deg,
                    "Stair ascent: least extension from contact to the stance minimum [deg]")
        ->capture_default_str()->check(deg(180));
    cmd->add_option("--stair-descent-contact", p.stair_descent_max_contact_deg,
                    "Stair descent: knee flexion at initial contact below this [deg]")->capture_default_str()->check(deg(180));
    cmd->add_option("--stair-descent-flexion", p.stair_descent_min_loaded_flexion_deg,
                    "Stair descent: least flexion over 30-50 % of the stride above contact [deg]")
        ->capture_default_str()->check(deg(180));
    cmd->add_option("--min-stair-bout-strides", p.min_stair_bout_strides, "Consecutive stair strides a stair bout needs")
        ->capture_default_str()->check(in_range(1, 1000));
    cmd->add_option("--window", p.trend_window_s, "Window of walk_over_time [s]")
        ->capture_default_str()->check(in_range(1.0, 86400.0, "s"));
    cmd->add_option("--polarity", o->polarity, "Sign of the mid-swing peak: auto | positive | negative")
        ->capture_default_str()->check(one_of({"auto", "positive", "negative"}));
    cmd->add_option("--heel-strike", o->heel_strike, "Heel-strike rule: zero-crossing | first-minimum")
        ->capture_default_str()->check(one_of({"zero-crossing", "first-minimum"}));
    cmd->add_option("--report", o->report, "Also write the HTML report of this gait analysis (and SVG figures beside it)");
    cmd->callback([o] {
        GaitRunParams& r = o->p;
        GaitParams& p = r.gait;
        p.heel_strike_rule = o->heel_strike == "first-minimum" ? HeelStrikeRule::FirstMinimum : HeelStrikeRule::ZeroCrossing;
        p.polarity = o->polarity == "positive"   ? SwingPolarity::Positive
                     : o->polarity == "negative" ? SwingPolarity::Negative
                                                 : SwingPolarity::Auto;
        r.side = knee_side_from_string(o->side);
        if (p.min_stride_s >= p.max_stride_s)
            throw UsageError("--min-stride", fmt::format("{} s is not below --max-stride {} s", p.min_stride_s, p.max_stride_s));
        if (!o->report.empty()) {
            check_report_outputs(o->report, true, {r.angles_path, r.angles_right_path});  // before gait.json is written
            r.other_outputs = {o->report, report_figure_path(o->report, "angle"), report_figure_path(o->report, "cycle")};
        }
        TerminalProgress progress("gait");  // stderr on a terminal only
        r.progress = [&progress](const std::string& doing) { progress.set(doing); };
        const GaitRunResult g = run_gait(r);
        progress.stop();
        r.progress = nullptr;  // it points at `progress`
        fmt::print("{}", gait_side_text(g.left, g.left.side ? fmt::format("{}: ", to_string(*g.left.side)) : ""));
        if (g.right) fmt::print("{}", gait_side_text(*g.right, "right: "));
        fmt::print("gait written to {} and {}\n", r.gait_json_path, g.strides_path);
        print_notices(g.notices);
        if (o->report.empty()) return;
        ReportInputs in;
        in.angles_csv = r.angles_path;
        in.angles_right_csv = r.angles_right_path;
        in.gait_json = r.gait_json_path;
        fmt::print("{}", report_text(write_report(in, o->report)));
    });
}

}  // namespace kneeimu::cli
