// kneeimu: the command line. Each subcommand is one run of the pipeline
// read -> align -> calibrate -> angle -> write; errors end in one line and a non-zero exit.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/report.hpp"
#include "kneeimu/simulate.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

struct InputOptions {
    std::string thigh, shank;
    double rate_hz = 0.0;
    double max_gap_s = AlignOptions{}.max_gap_s;
    bool split = false;
};

void add_input_options(CLI::App* cmd, InputOptions& in) {
    cmd->add_option("--thigh", in.thigh, "Thigh sensor file (Xsens MT Manager text export)")->required();
    cmd->add_option("--shank", in.shank, "Shank sensor file (Xsens MT Manager text export)")->required();
    cmd->add_option("--rate", in.rate_hz, "Sample rate [Hz] for files that do not state it");
    cmd->add_option("--max-gap", in.max_gap_s, "Longest run of lost/bad samples to interpolate [s]")
        ->check(CLI::NonNegativeNumber);
    cmd->add_flag("--split", in.split, "Split at longer gaps instead of failing");
}

// An output must never overwrite an input.
void check_output(const std::string& out, const std::vector<std::string>& inputs) {
    std::error_code ec;
    const auto o = fs::weakly_canonical(out, ec);
    for (const auto& in : inputs) {
        if (!in.empty() && fs::exists(in) && fs::weakly_canonical(in, ec) == o) {
            throw Error(out, "the output would overwrite the input file " + in);
        }
    }
}

std::vector<AlignedSegment> read_pair(const InputOptions& in) {
    XsensReadOptions ro;
    ro.rate_hz = in.rate_hz;
    const ImuRecording thigh = read_xsens_text(in.thigh, ro);
    const ImuRecording shank = read_xsens_text(in.shank, ro);
    AlignOptions ao;
    ao.max_gap_s = in.max_gap_s;
    ao.split = in.split;
    return align(thigh, shank, ao);
}

std::size_t count_flag(const AlignedSegment& s, std::uint8_t f) {
    std::size_t n = 0;
    for (auto x : s.flags) n += (x & f) ? 1 : 0;
    return n;
}

std::string fmt_sd_deg(double x) { return std::isfinite(x) ? fmt::format("{:.2f} deg", x) : "undetermined"; }
std::string fmt_sd_cm(double x) { return std::isfinite(x) ? fmt::format("{:.2f} cm", 100 * x) : "undetermined"; }

void print_calibration(const Calibration& c) {
    const auto& q = c.quality;
    fmt::print("  axis thigh  [{:+.4f} {:+.4f} {:+.4f}]  +- {}\n", c.j_thigh.x(), c.j_thigh.y(), c.j_thigh.z(),
               fmt_sd_deg(q.j_thigh_sd_deg));
    fmt::print("  axis shank  [{:+.4f} {:+.4f} {:+.4f}]  +- {}\n", c.j_shank.x(), c.j_shank.y(), c.j_shank.z(),
               fmt_sd_deg(q.j_shank_sd_deg));
    fmt::print("  pos thigh   [{:+.1f} {:+.1f} {:+.1f}] cm  +- {}\n", 100 * c.o_thigh_m.x(), 100 * c.o_thigh_m.y(),
               100 * c.o_thigh_m.z(), fmt_sd_cm(q.o_thigh_sd_m));
    fmt::print("  pos shank   [{:+.1f} {:+.1f} {:+.1f}] cm  +- {}\n", 100 * c.o_shank_m.x(), 100 * c.o_shank_m.y(),
               100 * c.o_shank_m.z(), fmt_sd_cm(q.o_shank_sd_m));
    fmt::print("  residual    gyroscope {:.3f} rad/s of {:.3f} rad/s motion, accelerometer {:.3f} m/s^2\n",
               q.axis_rms_rad_s, q.motion_rms_rad_s, q.position_rms_m_s2);
    fmt::print("  used        {} of {} samples; zero from {:.2f} s to {:.2f} s\n", q.samples_used, q.samples_total,
               q.zero_start_s, q.zero_end_s);
}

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
        return std::make_pair(a, b);
    } catch (const std::exception&) {
        throw Error("--zero", fmt::format("'{}' is not START:END in seconds (e.g. 0.5:2.5)", s));
    }
}

const AlignedSegment& longest(const std::vector<AlignedSegment>& segs) {
    const AlignedSegment* best = &segs.front();
    for (const auto& s : segs) {
        if (s.size() > best->size()) best = &s;
    }
    return *best;
}

