// Accuracy benchmark: knee flexion error against truth, for simulated hinges (every mounting,
// start posture, long hold, packet loss) and the real recording in ../shared (Vicon reference),
// swept over the fusion time constant. Prints one table (markdown) and the chosen default.
// Then (issue 12) distributions over random cases of the realistic simulator (SimRealism: MTw
// sensor errors, soft tissue, jitter, gait variability), per scenario: median, p95 and worst of
// the fused angle's RMSE and offset-removed RMSE, calibrated from a separate calibration recording
// and from the walking trial itself, with the cases whose calibration was refused or flipped.
// Options: --cases N (default 100 per scenario), --quick (20 cases), --jobs N (threads, default 1),
// --grid-only (skip the fixed cases above), --methods (only the table of axis method x scenario; --methods-real its real rows only,
// issue 13: simulated grid median / p95 / worst and each real trial and shank sensor; with the
// orientation-based angle, the reliability-weighted fusions, the per-recording axis choice and the
// prosthesis gyro data's axes: docs/accuracy.md), --oracle (only the ORACLE table: the real walk with
// the axes and positions fitted to Vicon, a bound that reads the reference, never a method; also
// printed after --methods' real rows).
#include <algorithm>
#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <optional>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"

#include "accuracy_common.hpp"
#include "support/sim_cases.hpp"

namespace {

SimConfig cfg(SimMotion m, double s, SimMounting mount, std::uint64_t seed, std::uint64_t noise) {
    return test::sim_config(m, s, mount, seed, noise);
}

Scenario simulated(const std::string& name, SimConfig trial_cfg, double score_from_s) {
    SimConfig cc = trial_cfg;
    cc.motion = SimMotion::Calibration;
    cc.duration_s = 20.0;
    cc.noise_seed = trial_cfg.noise_seed + 1000;
    cc.packet_loss = 0.0;
    const SimResult cs = simulate(cc);
    const SimResult ts = simulate(trial_cfg);
    Scenario s{name, align(ts.thigh, ts.shank).front(), calibrate(align(cs.thigh, cs.shank).front()), {}};
    auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDegPerRad;
    };
    s.axis_error_deg = std::max(angle(s.cal.j_thigh, cs.truth.j_thigh), angle(s.cal.j_shank, cs.truth.j_shank));
    for (std::size_t k = 0; k < s.trial.size(); ++k) {
        const double t = s.trial.time_s(k);
        const auto idx = static_cast<std::size_t>(std::llround(t * s.trial.rate_hz));
        s.ref_deg.push_back(t >= score_from_s ? ts.truth.knee_flexion_rad[idx] * kDegPerRad : NAN);
    }
    return s;
}

// ../shared/data/neura-walk-left: calibrated from the trial itself, zero from its standing start,
// scored over the walking bout (frames 1120-2074, 1-based).
bool real_walk(Scenario& s) {
    const std::string dir = std::string(KNEEIMU_SHARED_DIR) + "/data/neura-walk-left/";
    if (!std::filesystem::exists(dir)) return false;
    const auto thigh = read_xsens_text(dir + "S02-Trial-Walk-1-000_00B40C45.txt");
    const auto shank = read_xsens_text(dir + "S02-Trial-Walk-1-000_00B40C44.txt");
    s.name = "real: neura-walk-left (calibrated on the trial)";
    s.trial = align(thigh, shank).front();
    s.cal = calibrate(s.trial, {}, {thigh.source, shank.source});
    std::ifstream in(dir + "S02-Trial-Walk-1-vicon-left-knee-flexion.csv");
    std::string line;
    std::getline(in, line);
    std::vector<double> vicon;
    while (std::getline(in, line)) vicon.push_back(std::stod(line.substr(line.find(',') + 1)));
    for (std::size_t k = 0; k < s.trial.size(); ++k) {
        const std::size_t frame = k + 1;
        s.ref_deg.push_back(frame >= 1120 && frame <= 2074 && k < vicon.size() ? vicon[k] : NAN);
    }
    return true;
}

Metrics score(const Scenario& s, double tau, KneeAngleParams p = {}) {
    p.fusion_time_constant_s = tau;
    const auto a = estimate_angles(s.trial, s.cal, p);
    std::vector<double> e, r;
    for (std::size_t k = 0; k < a.size(); ++k) {
        if (std::isnan(s.ref_deg[k])) continue;
        e.push_back(a[k].fused_rad * kDegPerRad);
        r.push_back(s.ref_deg[k]);
    }
    return compare(e, r);
}

