// kneeimu angle: the knee flexion angle of a trial, with a calibration.
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli.hpp"
#include "progress.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu::cli {
namespace {
struct Options {
    AngleParams p;
    std::string report, side;
};
}  // namespace

void register_angle(CLI::App& app) {
    auto* cmd = app.add_subcommand("angle", "Knee flexion angle of a trial, with a calibration");
    auto o = std::make_shared<Options>();  // owned by the callback: lives as long as the command
    AngleParams& p = o->p;
    add_input_options(cmd, p.input);
    cmd->add_option("--calibration", p.calibration_path, "calibration.json from 'kneeimu calibrate'")->required();
    cmd->add_flag("--force", p.force, "Use the calibration although it was made with other sensors (device ids), thigh and shank "
                  "appear exchanged or paired at other instants, or the gyroscopes' scale disagrees with the "
                  "accelerometers'");
    check_input_ranges(cmd);
    cmd->add_option("--time-constant", p.angle.fusion_time_constant_s, "Fusion time constant [s]")
        ->capture_default_str()->check(in_range(0.0, 60.0, "s"));
    cmd->add_option("-o,--output", p.angles_path, "angles.csv to write (angles.mot: OpenSim motion file)")->required();
    cmd->add_option("--side", o->side,
                    "Leg: left | right (the .mot column knee_angle_l / knee_angle_r) [default: the calibration's]")
        ->check(one_of({"left", "right"}));
    cmd->add_option("--report", o->report, "Also write the HTML report of these angles (and SVG figures beside it)");
    cmd->callback([o] {
        AngleParams& p = o->p;
        if (!o->report.empty() && is_mot_path(p.angles_path))
            throw UsageError(p.angles_path, "--report needs an angles.csv output, not .mot");
        p.side = knee_side_from_string(o->side);
        // Every output (the report's figures too) distinct, none an input, each replaceable:
        // checked before the trial is read.
        if (!o->report.empty()) {
            check_report_outputs(o->report, false, {p.calibration_path});
            p.other_outputs = {o->report, report_figure_path(o->report, "angle")};
        }
        TerminalProgress progress("angle");  // stderr on a terminal only
        p.progress = [&progress](const std::string& doing) { progress.set(doing); };
        const AngleResult r = run_angle(p);
        progress.stop();
        p.progress = nullptr;  // it points at `progress`
        print_notices(r.notices);
        fmt::print("{}", angle_result_text(p.angles_path, r.stats));
        if (o->report.empty()) return;
        ReportInputs in;
        in.angles_csv = p.angles_path;
        in.calibration_json = p.calibration_path;
        in.title = recording_title({p.input.recording, p.input.thigh_path, p.input.shank_path});
        if (r.side) in.side = to_string(*r.side);  // --side, else the calibration's
        fmt::print("{}", report_text(write_report(in, o->report)));
    });
}

}  // namespace kneeimu::cli
