// kneeimu angle: the knee flexion angle of a trial, with a calibration.
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/html_report.hpp"
#include "kneeimu/mot.hpp"

namespace kneeimu::cli {

namespace {
KneeSide g_mot_side = KneeSide::right;  // --side: the .mot column (knee_angle_r / knee_angle_l)
}  // namespace

AngleRun run_angle(const InputOptions& in, const std::string& cal_path, const KneeAngleParams& params,
                   const std::string& out) {
    check_output(out, {in.thigh, in.shank, cal_path});
    const Calibration cal = load_calibration(cal_path);
    AngleRun run;
    run.segments = read_pair(in);
    if (cal.rate_hz > 0 && std::abs(run.segments.front().rate_hz - cal.rate_hz) > 0.01 * cal.rate_hz) {
        fmt::print(stderr, "kneeimu: note: trial at {:.1f} Hz, calibration recorded at {:.1f} Hz\n",
                   run.segments.front().rate_hz, cal.rate_hz);
    }
    for (const auto& seg : run.segments) run.tracks.push_back({&seg, estimate_angles(seg, cal, params)});
    if (out.size() >= 4 && out.compare(out.size() - 4, 4, ".mot") == 0)
        write_angles_mot(out, run.tracks, g_mot_side);  // OpenSim, flexion negative
    else
        write_angles_csv(out, run.tracks);
    std::size_t n = 0, lost = 0, bad = 0, acc_undef = 0;
    for (const auto& t : run.tracks) {
        n += t.angles.size();
        lost += count_flag(*t.segment, kFlagLostPacket);
        bad += count_flag(*t.segment, kFlagBadValue);
        for (const auto& a : t.angles) acc_undef += (a.flags & kFlagAccUndefined) ? 1 : 0;
    }
    fmt::print("angles written to {}: {} samples in {} segment(s); {} lost packets and {} bad values "
               "interpolated; {} samples gyroscope-only\n",
               out, n, run.tracks.size(), lost, bad, acc_undef);
    return run;
}

void register_angle(CLI::App& app) {
    auto* cmd = app.add_subcommand("angle", "Knee flexion angle of a trial, with a calibration");
    static InputOptions in;
    static std::string cal_path, out, report;
    static KneeAngleParams params;
    add_input_options(cmd, in);
    cmd->add_option("--calibration", cal_path, "calibration.json from 'kneeimu calibrate'")->required();
    cmd->add_option("--time-constant", params.fusion_time_constant_s, "Fusion time constant [s]")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("-o,--output", out, "angles.csv to write (angles.mot: OpenSim motion file)")->required();
    cmd->add_option("--side", g_mot_side, "Knee side for .mot output: right (knee_angle_r, default) or left")
        ->transform(CLI::CheckedTransformer(std::map<std::string, KneeSide>{{"left", KneeSide::left},
                                                                            {"right", KneeSide::right}}));
    cmd->add_option("--report", report, "Also write the HTML report of these angles (and SVG figures beside it)");
    cmd->callback([] {
        const bool mot = out.size() >= 4 && out.compare(out.size() - 4, 4, ".mot") == 0;
        if (!report.empty() && mot) throw Error(out, "--report needs an angles.csv output, not .mot");
        if (!report.empty()) check_output(report, {in.thigh, in.shank, cal_path, out});
        run_angle(in, cal_path, params, out);
        if (report.empty()) return;
        ReportInputs r;
        r.angles_csv = out;
        r.calibration_json = cal_path;
        run_report(r, report);
    });
}

}  // namespace kneeimu::cli