void fixed_cases();

struct CaseResult {
    // [0]: calibrated from the calibration recording, [1]: from the trial itself.
    std::array<std::optional<Metrics>, 2> m;
    std::array<std::string, 2> refused;  // the reason, when calibrate threw
    std::array<bool, 2> axis_flipped{false, false};  // a calibrated axis > 90 deg from the true one
    double acc_sd_deg = NAN;             // offset-removed RMSE of the accelerometer-only angle (cal [0])
};

CaseResult run_case(const GridScenario& g, int i) {
    CaseResult r;
    const double trial_s = 20.0;
    SimConfig tc = grid_config(g, i, g.motion, trial_s);
    SimConfig cc = grid_config(g, i, SimMotion::Calibration, 20.0);
    cc.noise_seed = tc.noise_seed + 1;
    const SimResult ts = simulate(tc), cs = simulate(cc);
    const AlignedSegment trial = align(ts.thigh, ts.shank).front();
    const AlignedSegment calrec = align(cs.thigh, cs.shank).front();
    // Scored: walking from the first stride on (after the 2 s still start), sit-to-stand all.
    const double from_s = g.motion == SimMotion::Walking ? 3.0 : 0.0;
    for (int which = 0; which < 2; ++which) {
        Calibration cal;
        try {
            cal = calibrate(which == 0 ? calrec : trial);
        } catch (const Error& e) {
            r.refused[which] = e.what();
            continue;
        }
        auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
            return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDegPerRad;
        };
        r.axis_flipped[which] = angle(cal.j_thigh, ts.truth.j_thigh) > 90.0 || angle(cal.j_shank, ts.truth.j_shank) > 90.0;
        const auto a = estimate_angles(trial, cal, {});
        std::vector<double> e, ref, acc_e, acc_r;
        for (std::size_t k = 0; k < a.size(); ++k) {
            const double t = trial.time_s(k);
            if (t < from_s) continue;
            const auto idx = static_cast<std::size_t>(std::llround(t * trial.rate_hz));
            e.push_back(a[k].fused_rad * kDegPerRad);
            ref.push_back(ts.truth.knee_flexion_rad[idx] * kDegPerRad);
            if (std::isfinite(a[k].acc_rad)) {
                acc_e.push_back(a[k].acc_rad * kDegPerRad);
                acc_r.push_back(ref.back());
            }
        }
        r.m[which] = compare(e, ref);
        if (which == 0 && acc_e.size() > 10) r.acc_sd_deg = compare(acc_e, acc_r).rmse_offset_removed;
    }
    return r;
}

std::string dist(const std::vector<double>& v) {
    if (v.empty()) return "- | - | -";
    return fmt::format("{:.2f} | {:.2f} | {:.2f}", quantile(v, 0.5), quantile(v, 0.95), *std::max_element(v.begin(), v.end()));
}

// High-frequency content (the signal minus its centred 9-sample mean at 100 Hz: roughly above
// 11 Hz) of the gyroscope and accelerometer while walking: the real MTw trial in ../shared against
// the simulator with and without soft tissue. This is what sizes SimRealism::mtw()'s wobble.
void high_frequency_table() {
    auto hf = [](const ImuRecording& r, std::size_t a, std::size_t b) {
        double sg = 0, sa = 0;
        std::size_t n = 0;
        for (std::size_t k = a + 4; k + 4 < b && k + 4 < r.size(); ++k) {
            Eigen::Vector3d mg = Eigen::Vector3d::Zero(), ma = Eigen::Vector3d::Zero();
            for (std::size_t d = k - 4; d <= k + 4; ++d) {
                mg += r.gyr_rad_s[d] / 9.0;
                ma += r.acc_m_s2[d] / 9.0;
            }
            sg += (r.gyr_rad_s[k] - mg).squaredNorm();
            sa += (r.acc_m_s2[k] - ma).squaredNorm();
            ++n;
        }
        return fmt::format("{:.2f} | {:.1f}", std::sqrt(sg / n), std::sqrt(sa / n));
    };
    fmt::print("\n## High-frequency content while walking (above ~11 Hz): RMS of |gyr| [rad/s] | |acc| [m/s^2]\n\n");
    fmt::print("| recording | thigh gyr | thigh acc | shank gyr | shank acc |\n|---|---|---|---|---|\n");
    const std::string dir = std::string(KNEEIMU_SHARED_DIR) + "/data/neura-walk-left/";
    if (std::filesystem::exists(dir)) {
        const auto th = read_xsens_text(dir + "S02-Trial-Walk-1-000_00B40C45.txt");
        const auto sh = read_xsens_text(dir + "S02-Trial-Walk-1-000_00B40C44.txt");
        fmt::print("| real: neura-walk-left, walking bout (samples 1120-2074) | {} | {} |\n", hf(th, 1120, 2074), hf(sh, 1120, 2074));
    }
    for (double scale : {0.0, 0.5, 1.0}) {
        SimConfig c = SimConfig::realistic();
        c.duration_s = 20.0;
        c.mounting = SimMounting::Upright;
        c.realism.tissue_displacement_m *= scale;
        c.realism.tissue_rotation_rad *= scale;
        const SimResult s = simulate(c);
        fmt::print("| sim: realistic sensors, tissue x{:.1f} of the preset (5-20 s) | {} | {} |\n", scale, hf(s.thigh, 500, 2000),
                   hf(s.shank, 500, 2000));
    }
}

