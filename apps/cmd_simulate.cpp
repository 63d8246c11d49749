// kneeimu simulate: the project's own ground truth, as files.
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/simulate.hpp"

namespace kneeimu::cli {
namespace {

SimMotion parse_motion(const std::string& s) {
    if (s == "calibration") return SimMotion::Calibration;
    if (s == "walking") return SimMotion::Walking;
    if (s == "sit-to-stand") return SimMotion::SitToStand;
    if (s == "static-hold") return SimMotion::StaticHold;
    if (s == "stairs") return SimMotion::Stairs;
    throw UsageError("--motion", "unknown motion '" + s + "'");
}

SimMounting parse_mounting(const std::string& s) {
    if (s == "upright") return SimMounting::Upright;
    if (s == "upside-down") return SimMounting::UpsideDown;
    if (s == "random") return SimMounting::Random;
    throw UsageError("--mounting", "unknown mounting '" + s + "'");
}

}  // namespace

void register_simulate(CLI::App& app) {
    auto* sim = app.add_subcommand("simulate", "Write a simulated thigh+shank recording and its truth");
    struct Options {
        SimConfig sc;
        std::string motion = "walking", mounting = "upright", side = "left", prefix;
        bool realistic = false;
    };
    auto o = std::make_shared<Options>();  // owned by the callback: lives as long as the command
    auto& [sc, motion, mounting, side, prefix, realistic] = *o;
    sim->add_option("--motion", motion, "calibration | walking | sit-to-stand | static-hold | stairs")
        ->capture_default_str()->check(one_of({"calibration", "walking", "sit-to-stand", "static-hold", "stairs"}));
    sim->add_option("--duration", sc.duration_s, "Length [s]")->capture_default_str()->check(in_range(0.01, 86400.0, "s"));
    sim->add_option("--rate", sc.rate_hz, "Sample rate [Hz]")->capture_default_str()->check(in_range(kMinSampleRateHz, 2000.0, "Hz"));
    sim->add_option("--mounting", mounting, "upright | upside-down | random")
        ->capture_default_str()->check(one_of({"upright", "upside-down", "random"}));
    sim->add_option("--mounting-seed", sc.mounting_seed, "Seed of the mounting (same seed = same mounting)")
        ->capture_default_str()->check(in_range(0.0, 1.8e19));
    sim->add_option("--noise-seed", sc.noise_seed, "Seed of noise, bias and packet loss")
        ->capture_default_str()->check(in_range(0.0, 1.8e19));
    sim->add_option("--packet-loss", sc.packet_loss, "Probability of a lost packet [0..1]")
        ->capture_default_str()->check(in_range(0.0, 0.5));
    sim->add_option("--gyr-noise", sc.gyr_noise_rad_s, "Gyroscope noise [rad/s]")
        ->capture_default_str()->check(in_range(0.0, 1.0, "rad/s"));
    sim->add_option("--gyr-bias", sc.gyr_bias_rad_s, "Gyroscope bias std [rad/s]")
        ->capture_default_str()->check(in_range(0.0, 1.0, "rad/s"));
    sim->add_option("--acc-noise", sc.acc_noise_m_s2, "Accelerometer noise [m/s^2]")
        ->capture_default_str()->check(in_range(0.0, 10.0, "m/s^2"));
    sim->add_option("--start-flexion", sc.start_flexion_deg, "Walking: flexion while standing at the start [deg]")
        ->capture_default_str()->check(in_range(-20.0, 120.0, "deg"));
    sim->add_option("--stride-time", sc.stride_time_s, "Walking, stairs: duration of one gait cycle [s]")
        ->capture_default_str()->check(in_range(0.5, 5.0, "s"));
    sim->add_option("--hold-flexion", sc.hold_flexion_deg, "Static hold: flexion held [deg]")
        ->capture_default_str()->check(in_range(0.0, 140.0, "deg"));
    sim->add_option("--side", side, "left | right (the right leg is the left's mirror image)")
        ->capture_default_str()->check(one_of({"left", "right"}));
    sim->add_flag("--realistic", realistic,
                  "MTw-like sensor errors (noise density, biases, scale), soft-tissue wobble after heel strikes, "
                  "0.5 ms sample jitter and stride-to-stride variability; replaces --gyr-noise, --gyr-bias, --acc-noise");
    sim->add_option("-o,--output", prefix, "Output prefix: PREFIX_thigh.txt, PREFIX_shank.txt, PREFIX_truth.*")
        ->required();

    sim->callback([o] {
        auto& [sc, motion, mounting, side, prefix, realistic] = *o;
        // The whole recording is held in memory: at most 10^7 samples (27 h at 100 Hz).
        if (sc.duration_s * sc.rate_hz > 1e7)
            throw UsageError("--duration", fmt::format("{} s at {} Hz is {:.3g} samples; at most 1e7 are simulated",
                                                       sc.duration_s, sc.rate_hz, sc.duration_s * sc.rate_hz));
        check_outputs({prefix + "_thigh.txt", prefix + "_shank.txt", prefix + "_truth.csv", prefix + "_truth.json"}, {});
        if (realistic) {
            const SimConfig r = SimConfig::realistic();
            sc.realism = r.realism;
            sc.gyr_noise_rad_s = r.gyr_noise_rad_s;
            sc.gyr_bias_rad_s = r.gyr_bias_rad_s;
            sc.gyr_bias_walk_rad_s2 = r.gyr_bias_walk_rad_s2;
            sc.acc_noise_m_s2 = r.acc_noise_m_s2;
        }
        if (side == "left") sc.side = SimSide::Left;
        else if (side == "right") sc.side = SimSide::Right;
        else throw UsageError("--side", "unknown side '" + side + "' (left | right)");
        sc.motion = parse_motion(motion);
        sc.mounting = parse_mounting(mounting);
        write_simulation(simulate(sc), prefix);
        fmt::print("wrote {0}_thigh.txt, {0}_shank.txt, {0}_truth.csv, {0}_truth.json\n", prefix);
    });
}

}  // namespace kneeimu::cli
