// Gait detector robustness (issue 12 item 3) and cost (issue 18 item 10).
//
//   bench_gait [--seeds N] [--sim N] [--hours H] [--no-grid]
//
// 1. Grid of synthetic walks (tests/gait_signal.hpp): scenarios x sample rates (40/60/100/200 Hz)
//    x legs (left; right = the same calibrated signals with the shank rate negated, so that
//    SwingPolarity::Auto must resolve it) x seeds, each with a random stride time (0.9-1.6 s) and
//    peak swing flexion (30-70 deg). Per scenario: detection rate (truth strides found as accepted
//    strides, both heel strikes within 0.1 s), extra strides, and the heel-strike / toe-off timing
//    error of the found strides (median, p95, worst of |detected - truth|).
// 2. A smaller grid through the IMU simulator (simulate -> align -> calibrate -> angle -> gait).
// 3. Time of detect_gait_events and analyse_gait on one continuous walk of H hours (default 1, 4
//    and 24 h at 100 Hz): linear in the length of a bout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "gait_signal.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/simulate.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

namespace {

double quantile(std::vector<double> v, double q) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    const double x = q * static_cast<double>(v.size() - 1);
    const auto i = static_cast<std::size_t>(x);
    const double a = x - static_cast<double>(i);
    return i + 1 < v.size() ? (1 - a) * v[i] + a * v[i + 1] : v[i];
}

struct Row {
    int walks = 0, walks_all_found = 0, truth = 0, found = 0, extra = 0, split = 0;
    std::vector<double> hs, to;
    void add(const GaitScore& s, int truth_bouts) {
        ++walks;
        truth += s.truth_strides;
        found += s.found;
        extra += s.extra;
        walks_all_found += s.found == s.truth_strides ? 1 : 0;
        split += s.bouts > truth_bouts ? 1 : 0;
        for (double e : s.hs_err_s) hs.push_back(std::abs(e));
        for (double e : s.to_err_s) to.push_back(std::abs(e));
    }
};

void print_header() {
    fmt::print("| scenario | walks | truth strides | found | all found (walks) | extra | bout split (walks) | "
               "heel strike median / p95 / worst [ms] | toe-off median / p95 / worst [ms] |\n");
    fmt::print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
}

void print_row(const std::string& name, const Row& r) {
    fmt::print("| {} | {} | {} | {:.1f} % | {} | {} | {} | {:.1f} / {:.1f} / {:.1f} | {:.1f} / {:.1f} / {:.1f} |\n", name,
               r.walks, r.truth, r.truth ? 100.0 * r.found / r.truth : 0.0, r.walks_all_found, r.extra, r.split,
               1e3 * quantile(r.hs, 0.5), 1e3 * quantile(r.hs, 0.95), 1e3 * quantile(r.hs, 1.0), 1e3 * quantile(r.to, 0.5),
               1e3 * quantile(r.to, 0.95), 1e3 * quantile(r.to, 1.0));
}

// Scenarios: a configuration from a random draw; truth bouts = Walk segments.
enum class Scenario { Steady, Irregular, WeakStep, StiffKnee, StopsAndTurns };
const char* name_of(Scenario s) {
    switch (s) {
    case Scenario::Steady: return "steady";
    case Scenario::Irregular: return "irregular (stride CV 6 %, peak SD 6 deg)";
    case Scenario::WeakStep: return "one weak step (swing 30-50 %, rate 20-50 %)";
    case Scenario::StiffKnee: return "stiff knee (peak swing 30-36 deg)";
    case Scenario::StopsAndTurns: return "stops and turns on the spot";
    }
    return "?";
}

GaitSignalConfig config_for(Scenario sc, double rate_hz, std::uint64_t seed, int* truth_bouts) {
    std::mt19937_64 rng(seed * 7919 + static_cast<std::uint64_t>(sc) * 104729 + static_cast<std::uint64_t>(rate_hz));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    GaitSignalConfig c;
    c.rate_hz = rate_hz;
    c.seed = seed * 31 + static_cast<std::uint64_t>(rate_hz);
    c.stride_time_s = 0.9 + 0.7 * u(rng);
    c.peak_swing_flexion_deg = 30.0 + 40.0 * u(rng);
    c.stride_cv = 0.02;
    c.peak_swing_sd_deg = 2.0;
    c.toe_off_phase = 0.58 + 0.06 * u(rng);
    c.rate_noise_deg_s = 2.0 + 6.0 * u(rng);
    c.flexion_noise_deg = 0.2 + 0.6 * u(rng);
    c.impact_deg_s = 20.0 + 60.0 * u(rng);
    *truth_bouts = 1;
    c.segments = {GaitSegment::walk(12)};
    switch (sc) {
    case Scenario::Steady: break;
    case Scenario::Irregular:
        c.stride_cv = 0.06;
        c.peak_swing_sd_deg = 6.0;
        c.toe_off_phase_sd = 0.02;
        break;
    case Scenario::WeakStep: {
        const double frac = 0.3 + 0.2 * u(rng);
        c.weak_steps[5 + static_cast<int>(3 * u(rng))] = {
            c.standing_flexion_deg + frac * (c.peak_swing_flexion_deg - c.standing_flexion_deg), 0.2 + 0.3 * u(rng)};
        break;
    }
    case Scenario::StiffKnee: c.peak_swing_flexion_deg = 30.0 + 6.0 * u(rng); break;
    case Scenario::StopsAndTurns:
        c.segments = {GaitSegment::walk(7),
                      GaitSegment::stand(1.5 + 2.0 * u(rng)),
                      GaitSegment::turn(1.5 + u(rng), 3),
                      GaitSegment::stand(0.5 + u(rng)),
                      GaitSegment::walk(7),
                      GaitSegment::stand(3.0),
                      GaitSegment::walk(6)};
        *truth_bouts = 3;
        break;
    }
    return c;
}