void run_grid(int cases, int jobs) {
    high_frequency_table();
    std::vector<GridScenario> grid;
    auto add = [&](std::string name, auto f) { add_scenario(grid, std::move(name), f); };
    add("walk L random, legacy noise, no tissue (today's simulator)", [](GridScenario& g) { g.realistic_sensors = false, g.tissue_scale = 0.0; });
    add("walk L random, legacy noise, tissue", [](GridScenario& g) { g.realistic_sensors = false; });
    add("walk L random, realistic sensors, no tissue", [](GridScenario& g) { g.tissue_scale = 0.0; });
    add("walk L random, realistic, light tissue (0.5 mm, 0.5 deg)", [](GridScenario& g) { g.tissue_scale = 0.25; });
    add("walk L random, realistic, half tissue (1 mm, 1 deg)", [](GridScenario& g) { g.tissue_scale = 0.5; });
    add("walk L random, realistic (sensors + tissue)", [](GridScenario&) {});
    add("walk R random, realistic", [](GridScenario& g) { g.side = SimSide::Right; });
    add("walk L upright, realistic", [](GridScenario& g) { g.mounting = SimMounting::Upright; });
    add("walk R upright, realistic", [](GridScenario& g) { g.mounting = SimMounting::Upright, g.side = SimSide::Right; });
    add("walk L upside-down, realistic", [](GridScenario& g) { g.mounting = SimMounting::UpsideDown; });
    add("walk R upside-down, realistic", [](GridScenario& g) { g.mounting = SimMounting::UpsideDown, g.side = SimSide::Right; });
    for (double rate : {40.0, 60.0, 200.0})
        add(fmt::format("walk L random, realistic, {:.0f} Hz", rate), [rate](GridScenario& g) { g.rate_hz = rate; });
    add("walk R random, realistic, 40 Hz", [](GridScenario& g) { g.rate_hz = 40.0, g.side = SimSide::Right; });
    add("sit-to-stand L random, realistic", [](GridScenario& g) { g.motion = SimMotion::SitToStand; });
    add("sit-to-stand R random, realistic, 40 Hz", [](GridScenario& g) {
        g.motion = SimMotion::SitToStand, g.side = SimSide::Right, g.rate_hz = 40.0;
    });

    fmt::print("\n## Realistic simulator: fused knee flexion error over {} random cases per scenario\n\n", cases);
    fmt::print("Each case: its own mounting (seed), noise, stride time 0.95-1.35 s and knee scale 0.8-1.1; a 20 s "
               "trial (walking: scored from 3 s on) and a 20 s calibration recording of the same mounting. "
               "RMSE [deg] against truth: median | p95 | worst. \"off\": offset removed. Refused: calibrate threw; "
               "axis sign wrong: a calibrated axis more than 90 deg from the true one (the sign decision failed); "
               "anti-correlated: the angle's correlation with the truth below 0 (flexion reads negative). acc SD: offset-removed RMSE of the accelerometer-only "
               "angle (median).\n\n");
    fmt::print("| scenario | calibrated from | RMSE med | p95 | worst | RMSE off med | p95 | worst | refused | axis sign wrong | anti-correlated | acc SD |\n");
    fmt::print("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& g : grid) {
        std::vector<CaseResult> res(static_cast<std::size_t>(cases));
        std::vector<std::future<void>> pending;
        std::atomic<int> next{0};
        auto worker = [&] {
            for (int i = next++; i < cases; i = next++) res[static_cast<std::size_t>(i)] = run_case(g, i);
        };
        for (int t = 1; t < jobs; ++t) pending.push_back(std::async(std::launch::async, worker));
        worker();
        for (auto& f : pending) f.get();
        std::vector<double> acc;
        for (const auto& r : res)
            if (std::isfinite(r.acc_sd_deg)) acc.push_back(r.acc_sd_deg);
        for (int which = 0; which < 2; ++which) {
            std::vector<double> rmse, off;
            std::vector<std::string> refused, flipped, axis_flipped;
            for (int i = 0; i < cases; ++i) {
                const auto& r = res[static_cast<std::size_t>(i)];
                if (!r.m[which]) {
                    refused.push_back(std::to_string(i));
                    continue;
                }
                if (!(r.m[which]->r > 0.0)) flipped.push_back(std::to_string(i));
                if (r.axis_flipped[which]) axis_flipped.push_back(std::to_string(i));
                rmse.push_back(r.m[which]->rmse);
                off.push_back(r.m[which]->rmse_offset_removed);
            }
            auto list = [](const std::vector<std::string>& v) {
                if (v.empty()) return std::string("0");
                std::string s = fmt::format("{} (cases", v.size());
                for (std::size_t k = 0; k < v.size() && k < 8; ++k) s += " " + v[k];
                return s + (v.size() > 8 ? " ...)" : ")");
            };
            fmt::print("| {} | {} | {} | {} | {} | {} | {} | {} |\n", which == 0 ? g.name : "", which == 0 ? "calibration rec." : "the trial",
                       dist(rmse), dist(off), list(refused), list(axis_flipped), list(flipped),
                       which == 0 ? fmt::format("{:.2f}", quantile(acc, 0.5)) : std::string(""));
            // The first refusal's reason, to say why.
            for (int i = 0; i < cases; ++i)
                if (!res[static_cast<std::size_t>(i)].refused[which].empty()) {
                    std::fprintf(stderr, "%s / %s: case %d refused: %s\n", g.name.c_str(), which == 0 ? "cal" : "trial", i,
                                 res[static_cast<std::size_t>(i)].refused[which].c_str());
                    break;
                }
        }
        std::fflush(stdout);
    }
}


}  // namespace

