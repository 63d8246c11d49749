// kneeimu calibrate: joint axes, positions and zero from a recording of leg motion.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <fmt/format.h>

#include "cli.hpp"
#include "progress.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu::cli {
namespace {

// --zero START:END
std::optional<std::pair<double, double>> parse_zero(const std::string& s) {
    if (s.empty()) return std::nullopt;
    const auto colon = s.find(':');
    try {
        if (colon == std::string::npos) throw std::invalid_argument("no colon");
        std::size_t p1 = 0, p2 = 0;
        const double a = std::stod(s.substr(0, colon), &p1);
        const double b = std::stod(s.substr(colon + 1), &p2);
        if (p1 != colon || p2 != s.size() - colon - 1) throw std::invalid_argument("trailing");
        if (!(a >= 0 && b > a && b <= 86400.0)) throw std::invalid_argument("range");
        return std::make_pair(a, b);
    } catch (const std::exception&) {
        throw UsageError("--zero", fmt::format("'{}' is not START:END in seconds with 0 <= START < END <= 86400 (e.g. 0.5:2.5)", s));
    }
}

// Freed memory kept for reuse, not returned to the system: glibc gives blocks over 128 KiB (the
// reader's buffers, the recording's growing arrays) pages of their own and unmaps them when freed,
// and every page touched anew is a page fault (~4 us here). A 60 s calibration peaks near 10 MB:
// 1036 -> ~840 page faults, ~10 % of its CPU time (issue 16.3).
void keep_freed_memory() {
#ifdef __GLIBC__
    mallopt(M_MMAP_THRESHOLD, 64 << 20);
    mallopt(M_TRIM_THRESHOLD, 128 << 20);
#endif
}

struct Options {
    CalibrateParams p;
    std::string zero, method = "auto", side;
};

}  // namespace

void register_calibrate(CLI::App& app) {
    auto* cmd = app.add_subcommand("calibrate", "Joint axes, positions and zero from a recording of leg motion");
    auto o = std::make_shared<Options>();  // owned by the callback: lives as long as the command
    add_input_options(cmd, o->p.input);
    cmd->add_option("--zero", o->zero, "Straight-leg period START:END [s] (default: found at the start)");
    cmd->add_option("--method", o->method,
                    "Axis identification: auto | hinge (Seel's gyroscope constraint) | level (principal axes "
                    "in the horizontal plane of the standing pose, for gait)")
        ->capture_default_str()
        ->check(one_of({"auto", "hinge", "level"}));
    cmd->add_option("--side", o->side, "Leg: left | right, recorded in calibration.json for angle and gait")
        ->check(one_of({"left", "right"}));
    check_input_ranges(cmd);
    cmd->add_flag("--force", o->p.options.force, "Write a calibration that fails the quality checks, marked poor");
    cmd->add_option("-o,--output", o->p.calibration_path, "calibration.json to write")->required();
    cmd->callback([o] {
        keep_freed_memory();
        o->p.options.zero_s = parse_zero(o->zero);
        o->p.options.axis_method = axis_method_of(o->method);
        o->p.side = knee_side_from_string(o->side);
        TerminalProgress progress("calibrate");  // stderr on a terminal only
        o->p.progress = [&progress](const std::string& doing) { progress.set(doing); };
        std::vector<Notice> notices;
        const Calibration cal = run_calibrate(o->p, &notices);
        progress.stop();
        o->p.progress = nullptr;  // it points at `progress`
        print_notices(notices);
        fmt::print("calibration written to {}\n{}", o->p.calibration_path, calibration_text(cal));
    });
}

}  // namespace kneeimu::cli