Calibration run_calibrate(const InputOptions& in, const std::string& zero, const std::string& out) {
    check_output(out, {in.thigh, in.shank});
    const auto segs = read_pair(in);
    CalibrationOptions co;
    co.zero_s = parse_zero(zero);
    const Calibration cal = calibrate(longest(segs), co, {in.thigh, in.shank});
    save_calibration(out, cal);
    fmt::print("calibration written to {}\n", out);
    print_calibration(cal);
    return cal;
}

struct AngleRun {
    std::vector<AlignedSegment> segments;
    std::vector<AngleTrack> tracks;
};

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

SimMotion parse_motion(const std::string& s) {
    if (s == "calibration") return SimMotion::Calibration;
    if (s == "walking") return SimMotion::Walking;
    if (s == "sit-to-stand") return SimMotion::SitToStand;
    if (s == "static-hold") return SimMotion::StaticHold;
    throw Error("--motion", "unknown motion '" + s + "'");
}

SimMounting parse_mounting(const std::string& s) {
    if (s == "upright") return SimMounting::Upright;
    if (s == "upside-down") return SimMounting::UpsideDown;
    if (s == "random") return SimMounting::Random;
    throw Error("--mounting", "unknown mounting '" + s + "'");
}

// RMSE of the angles against the simulated truth, matched by time.
double rmse_deg(const AngleRun& run, const SimTruth& truth, double from_s) {
    const double rate = run.segments.front().rate_hz;
    double se = 0;
    std::size_t n = 0;
    for (const auto& t : run.tracks) {
        for (std::size_t k = 0; k < t.angles.size(); ++k) {
            const double time = t.segment->time_s(k);
            const auto idx = static_cast<std::size_t>(std::llround(time * rate));
            if (time < from_s || idx >= truth.knee_flexion_rad.size()) continue;
            const double e = (t.angles[k].fused_rad - truth.knee_flexion_rad[idx]) * kDeg;
            se += e * e;
            ++n;
        }
    }
    return n ? std::sqrt(se / static_cast<double>(n)) : NAN;
}