void synthetic_grid(int seeds) {
    const Scenario scs[] = {Scenario::Steady, Scenario::Irregular, Scenario::WeakStep, Scenario::StiffKnee,
                            Scenario::StopsAndTurns};
    const double rates[] = {40.0, 60.0, 100.0, 200.0};
    std::map<std::string, Row> by_scenario, by_rate, by_leg;
    Row all;
    int walks = 0;
    std::vector<std::string> misses;
    for (Scenario sc : scs)
        for (double rate : rates)
            for (int leg = 0; leg < 2; ++leg)
                for (int s = 0; s < seeds; ++s) {
                    int truth_bouts = 1;
                    GaitSignalConfig c = config_for(sc, rate, static_cast<std::uint64_t>(1 + s + 100 * leg), &truth_bouts);
                    c.negate_rate = leg == 1;
                    const GaitSignal sig = make_gait_signal(c);
                    const GaitSide side = analyse_gait({sig.input()});
                    const GaitScore score = score_gait(sig, side, 0.1);
                    by_scenario[name_of(sc)].add(score, truth_bouts);
                    by_rate[fmt::format("{:g} Hz", rate)].add(score, truth_bouts);
                    by_leg[leg ? "right (shank rate negated, polarity auto)" : "left"].add(score, truth_bouts);
                    all.add(score, truth_bouts);
                    ++walks;
                    if (score.found < score.truth_strides && misses.size() < 12)
                        misses.push_back(fmt::format("{} {:g} Hz leg {} seed {}: {}/{} strides, {} bouts, {} excluded, "
                                                     "stride {:.2f} s, peak {:.0f} deg",
                                                     name_of(sc), rate, leg, s, score.found, score.truth_strides,
                                                     side.bout_count, side.excluded.size(), c.stride_time_s,
                                                     c.peak_swing_flexion_deg));
                }
    fmt::print("\n## Synthetic grid: {} walks (tests/gait_signal.hpp), found = both heel strikes within 0.1 s\n\n", walks);
    print_header();
    for (Scenario sc : scs) print_row(name_of(sc), by_scenario[name_of(sc)]);
    for (double rate : rates) print_row(fmt::format("{:g} Hz", rate), by_rate[fmt::format("{:g} Hz", rate)]);
    for (auto& [k, r] : by_leg) print_row(k, r);
    print_row("**all**", all);
    for (const auto& m : misses) fmt::print("  miss: {}\n", m);
    std::fflush(stdout);
}

AlignedSegment aligned_one(const SimResult& sim) { return align(sim.thigh, sim.shank).front(); }