#include "accuracy_oracle.hpp"
#include "accuracy_methods.hpp"

int main(int argc, char** argv) {
    int cases = 100, jobs = 1;
    bool grid_only = false, methods_only = false, oracle_only = false;
    std::string only;  // --methods: only the scenarios whose name holds this
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--quick") cases = 20;
        else if (a == "--cases" && i + 1 < argc) cases = std::max(1, std::atoi(argv[++i]));
        else if (a == "--jobs" && i + 1 < argc) jobs = std::max(1, std::atoi(argv[++i]));
        else if (a == "--grid-only") grid_only = true;
        else if (a == "--methods") methods_only = true;
        else if (a == "--methods-real") methods_only = true, cases = 0;
        else if (a == "--only" && i + 1 < argc) only = argv[++i];
        else if (a == "--oracle") oracle_only = true;
        else {
            std::fprintf(stderr, "usage: bench_accuracy [--cases N | --quick] [--jobs N] [--grid-only] [--methods [--only TEXT] | --methods-real | --oracle]\n");
            return 2;
        }
    }
    if (oracle_only) {
        oracle_table();
        return 0;
    }
    if (methods_only) {
        method_table(cases, jobs, only);
        return 0;
    }
    if (!grid_only) fixed_cases();
    run_grid(cases, jobs);
    return 0;
}