void run_demo(const std::string& dir) {
    fs::create_directories(dir);
    fmt::print("kneeimu demo: simulated calibration and walking trial, outputs in {}/\n", dir);
    SimConfig cal_cfg;
    cal_cfg.motion = SimMotion::Calibration;
    cal_cfg.duration_s = 20.0;
    cal_cfg.mounting = SimMounting::Random;
    cal_cfg.mounting_seed = 7;
    cal_cfg.noise_seed = 11;
    cal_cfg.packet_loss = 0.01;
    SimConfig trial_cfg = cal_cfg;
    trial_cfg.motion = SimMotion::Walking;
    trial_cfg.duration_s = 30.0;
    trial_cfg.noise_seed = 12;
    const std::string cal_prefix = dir + "/calibration", trial_prefix = dir + "/walk";
    write_simulation(simulate(cal_cfg), cal_prefix);
    const SimResult trial = simulate(trial_cfg);
    write_simulation(trial, trial_prefix);
    fmt::print("1. simulated: {0}_thigh.txt, {0}_shank.txt (20 s calibration motion, random mounting, 1 % "
               "packet loss) and {1}_thigh.txt, {1}_shank.txt (30 s walking), with truth files\n",
               cal_prefix, trial_prefix);

    InputOptions cin;
    cin.thigh = cal_prefix + "_thigh.txt";
    cin.shank = cal_prefix + "_shank.txt";
    fmt::print("2. kneeimu calibrate --thigh {} --shank {} -o {}/calibration.json\n", cin.thigh, cin.shank, dir);
    const Calibration cal = run_calibrate(cin, "", dir + "/calibration.json");
    const double e1 = std::acos(std::min(1.0, std::abs(cal.j_thigh.dot(trial.truth.j_thigh)))) * kDeg;
    const double e2 = std::acos(std::min(1.0, std::abs(cal.j_shank.dot(trial.truth.j_shank)))) * kDeg;
    fmt::print("   axis error against the simulated truth: thigh {:.2f} deg, shank {:.2f} deg\n", e1, e2);

    InputOptions tin = cin;
    tin.thigh = trial_prefix + "_thigh.txt";
    tin.shank = trial_prefix + "_shank.txt";
    fmt::print("3. kneeimu angle --calibration {0}/calibration.json --thigh {1} --shank {2} -o {0}/angles.csv\n",
               dir, tin.thigh, tin.shank);
    const AngleRun run = run_angle(tin, dir + "/calibration.json", {}, dir + "/angles.csv");
    fmt::print("   knee flexion RMSE against the simulated truth: {:.2f} deg (whole trial), {:.2f} deg "
               "(walking, after 4 s)\n",
               rmse_deg(run, trial.truth, 0.0), rmse_deg(run, trial.truth, 4.0));
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"kneeimu: knee flexion angle and gait from two IMUs (thigh, shank)"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "kneeimu 0.1.0");

    // simulate
    auto* sim = app.add_subcommand("simulate", "Write a simulated thigh+shank recording and its truth");
    SimConfig sc;
    std::string motion = "walking", mounting = "upright", prefix;
    sim->add_option("--motion", motion, "calibration | walking | sit-to-stand | static-hold")->capture_default_str();
    sim->add_option("--duration", sc.duration_s, "Length [s]")->capture_default_str()->check(CLI::PositiveNumber);
    sim->add_option("--rate", sc.rate_hz, "Sample rate [Hz]")->capture_default_str()->check(CLI::Range(1.0, 2000.0));
    sim->add_option("--mounting", mounting, "upright | upside-down | random")->capture_default_str();
    sim->add_option("--mounting-seed", sc.mounting_seed, "Seed of the mounting (same seed = same mounting)")
        ->capture_default_str();
    sim->add_option("--noise-seed", sc.noise_seed, "Seed of noise, bias and packet loss")->capture_default_str();
    sim->add_option("--packet-loss", sc.packet_loss, "Probability of a lost packet [0..1]")
        ->capture_default_str()->check(CLI::Range(0.0, 0.5));
    sim->add_option("--gyr-noise", sc.gyr_noise_rad_s, "Gyroscope noise [rad/s]")->capture_default_str();
    sim->add_option("--gyr-bias", sc.gyr_bias_rad_s, "Gyroscope bias std [rad/s]")->capture_default_str();
    sim->add_option("--acc-noise", sc.acc_noise_m_s2, "Accelerometer noise [m/s^2]")->capture_default_str();
    sim->add_option("--start-flexion", sc.start_flexion_deg, "Walking: flexion while standing at the start [deg]")
        ->capture_default_str();
    sim->add_option("--hold-flexion", sc.hold_flexion_deg, "Static hold: flexion held [deg]")->capture_default_str();
    sim->add_option("-o,--output", prefix, "Output prefix: PREFIX_thigh.txt, PREFIX_shank.txt, PREFIX_truth.*")
        ->required();

    // calibrate
    auto* calc = app.add_subcommand("calibrate", "Joint axes, positions and zero from a recording of leg motion");
    InputOptions cal_in;
    std::string zero, cal_out;
    add_input_options(calc, cal_in);
    calc->add_option("--zero", zero, "Straight-leg period START:END [s] (default: found at the start)");
    calc->add_option("-o,--output", cal_out, "calibration.json to write")->required();

    // angle
    auto* ang = app.add_subcommand("angle", "Knee flexion angle of a trial, with a calibration");
    InputOptions ang_in;
    std::string cal_path, ang_out;
    KneeAngleParams kp;
    add_input_options(ang, ang_in);
    ang->add_option("--calibration", cal_path, "calibration.json from 'kneeimu calibrate'")->required();
    ang->add_option("--time-constant", kp.fusion_time_constant_s, "Fusion time constant [s]")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    ang->add_option("-o,--output", ang_out, "angles.csv to write")->required();

    // demo
    auto* demo = app.add_subcommand("demo", "Simulate, calibrate and compute angles; compare with the truth");
    std::string demo_dir = "kneeimu-demo";
    demo->add_option("-o,--output", demo_dir, "Folder for the outputs")->capture_default_str();

    CLI11_PARSE(app, argc, argv);

    try {
        if (sim->parsed()) {
            sc.motion = parse_motion(motion);
            sc.mounting = parse_mounting(mounting);
            write_simulation(simulate(sc), prefix);
            fmt::print("wrote {0}_thigh.txt, {0}_shank.txt, {0}_truth.csv, {0}_truth.json\n", prefix);
        } else if (calc->parsed()) {
            run_calibrate(cal_in, zero, cal_out);
        } else if (ang->parsed()) {
            run_angle(ang_in, cal_path, kp, ang_out);
        } else if (demo->parsed()) {
            run_demo(demo_dir);
        }
    } catch (const Error& e) {
        fmt::print(stderr, "kneeimu: error: {}\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        fmt::print(stderr, "kneeimu: internal error: {}\n", e.what());
        return 2;
    }
    return 0;
}
