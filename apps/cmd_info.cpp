// kneeimu info: what a sensor file holds (format, devices, rate, channels, samples, time span,
// lost packets, bad values), as text or JSON (like ffprobe).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu::cli {
namespace {
struct Options {
    std::vector<std::string> files;
    bool json = false;
    ReadOptions read;
};
}  // namespace

void register_info(CLI::App& app) {
    auto* cmd = app.add_subcommand("info", "What sensor files hold: format, devices, rate, channels, samples, "
                                           "time span, lost packets, bad values");
    auto o = std::make_shared<Options>();  // owned by the callback: lives as long as the command
    cmd->add_option("FILE", o->files, "Sensor files (any supported format)")->required();
    cmd->add_flag("--json", o->json, "Print JSON instead of text");
    cmd->add_option("--rate", o->read.rate_hz, "Sample rate [Hz] for files that do not state it")
        ->check(rate_option());
    cmd->add_option("--columns", o->read.columns, "Generic CSV column mapping (see 'angle --help')");
    cmd->add_option("--gyr-unit", o->read.gyr_unit, "Generic CSV gyroscope unit")->check(one_of({"rad/s", "deg/s"}));
    cmd->add_option("--acc-unit", o->read.acc_unit, "Generic CSV accelerometer unit")->check(one_of({"m/s^2", "g"}));
    cmd->add_option("--time-unit", o->read.time_unit, "Generic CSV time unit")->check(one_of({"s", "ms", "us"}));
    cmd->callback([o] {
        const auto& files = o->files;
        std::vector<std::string> json_files;
        std::optional<Error> first_error;
        std::size_t n_errors = 0;
        for (const auto& f : files) {
            try {
                const FileSummary s = probe_imu(f, o->read);
                if (o->json) json_files.push_back(file_summary_json(s));
                else fmt::print("{}", file_summary_text(s));
            } catch (const UsageError&) {
                throw;  // the command line's (--columns), not this file's: exit 2
            } catch (const Error& e) {
                if (!first_error) first_error = e;
                ++n_errors;
                if (o->json)
                    json_files.push_back(fmt::format("{{\"path\": {}, \"error\": {}}}", json_string(f), json_string(e.what())));
                else if (files.size() > 1) fmt::print(stderr, "kneeimu: error: {}\n", e.what());
            }
        }
        if (o->json) {
            fmt::print("{{\"files\": [");
            for (std::size_t i = 0; i < json_files.size(); ++i) fmt::print("{}\n  {}", i ? "," : "", json_files[i]);
            fmt::print("\n]}}\n");
        }
        // One file: its error is the one line on stderr (naming the file); several: one line per
        // unreadable file above, then this summary.
        if (n_errors > 0 && files.size() == 1) throw *first_error;
        if (n_errors > 0) throw Error("", fmt::format("{} of {} file(s) could not be read", n_errors, files.size()));
    });
}

}  // namespace kneeimu::cli
