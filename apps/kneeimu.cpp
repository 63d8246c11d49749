// kneeimu: the command line. Each subcommand is one run of the pipeline
// read -> align -> calibrate -> angle -> gait -> write; errors end in one line and a non-zero exit.
#include <exception>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"

int main(int argc, char** argv) {
    using namespace kneeimu::cli;
    CLI::App app{"kneeimu: knee flexion angle and gait from two IMUs (thigh, shank)"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "kneeimu 0.1.0");
    register_simulate(app);
    register_calibrate(app);
    register_angle(app);
    register_demo(app);
    register_info(app);
    register_gait(app);
    register_stream(app);
    register_report(app);
    register_batch(app);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const kneeimu::Error& e) {
        fmt::print(stderr, "kneeimu: error: {}\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        fmt::print(stderr, "kneeimu: internal error: {}\n", e.what());
        return 2;
    }
    return 0;
}
