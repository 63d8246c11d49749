// kneeimu demo: simulate, calibrate, compute angles, compare with the truth, gait, report.
#include <cstdio>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cli.hpp"

namespace kneeimu::cli {

void register_demo(CLI::App& app) {
    auto* cmd = app.add_subcommand("demo", "Simulate, calibrate, compute angles (compared with the truth), gait and the HTML report");
    auto dir = std::make_shared<std::string>("kneeimu-demo");
    cmd->add_option("-o,--output", *dir, "Folder for the outputs")->capture_default_str();
    cmd->callback([dir] {
        run_demo(*dir, {[](const std::string& text, bool notice) { fmt::print(notice ? stderr : stdout, "{}", text); }});
    });
}

}  // namespace kneeimu::cli
