// kneeimu stream: the knee angle live, from samples on stdin to lines on stdout (docs/stream.md).
// The options; the run is the stream stage's (kneeimu::run_stream).
#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/stream.hpp"

namespace kneeimu::cli {
namespace {

void run(const StreamRunOptions& a) {
    // The outputs are not any input and not each other (the command line's common check), said
    // before the options' own errors: an output that would overwrite an input matters most.
    if (!a.output_path.empty()) check_output(a.output_path, {a.calibration_path, a.save_calibration_path});
    if (!a.save_calibration_path.empty()) check_output(a.save_calibration_path, {a.calibration_path});
    check_stream_options(a);
    run_stream(a);
}

}  // namespace

void register_stream(CLI::App& app) {
    auto* cmd = app.add_subcommand("stream", "Knee angle live: samples on stdin, one angle line per sample on stdout");
    static StreamRunOptions a;
    cmd->add_option("--calibration", a.calibration_path, "calibration.json from 'kneeimu calibrate'");
    cmd->add_option("--calibrate-seconds", a.calibrate_s,
                    "Calibrate on the first N seconds of the stream instead (needs --rate) [1, 600]");
    cmd->add_option("-o,--output", a.output_path, "Angle lines into FILE instead of stdout (written as they come)");
    cmd->add_option("--save-calibration", a.save_calibration_path, "With --calibrate-seconds: calibration.json to write");
    cmd->add_option("--columns", a.columns,
                    "basic (time_s,knee_flexion_deg,flags) | full (angles.csv's columns, readable by 'kneeimu gait')")
        ->capture_default_str();
    cmd->add_option("--format", a.format, "csv | xsens-interleaved")->capture_default_str();
    cmd->add_option("--rate", a.rate_hz, "Sample rate [Hz] in [1, 10000] (default: the calibration's)");
    cmd->add_option("--max-gap", a.max_gap_s, "Longest gap bridged by interpolation [s] in [0, 10]; longer gaps restart")
        ->capture_default_str();
    cmd->add_option("--window", a.reorder_window, "xsens-interleaved: reorder window [packets] in [1, 1024]")
        ->capture_default_str();
    cmd->add_option("--thigh-id", a.thigh_id, "xsens-interleaved: the thigh sensor's id (first field)");
    cmd->add_option("--shank-id", a.shank_id, "xsens-interleaved: the shank sensor's id (first field)");
    cmd->add_option("--time-constant", a.params.fusion_time_constant_s, "Fusion time constant [s] in [0, 100]")
        ->capture_default_str();
    cmd->add_flag("--force", a.force, "Use the calibration although --thigh-id/--shank-id are not its devices, thigh and shank "
                  "appear exchanged or paired at other instants, or the gyroscopes' scale disagrees with the "
                  "accelerometers'");
    cmd->add_flag("--events", a.events,
                  "Also print gait events: '#event,heel_strike|toe_off,TIME_S' lines (delayed, see docs/stream.md)");
    cmd->callback([] { run(a); });
}

}  // namespace kneeimu::cli
