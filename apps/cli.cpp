// Options shared by the commands, and checks of option values: every numeric option has a
// plausible range (docs/security.md), so that an absurd value is refused with a message naming
// the option instead of reaching an allocation or a loop (`--rate 1e300`).
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu::cli {

void add_input_options(CLI::App* cmd, TrialInput& in) {
    cmd->add_option("--thigh", in.thigh_path,
                    "Thigh sensor file: Xsens .txt/.mtb, Movella DOT .csv, APDM .csv/.h5, generic CSV (format "
                    "detected from content)");
    cmd->add_option("--shank", in.shank_path, "Shank sensor file (any format, as --thigh)");
    cmd->add_option("--recording", in.recording,
                    "Instead of --thigh/--shank: PREFIX of an Xsens multi-sensor export (PREFIX-000_<DeviceID>.txt), "
                    "or one multi-device file (.mtb, APDM .csv/.h5); with --thigh-id/--shank-id or --mapping");
    cmd->add_option("--thigh-id", in.thigh_id, "Thigh device id (or APDM label) in --recording or a multi-device file");
    cmd->add_option("--shank-id", in.shank_id, "Shank device id (or APDM label) in --recording or a multi-device file");
    cmd->add_option("--mapping", in.mapping_path,
                    "Mapping file with lines thigh=ID, shank=ID (and optional recording=PREFIX), or JSON "
                    "{\"thigh\": \"ID\", \"shank\": \"ID\"}");
    cmd->add_option("--rate", in.read.rate_hz, "Sample rate [Hz] for files that do not state it");
    cmd->add_option("--columns", in.read.columns,
                    "Generic CSV column mapping: time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz");
    cmd->add_option("--gyr-unit", in.read.gyr_unit, "Gyroscope unit of a generic CSV (checked for other formats)")
        ->check(CLI::IsMember({"rad/s", "deg/s"}));
    cmd->add_option("--acc-unit", in.read.acc_unit, "Accelerometer unit of a generic CSV (checked for other formats)")
        ->check(CLI::IsMember({"m/s^2", "g"}));
    cmd->add_option("--time-unit", in.read.time_unit, "Time unit of a generic CSV's time column")
        ->check(CLI::IsMember({"s", "ms", "us"}));
    cmd->add_option("--max-gap", in.align.max_gap_s, "Longest run of lost/bad samples to interpolate [s]")
        ->check(CLI::NonNegativeNumber);
    cmd->add_flag("--split", in.align.split, "Split at longer gaps instead of failing");
}

void check_input_ranges(CLI::App* cmd) {
    // The options of add_input_options: 0 = the file states the rate.
    if (auto* o = cmd->get_option_no_throw("--rate")) o->check(rate_option());
    if (auto* o = cmd->get_option_no_throw("--max-gap")) o->check(in_range(0.0, 60.0, "s"));
}

void check_output(const std::string& out, const std::vector<std::string>& inputs) { check_not_input(out, inputs); }

namespace {
// A whole option value as a number, or nullopt.
std::optional<double> number_of(const std::string& s) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size()) return std::nullopt;
    return v;
}
}  // namespace

CLI::Validator in_range(double lo, double hi, const std::string& unit) {
    const std::string range = fmt::format("{:g}..{:g}{}", lo, hi, unit.empty() ? "" : " " + unit);
    return CLI::Validator(
        [lo, hi, range](std::string& s) -> std::string {
            const auto v = number_of(s);
            if (!v) return fmt::format("'{}' is not a number", s);
            if (!std::isfinite(*v) || *v < lo || *v > hi)
                return fmt::format("{} is outside the plausible range {}", s, range);
            return {};
        },
        "in " + range);
}

CLI::Validator rate_option() {
    const std::string range = fmt::format("{:g}..{:g} Hz", kMinSampleRateHz, kMaxSampleRateHz);
    return CLI::Validator(
        [range](std::string& s) -> std::string {
            const auto v = number_of(s);
            if (!v) return fmt::format("'{}' is not a number", s);
            if (*v != 0.0 && !readable_rate(*v))
                return fmt::format("{} is outside the plausible range {} (0: the file's rate)", s, range);
            return {};
        },
        "0 or in " + range);
}

CLI::Validator one_of(const std::vector<std::string>& values) {
    std::string list;
    for (const auto& v : values) list += (list.empty() ? "" : ", ") + v;
    return CLI::Validator(
        [values, list](std::string& s) -> std::string {
            for (const auto& v : values)
                if (s == v) return {};
            return fmt::format("'{}' is not allowed: use one of {}", s, list);
        },
        "one of " + list);
}

AxisMethod axis_method_of(const std::string& name) {
    return name == "hinge" ? AxisMethod::Hinge : name == "level" ? AxisMethod::Level : AxisMethod::Auto;
}

void print_notices(const std::vector<Notice>& notices) {
    for (const auto& n : notices) fmt::print(stderr, "kneeimu: {}: {}\n", to_string(n.level), printable(n.text));
}

}  // namespace kneeimu::cli