void simulator_grid(int n) {
    // Stride time, knee-curve scale (peak swing 62.5 deg * scale), rate, mounting.
    Row rows[3];
    const char* names[3] = {"IMU simulator, knee scale 1.0 (peak ~62 deg)", "IMU simulator, knee scale 0.5 (peak ~31 deg)",
                            "IMU simulator, slow: stride 1.7-2.4 s (knee scale 1.0 / 0.5)"};
    const double rates[] = {40.0, 60.0, 100.0, 200.0};
    const SimMounting mounts[] = {SimMounting::Upright, SimMounting::UpsideDown, SimMounting::Random};
    std::mt19937_64 rng(12);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < n; ++i) {
        const int stiff = i % 2;
        SimConfig cc;
        cc.motion = SimMotion::Calibration;
        cc.duration_s = 20.0;
        cc.rate_hz = rates[(i / 2) % 4];
        cc.mounting = mounts[i % 3];
        cc.mounting_seed = static_cast<std::uint64_t>(100 + i);
        cc.noise_seed = static_cast<std::uint64_t>(200 + i);
        const Calibration cal = calibrate(aligned_one(simulate(cc)));
        const double draw = u(rng);
        for (int slow = 0; slow < 2; ++slow) {
        SimConfig wc = cc;
        wc.motion = SimMotion::Walking;
        // Slow walks (the simulator stretches swing with stance: a harder case than real slow gait).
        wc.stride_time_s = slow ? 1.7 + 0.7 * draw : 0.9 + 0.7 * draw;
        wc.duration_s = slow ? 20.0 * wc.stride_time_s : 25.0;
        wc.noise_seed = static_cast<std::uint64_t>(300 + i);
        wc.knee_motion_scale = stiff ? 0.5 : 1.0;
        const SimResult sim = simulate(wc);
        const AlignedSegment seg = aligned_one(sim);
        const GaitSide side = analyse_gait({gait_input(seg, estimate_angles(seg, cal))});
        // Truth strides: consecutive truth heel strikes in steady walking (half a stride of data after).
        GaitSignal truth;
        const auto& h = sim.truth.heel_strike_s;
        for (std::size_t k = 1; k < h.size(); ++k)
            if (h[k] <= seg.time_s(seg.size() - 1) - 0.5 * wc.stride_time_s)
                truth.strides.push_back({h[k - 1], std::nan(""), h[k], 0});
        // Strides of gait initiation and of the cut end have no truth: only those within the truth range count.
        GaitSide within = side;
        std::erase_if(within.strides, [&](const Stride& d) {
            return truth.strides.empty() || d.start_s < truth.strides.front().start_s - 0.1 ||
                   d.end_s > truth.strides.back().end_s + 0.1;
        });
        GaitScore s = score_gait(truth, within, 0.1);
        s.to_err_s.clear();  // the simulator has no toe-off truth
        rows[slow ? 2 : stiff].add(s, 1);
        if (s.found < s.truth_strides)
            fmt::print("  sim miss: case {} rate {:g} stride {:.2f} scale {:g}: {}/{} ({} bouts, {} excluded)\n", i,
                       wc.rate_hz, wc.stride_time_s, wc.knee_motion_scale, s.found, s.truth_strides, side.bout_count,
                       side.excluded.size());
        }
    }
    fmt::print("\n## IMU simulator grid: {} walks (simulate -> align -> calibrate -> angle -> gait; 40-200 Hz, "
               "upright / upside-down / random mountings, stride 0.9-1.6 s, and each again slow; no toe-off truth)\n\n",
               n);
    print_header();
    for (int k = 0; k < 3; ++k) print_row(names[k], rows[k]);
    std::fflush(stdout);
}

void timing(double hours) {
    GaitSignalConfig c;
    c.rate_hz = 100.0;
    c.stride_time_s = 1.1;
    c.stride_cv = 0.03;
    c.segments = {GaitSegment::walk(static_cast<int>(hours * 3600.0 / c.stride_time_s))};
    const auto t0 = std::chrono::steady_clock::now();
    const GaitInput in = make_gait_signal(c).input();
    const auto t1 = std::chrono::steady_clock::now();
    const auto ev = detect_gait_events(in);
    const auto t2 = std::chrono::steady_clock::now();
    const GaitSide side = analyse_gait({in});
    const auto t3 = std::chrono::steady_clock::now();
    auto s = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
    fmt::print("| {:g} h | {:.2f} M | {} | {} | {:.2f} s | {:.2f} s | {:.0f} ns |\n", hours, in.size() / 1e6,
               side.bout_count, side.strides.size(), s(t1, t2), s(t2, t3), 1e9 * s(t1, t2) / static_cast<double>(in.size()));
    std::fflush(stdout);
    (void)ev;
    (void)t0;
}

}  // namespace

int main(int argc, char** argv) {
    int seeds = 3, sim = 24;
    bool grid = true;
    std::vector<double> hours = {1.0, 4.0, 24.0};
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--seeds" && i + 1 < argc) seeds = std::atoi(argv[++i]);
        else if (a == "--sim" && i + 1 < argc) sim = std::atoi(argv[++i]);
        else if (a == "--hours" && i + 1 < argc) hours = {std::atof(argv[++i])};
        else if (a == "--no-grid") grid = false;
        else {
            fmt::print(stderr, "usage: bench_gait [--seeds N] [--sim N] [--hours H] [--no-grid]\n");
            return 2;
        }
    }
    if (grid) {
        synthetic_grid(seeds);
        if (sim > 0) simulator_grid(sim);
    }
    fmt::print("\n## One continuous walk (100 Hz, stride 1.1 s): time\n\n");
    fmt::print("| walk | samples | bouts | strides | detect_gait_events | analyse_gait | per sample (detector) |\n");
    fmt::print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n");
    for (double h : hours) timing(h);
    return 0;
}