namespace {

void fixed_cases() {
    std::vector<Scenario> sc;
    sc.push_back(simulated("sim walk, upright", cfg(SimMotion::Walking, 30, SimMounting::Upright, 1, 1), 3.0));
    sc.push_back(simulated("sim walk, upside down", cfg(SimMotion::Walking, 30, SimMounting::UpsideDown, 2, 2), 3.0));
    for (std::uint64_t seed : {3, 4, 5}) {
        sc.push_back(simulated(fmt::format("sim walk, random mounting {}", seed),
                               cfg(SimMotion::Walking, 30, SimMounting::Random, seed, seed), 3.0));
    }
    {
        auto c = cfg(SimMotion::Walking, 30, SimMounting::Random, 3, 6);
        c.packet_loss = 0.02;
        sc.push_back(simulated("sim walk, random 3, 2 % packet loss", c, 3.0));
        c = cfg(SimMotion::Walking, 15, SimMounting::Random, 3, 7);
        c.start_flexion_deg = 30;
        sc.push_back(simulated("sim walk starting at 30 deg", c, 0.0));
        c = cfg(SimMotion::StaticHold, 366, SimMounting::Upright, 1, 8);
        sc.push_back(simulated("sim 6-min hold at 55 deg", c, 6.0));
        c = cfg(SimMotion::SitToStand, 30, SimMounting::Random, 5, 9);
        sc.push_back(simulated("sim sit-to-stand, random 5", c, 0.0));
    }
    Scenario real;
    const bool have_real = real_walk(real);
    if (have_real) sc.push_back(std::move(real));

    const std::vector<double> taus = {0.25, 0.5, 1.0, 2.0, 4.0};
    fmt::print("Fused knee flexion RMSE [deg] against truth (simulated) or Vicon (real), by fusion time constant\n\n");
    fmt::print("| scenario | axis error [deg] |");
    for (double t : taus) fmt::print(" tau {} s |", t);
    fmt::print("\n|---|---|");
    for (std::size_t i = 0; i < taus.size(); ++i) fmt::print("---|");
    fmt::print("\n");
    std::map<double, double> sim_sum;
    for (const auto& s : sc) {
        fmt::print("| {} | {} |", s.name, std::isnan(s.axis_error_deg) ? std::string("-") : fmt::format("{:.3f}", s.axis_error_deg));
        for (double t : taus) {
            const Metrics m = score(s, t);
            if (s.name.rfind("real", 0) == 0) {
                fmt::print(" {:.2f} (offset-removed {:.2f}, r {:.3f}) |", m.rmse, m.rmse_offset_removed, m.r);
            } else {
                fmt::print(" {:.3f} |", m.rmse);
                sim_sum[t] += m.rmse;
            }
        }
        fmt::print("\n");
    }
    double best_tau = taus.front();
    for (double t : taus) {
        if (sim_sum[t] < sim_sum[best_tau]) best_tau = t;
    }
    fmt::print("\nLowest summed simulated RMSE at tau = {} s (default: {} s).\n", best_tau,
               KneeAngleParams{}.fusion_time_constant_s);
    if (!have_real) fmt::print("../shared absent: real-data row skipped.\n");

    // Fusion variants, each against the default: what helps stays, what does not is left off.
    // (Measured and removed: an accelerometer weight falling with | |a~1| - |a~2| |, the
    // disagreement of the two joint-centre accelerations: it raised the real RMSE at every
    // scale from 0.5 to 4 m/s^2 and left the simulated one unchanged. Also measured and removed:
    // a weight falling with | |a_i| - 9.81 |, trusting the accelerometer less while the segments
    // accelerate hard: at scales 1-8 m/s^2 and tau 0.25-4 s no combination beat the default on
    // the real walk (best 5.16 deg RMSE, 4.51 offset-removed, against 5.26 / 4.41), and it
    // doubled the simulated error at small scales.)
    struct Variant {
        std::string name;
        KneeAngleParams p;
    };
    std::vector<Variant> variants;
    variants.push_back({"default", {}});
    {
        KneeAngleParams p;
        p.estimate_bias = !p.estimate_bias;
        variants.push_back({p.estimate_bias ? "with still-period bias estimate" : "without still-period bias estimate", p});
    }
    fmt::print("\nFusion variants at tau = {} s: mean simulated RMSE [deg] | real RMSE, offset-removed, r\n\n",
               KneeAngleParams{}.fusion_time_constant_s);
    fmt::print("| variant | simulated (mean) | real |\n|---|---|---|\n");
    for (const auto& v : variants) {
        double sum = 0;
        int count = 0;
        std::string real_txt = "-";
        for (const auto& s : sc) {
            const Metrics m = score(s, KneeAngleParams{}.fusion_time_constant_s, v.p);
            if (s.name.rfind("real", 0) == 0) {
                real_txt = fmt::format("{:.2f}, {:.2f}, {:.3f}", m.rmse, m.rmse_offset_removed, m.r);
            } else {
                sum += m.rmse;
                ++count;
            }
        }
        fmt::print("| {} | {:.3f} | {} |\n", v.name, sum / count, real_txt);
    }
    for (const auto& s : sc) {
        if (s.name.rfind("real", 0) == 0) {
            fmt::print("real calibration: axis sd thigh {:.2f} deg, shank {:.2f} deg, {} of {} samples used\n",
                       s.cal.quality.j_thigh_sd_deg, s.cal.quality.j_shank_sd_deg, s.cal.quality.samples_used,
                       s.cal.quality.samples_total);
        }
    }
}

}  // namespace

