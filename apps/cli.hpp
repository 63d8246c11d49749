// Internal to the command line: shared option handling and one registration function per
// subcommand (each in its own cmd_*.cpp). The work is the library's (kneeimu/pipeline.hpp).
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "kneeimu/pipeline.hpp"

namespace kneeimu::cli {

/// --thigh/--shank, --recording/--thigh-id/--shank-id, --mapping, reader and align options.
void add_input_options(CLI::App* cmd, TrialInput& in);
/// Adds the ranges of --rate and --max-gap to a command that called add_input_options.
void check_input_ranges(CLI::App* cmd);

/// Throws kneeimu::Error when `out` names one of `inputs`: an output never overwrites an input.
void check_output(const std::string& out, const std::vector<std::string>& inputs);

// Checks of option values; the messages name the option (CLI11 prefixes it).
/// A finite number in [lo, hi]; `unit` is shown in --help and in the message.
CLI::Validator in_range(double lo, double hi, const std::string& unit = "");
/// A reader's --rate [Hz]: 0 (the file states it) or what the readers read (readable_rate,
/// kMinSampleRateHz..kMaxSampleRateHz): a rate they would refuse is a command-line error.
CLI::Validator rate_option();
/// One of `values`, listed in the message.
CLI::Validator one_of(const std::vector<std::string>& values);

AxisMethod axis_method_of(const std::string& name);  ///< auto | hinge | level
void print_notices(const std::vector<Notice>& notices);  ///< "kneeimu: LEVEL: TEXT" on stderr

// Registration: each adds its subcommand with a callback that calls the library and prints.
void register_simulate(CLI::App& app);
void register_calibrate(CLI::App& app);
void register_angle(CLI::App& app);
void register_demo(CLI::App& app);
void register_info(CLI::App& app);
void register_gait(CLI::App& app);
void register_stream(CLI::App& app);
void register_report(CLI::App& app);
void register_batch(CLI::App& app);

}  // namespace kneeimu::cli
