// Gait stage: events, strides, sit-to-stand against the simulator's truth and the neura-walk-left
// reference; online == batch; malformed angles.csv.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "kneeimu/angle.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/angles_csv.hpp"
#include "kneeimu/gait_parameters.hpp"
#include "kneeimu/units.hpp"
#include "gait_signal.hpp"
#include "shared_data.hpp"
#include "sim_pipeline.hpp"
#include "support/command.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;
using namespace kneeimu::test;

namespace {

Calibration calibration_for(SimMounting m, std::uint64_t mounting_seed) {
    return calibrate(aligned(simulate(sim_config(SimMotion::Calibration, 20.0, m, mounting_seed, 1000 + mounting_seed))));
}

struct Trial {
    SimResult sim;
    AlignedSegment seg;
    std::vector<KneeAngleSample> angles;
    GaitInput in;
};

Trial run_trial(const SimConfig& c, const Calibration& cal) {
    Trial t{simulate(c), {}, {}, {}};
    t.seg = aligned(t.sim);
    t.angles = estimate_angles(t.seg, cal);
    t.in = gait_input(t.seg, t.angles);
    return t;
}

std::vector<double> times_of(const std::vector<GaitEvent>& ev, GaitEventType type) {
    std::vector<double> out;
    for (const auto& e : ev)
        if (e.type == type) out.push_back(e.time_s);
    return out;
}

double truth_flexion_deg(const SimTruth& truth, double t) {
    const double rate = truth.config.rate_hz;
    const auto k = static_cast<std::size_t>(std::clamp(t * rate, 0.0, static_cast<double>(truth.time_s.size() - 2)));
    const double a = t * rate - static_cast<double>(k);
    return ((1 - a) * truth.knee_flexion_rad[k] + a * truth.knee_flexion_rad[k + 1]) * kDegPerRad;
}

struct WalkCase {
    double stride_s;
    SimMounting mounting;
    std::uint64_t seed;
    const char* name;
};
class SimWalking : public ::testing::TestWithParam<WalkCase> {};

TEST_P(SimWalking, StridesEventsCadencePeakSwingAgainstTruth) {
    const auto& p = GetParam();
    // 20 steady strides however slow (the faster cases kept their 30 s).
    SimConfig c = sim_config(SimMotion::Walking, std::max(30.0, 23.0 * p.stride_s), p.mounting, p.seed, 40 + p.seed);
    c.stride_time_s = p.stride_s;
    const Trial t = run_trial(c, calibration_for(p.mounting, p.seed));
    // Both heel-strike rules: the zero crossing is contact itself (within 30 ms); the first minimum
    // (Aminian/Salarian) follows it by a constant lag, since the simulator has no heel impact and
    // its first minimum is the loading-response dip: 0 to 8 % of the stride late.
    GaitParams fm;
    fm.heel_strike_rule = HeelStrikeRule::FirstMinimum;
    const GaitSide side_fm = analyse_gait({t.in}, fm);
    const GaitSide side = analyse_gait({t.in});  // default: zero crossing
    const GaitSide& side_zc = side;
    // kneeimu's convention: flexion positive makes the mid-swing peak of g2.j2 positive.
    EXPECT_EQ(side.polarity, SwingPolarity::Positive);
    EXPECT_EQ(side.bout_count, 1);

    // Truth heel strikes of steady walking that have half a stride of data after them are all
    // found; no detected heel strike in steady walking lacks a truth one.
    const double end_s = t.in.time_s.back();
    std::vector<double> truth;
    for (double h : t.sim.truth.heel_strike_s)
        if (h <= end_s - 0.5 * p.stride_s) truth.push_back(h);
    ASSERT_GE(truth.size(), 20u);
    double max_err = 0, min_lag = 1e9, max_lag = -1e9;
    for (int rule = 0; rule < 2; ++rule) {
        const auto hs = times_of((rule ? side_fm : side_zc).events, GaitEventType::HeelStrike);
        const double lo = rule ? 0.0 : -0.030, hi = rule ? 0.08 * p.stride_s : 0.030;
        for (double h : truth) {
            double best = 1e9;
            for (double d : hs)
                if (std::abs(d - h) < std::abs(best)) best = d - h;
            EXPECT_GE(best, lo) << p.name << " rule " << rule << ": truth heel strike at " << h << " s";
            EXPECT_LE(best, hi) << p.name << " rule " << rule << ": truth heel strike at " << h << " s";
            if (rule == 0) max_err = std::max(max_err, std::abs(best));
            else min_lag = std::min(min_lag, best), max_lag = std::max(max_lag, best);
        }
        std::size_t steady = 0;
        for (double d : hs) {
            if (d < truth.front() - 0.5 * p.stride_s) continue;  // gait initiation (the simulator's ramp)
            if (d > truth.back() + 0.5 * p.stride_s) continue;   // after the last truth heel strike kept
            ++steady;
            double best = 1e9;
            for (double h : t.sim.truth.heel_strike_s) best = std::min(best, std::abs(d - h));
            EXPECT_LT(best, 0.1 * p.stride_s) << p.name << ": extra heel strike at " << d << " s";
        }
        EXPECT_EQ(steady, truth.size()) << p.name << " rule " << rule;
    }
    // The lag of the first minimum is constant: stride times are unaffected.
    EXPECT_LT(max_lag - min_lag, 0.010) << p.name;

    // Strides in steady walking: one per pair of truth heel strikes, none excluded.
    std::size_t strides = 0;
    for (const auto& s : side.strides) strides += s.start_s >= truth.front() - 0.03 && s.end_s <= truth.back() + 0.03 ? 1 : 0;
    EXPECT_EQ(strides, truth.size() - 1) << p.name;
    EXPECT_TRUE(side.excluded.empty()) << p.name << ": " << to_string(side.excluded.front().reason);

    const double truth_cadence = 120.0 / p.stride_s;
    EXPECT_NEAR(side.cadence_steps_per_min, truth_cadence, 0.01 * truth_cadence) << p.name;
    EXPECT_NEAR(side.stride_time_s.mean, p.stride_s, 0.01 * p.stride_s);

    // Peak swing flexion against the truth angle's over the same stride (same events).
    double max_peak_err = 0;
    for (const auto& s : side.strides) {
        double truth_peak = -1e9;
        for (double tt = s.toe_off_s; tt <= s.end_s; tt += 0.002) truth_peak = std::max(truth_peak, truth_flexion_deg(t.sim.truth, tt));
        EXPECT_NEAR(s.peak_swing_flexion_deg, truth_peak, 2.0) << p.name << " stride at " << s.start_s;
        max_peak_err = std::max(max_peak_err, std::abs(s.peak_swing_flexion_deg - truth_peak));
        // The simulated curve: toe-off near 60 % (knee at ~38 deg), peak ~62.5 deg at ~72 %.
        EXPECT_GT(s.stance_percent, 52.0);
        EXPECT_LT(s.stance_percent, 66.0);
        EXPECT_NEAR(s.peak_swing_time_percent, 72.0, 4.0);
    }
    ASSERT_EQ(side.mean_curve_deg.size(), 101u);
    ASSERT_EQ(side.sd_curve_deg.size(), 101u);
    const double mean_peak = *std::max_element(side.mean_curve_deg.begin(), side.mean_curve_deg.end());
    EXPECT_NEAR(mean_peak, 62.5, 2.5);
    std::printf("[ figures  ] %s: zero-crossing heel strike error max %.1f ms; first-minimum lag %.1f-%.1f ms\n", p.name,
                1000 * max_err, 1000 * min_lag, 1000 * max_lag);
    std::printf("[ figures  ] %s: %zu strides, max heel-strike error %.1f ms, cadence %.2f (truth %.2f) steps/min, "
                "stance %.1f %%, max peak-swing error %.2f deg, mean curve peak %.1f deg\n",
                p.name, side.strides.size(), 1000 * max_lag, side.cadence_steps_per_min, truth_cadence,
                side.stance_percent.mean, max_peak_err, mean_peak);
    // Nothing there to call a sit-to-stand, nor a stair stride.
    EXPECT_TRUE(side.sit_to_stand.repetitions.empty());
    EXPECT_TRUE(side.stair_bouts.empty());
    for (const auto& s : side.strides) EXPECT_EQ(s.activity, StrideActivity::Level) << p.name << " stride at " << s.start_s;
    EXPECT_EQ(side.level_stride_count, static_cast<int>(side.strides.size()));
    ASSERT_EQ(side.walk_over_time.size(), 1u);
    EXPECT_EQ(side.walk_over_time[0].stride_count, static_cast<int>(side.strides.size()));
}

INSTANTIATE_TEST_SUITE_P(Strides, SimWalking,
                         ::testing::Values(WalkCase{1.1, SimMounting::Random, 3, "stride_1_10_random_3"},
                                           WalkCase{0.95, SimMounting::Random, 21, "stride_0_95_random_21"},
                                           WalkCase{1.3, SimMounting::UpsideDown, 2, "stride_1_30_upside_down"},
                                           // Slow walking: toe-off 0.51-0.57 s before mid-swing; with a
                                           // fixed 0.5 s toe-off window every stride was excluded.
                                           WalkCase{1.9, SimMounting::Upright, 4, "stride_1_90_upright"},
                                           WalkCase{1.7, SimMounting::Random, 5, "stride_1_70_random_5"}),
                         [](const auto& info) { return std::string(info.param.name); });

// The live detector, fed one sample at a time, returns exactly the batch events, each within
// the documented delay of the sample it belongs to.
TEST(GaitOnline, EqualsBatchEventForEventWithinTheDelayBound) {
    const Trial t = run_trial(sim_config(SimMotion::Walking, 25.0, SimMounting::Random, 7, 8), calibration_for(SimMounting::Random, 7));
    GaitParams p;
    const auto batch = detect_gait_events(t.in, p);
    ASSERT_GT(batch.size(), 40u);
    p.polarity = resolve_swing_polarity(t.in, p);
    GaitEventDetector det(t.in.rate_hz, p);
    std::vector<GaitEvent> live;
    double max_delay = 0, max_delay_in_bout = 0;
    for (std::size_t k = 0; k < t.in.size(); ++k) {
        for (const auto& e : det.update(t.in.time_s[k], t.in.shank_rate_rad_s[k], t.in.knee_flexion_rad[k])) {
            const double d = static_cast<double>(k - e.sample) / t.in.rate_hz;
            max_delay = std::max(max_delay, d);
            if (e.swing > p.min_bout_strides) max_delay_in_bout = std::max(max_delay_in_bout, d);
            live.push_back(e);
        }
    }
    for (const auto& e : det.finish()) live.push_back(e);
    ASSERT_EQ(live.size(), batch.size());
    for (std::size_t i = 0; i < live.size(); ++i) {
        EXPECT_EQ(live[i].type, batch[i].type) << i;
        EXPECT_EQ(live[i].sample, batch[i].sample) << i;
        EXPECT_EQ(live[i].time_s, batch[i].time_s) << i;
        EXPECT_EQ(live[i].bout, batch[i].bout) << i;
    }
    EXPECT_LE(max_delay, det.max_delay_s() + 1e-9);
    EXPECT_LE(max_delay_in_bout, det.max_delay_in_bout_s() + 1e-9);
    std::printf("[ figures  ] %zu events; delay max %.2f s (bound %.2f s), inside a confirmed bout %.2f s (bound %.2f s)\n",
                live.size(), max_delay, det.max_delay_s(), max_delay_in_bout, det.max_delay_in_bout_s());
}

// A pause in the middle (5 s standing still) splits the walk into two bouts, and no stride spans it.
TEST(GaitBouts, PauseSplitsBoutsAndNoStrideSpansIt) {
    const Trial t = run_trial(sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 1, 3), calibration_for(SimMounting::Upright, 1));
    const GaitSide whole = analyse_gait({t.in});
    GaitInput in = t.in;
    const std::size_t cut = static_cast<std::size_t>(12.0 * in.rate_hz);
    const std::size_t still = static_cast<std::size_t>(5.0 * in.rate_hz);
    GaitInput p;
    p.rate_hz = in.rate_hz;
    for (std::size_t k = 0; k < in.size() + still; ++k) {
        p.time_s.push_back(static_cast<double>(k) / in.rate_hz);
        const bool paused = k >= cut && k < cut + still;
        const std::size_t src = k < cut ? k : (paused ? cut : k - still);
        p.knee_flexion_rad.push_back(in.knee_flexion_rad[src]);
        p.shank_rate_rad_s.push_back(paused ? 0.0 : in.shank_rate_rad_s[src]);
        p.flags.push_back(0);
    }
    const GaitSide side = analyse_gait({p});
    EXPECT_EQ(side.bout_count, 2);
    for (const auto& s : side.strides) EXPECT_FALSE(s.start_s < 12.0 && s.end_s > 12.0) << s.start_s;
    // At most the two strides cut by the pause are lost.
    EXPECT_GE(side.strides.size() + 2, whole.strides.size());
}

// Few swings (fewer than min_bout_strides strides) are not a walking bout: no events at all.
TEST(GaitBouts, TwoStridesAreNoBout) {
    const Trial t = run_trial(sim_config(SimMotion::Walking, 30.0, SimMounting::Upright, 1, 4), calibration_for(SimMounting::Upright, 1));
    GaitInput in = t.in;
    const double keep_from = t.sim.truth.heel_strike_s[4] - 0.05, keep_to = t.sim.truth.heel_strike_s[6] + 0.05;
    for (std::size_t k = 0; k < in.size(); ++k) {
        if (in.time_s[k] < keep_from || in.time_s[k] > keep_to) in.shank_rate_rad_s[k] = 0.0;
    }
    EXPECT_TRUE(detect_gait_events(in).empty());
}

// --- Robustness to the walker (issue 12.3): synthetic gait signals with truth events
// (tests/gait_signal.hpp). The full grid is bench/bench_gait.cpp; these are a fixed subset.

// Every truth stride found as an accepted stride (both heel strikes within 0.1 s), no extra
// stride, and the events of the found strides within the bounds.
void expect_all_found(const GaitSignal& sig, const GaitSide& side, const char* name, double hs_ms, double to_ms) {
    const GaitScore s = score_gait(sig, side, 0.1);
    EXPECT_EQ(s.found, s.truth_strides) << name << ": " << side.bout_count << " bouts, " << side.excluded.size()
                                        << " excluded";
    EXPECT_EQ(s.extra, 0) << name;
    double hs = 0, to = 0;
    for (double e : s.hs_err_s) hs = std::max(hs, std::abs(e));
    for (double e : s.to_err_s) to = std::max(to, std::abs(e));
    EXPECT_LE(1e3 * hs, hs_ms) << name;
    EXPECT_LE(1e3 * to, to_ms) << name;
    std::printf("[ figures  ] %s: %d/%d strides, %d bouts, worst heel strike %.1f ms, toe-off %.1f ms\n", name, s.found,
                s.truth_strides, side.bout_count, 1e3 * hs, 1e3 * to);
}

GaitSignalConfig walk_config(double rate_hz, double stride_s, double peak_deg, int swings, std::uint64_t seed) {
    GaitSignalConfig c;
    c.rate_hz = rate_hz;
    c.stride_time_s = stride_s;
    c.peak_swing_flexion_deg = peak_deg;
    c.segments = {GaitSegment::walk(swings)};
    c.stride_cv = 0.02;
    c.peak_swing_sd_deg = 2.0;
    c.seed = seed;
    return c;
}

// The symptom of issue 12 (right leg of a real walk): 6 strides of 1.4 s, the middle swing
// reaching 30 deg (its shank-rate peak ~90 deg/s) while the others reach ~60 deg. Before the
// adaptive thresholds the weak swing was no mid-swing (below the fixed 100 deg/s), the 2.8 s gap
// split the bout into two of 2 strides, and both were dropped: 0 strides.
TEST(GaitRobust, WeakMiddleSwingOfSixStridesNeitherSplitsNorDrops) {
    GaitSignalConfig c = walk_config(100.0, 1.4, 60.0, 7, 12);
    c.weak_steps[3] = {30.0, 0.45};
    const GaitSignal sig = make_gait_signal(c);
    ASSERT_EQ(sig.strides.size(), 6u);
    const GaitSide side = analyse_gait({sig.input()});
    EXPECT_EQ(side.bout_count, 1);
    EXPECT_EQ(side.strides.size(), 6u);
    EXPECT_TRUE(side.excluded.empty());
    expect_all_found(sig, side, "weak middle swing", 30.0, 40.0);
}

// Stiff-knee gait: peak swing flexion 30 deg throughout.
TEST(GaitRobust, StiffKneeThirtyDegrees) {
    const GaitSignal sig = make_gait_signal(walk_config(100.0, 1.3, 30.0, 10, 13));
    const GaitSide side = analyse_gait({sig.input()});
    EXPECT_EQ(side.bout_count, 1);
    expect_all_found(sig, side, "stiff knee 30 deg", 30.0, 40.0);
}

// 40 Hz with irregular strides (CV 6 %, peak swing SD 6 deg).
TEST(GaitRobust, FortyHertzIrregularStrides) {
    GaitSignalConfig c = walk_config(40.0, 1.0, 55.0, 12, 14);
    c.stride_cv = 0.06;
    c.peak_swing_sd_deg = 6.0;
    c.toe_off_phase_sd = 0.02;
    const GaitSignal sig = make_gait_signal(c);
    const GaitSide side = analyse_gait({sig.input()});
    EXPECT_EQ(side.bout_count, 1);
    expect_all_found(sig, side, "40 Hz irregular", 30.0, 50.0);
}

// Stop and go with a turn on the spot (shank rotation without a swing) between: two bouts, the
// turn gives no stride, every stride of both walks found.
TEST(GaitRobust, StopTurnAndGo) {
    GaitSignalConfig c = walk_config(60.0, 1.2, 50.0, 6, 15);
    c.segments = {GaitSegment::walk(6), GaitSegment::stand(2.0),
                  GaitSegment::turn(2.0, 3), GaitSegment::stand(1.0),
                  GaitSegment::walk(6)};
    const GaitSignal sig = make_gait_signal(c);
    const GaitSide side = analyse_gait({sig.input()});
    EXPECT_EQ(side.bout_count, 2);
    expect_all_found(sig, side, "stop, turn and go", 30.0, 40.0);
}

// Mirror-image polarity: the shank rate negated is resolved by SwingPolarity::Auto.
TEST(GaitRobust, NegatedShankRateResolvedByAutoPolarity) {
    GaitSignalConfig c = walk_config(100.0, 1.1, 62.0, 10, 16);
    c.negate_rate = true;
    const GaitSignal sig = make_gait_signal(c);
    const GaitSide side = analyse_gait({sig.input()});
    EXPECT_EQ(side.polarity, SwingPolarity::Negative);
    expect_all_found(sig, side, "negated shank rate", 30.0, 40.0);
}

// One fast movement does not decide a walk's polarity: a standing knee bend (the shank swinging
// back at 450 deg/s, faster than any of the walk's swings) before the walk. When the largest
// excursion decided it, every stride came out wrong (read as stair descents) with exit 0.
TEST(GaitRobust, OneFastMovementDoesNotDecideThePolarity) {
    for (const bool negate : {false, true}) {
        GaitSignalConfig c = walk_config(100.0, 1.1, 62.0, 10, 23);
        c.segments = {GaitSegment::stand(4.0), GaitSegment::walk(10)};
        c.negate_rate = negate;
        GaitSignal sig = make_gait_signal(c);
        const double sign = negate ? -1.0 : 1.0;
        for (std::size_t k = 0; k < sig.time_s.size(); ++k) {
            const double t = sig.time_s[k];
            if (t < 0.5 || t > 3.0) continue;
            // Back (bend, 0.6 s) and slowly forward again (1.5 s), the knee to 110 deg and back.
            const double back = t < 1.1 ? std::sin(std::numbers::pi * (t - 0.5) / 0.6) : 0.0;
            const double fwd = t >= 1.1 && t < 2.6 ? std::sin(std::numbers::pi * (t - 1.1) / 1.5) : 0.0;
            sig.shank_rate_deg_s[k] += sign * (-450.0 * back + 180.0 * fwd);
            sig.knee_flexion_deg[k] += 107.0 * (t < 1.1 ? 0.5 - 0.5 * std::cos(std::numbers::pi * (t - 0.5) / 0.6)
                                                 : t < 2.6 ? 0.5 + 0.5 * std::cos(std::numbers::pi * (t - 1.1) / 1.5)
                                                           : 0.0);
        }
        const GaitSide side = analyse_gait({sig.input()});
        EXPECT_EQ(side.polarity, negate ? SwingPolarity::Negative : SwingPolarity::Positive);
        const GaitScore sc = score_gait(sig, side, 0.1);
        EXPECT_EQ(sc.found, sc.truth_strides) << "negate " << negate;
        EXPECT_EQ(side.stair_descent.stride_count + side.stair_ascent.stride_count, 0) << "negate " << negate;
    }
}

// Strides shorter than --min-stride (0.55 s against 0.6 s: running) make every other swing peak
// "too close": the strides reported span two. The count is kept and the command warns.
TEST(GaitRobust, StridesShorterThanTheShortestPlausibleAreCountedAndWarned) {
    GaitSignalConfig c = walk_config(100.0, 0.55, 55.0, 40, 29);
    const GaitSignal sig = make_gait_signal(c);
    const GaitSide side = analyse_gait({sig.input()});
    EXPECT_GE(side.close_swing_peaks, 15);
    const auto notes = gait_notices(side, GaitParams{}, "");
    ASSERT_EQ(notes.size(), 1u);
    EXPECT_EQ(notes[0].level, Notice::Level::warning);
    EXPECT_NE(notes[0].text.find("strides shorter than 0.6 s"), std::string::npos) << notes[0].text;
    // At a normal pace, none.
    const GaitSide normal = analyse_gait({make_gait_signal(walk_config(100.0, 1.1, 62.0, 20, 29)).input()});
    EXPECT_EQ(normal.close_swing_peaks, 0);
    EXPECT_TRUE(gait_notices(normal, GaitParams{}, "").empty());
}

// A swing too weak to be seen at all (rate peak ~30 deg/s, knee 12 deg) inside a bout where the
// stride timing says one belongs: bridged, not a bout end. The two strides around it become one
// excluded stride (missing_swing); every other stride is kept. (Before: two bouts.)
TEST(GaitRobust, UnseenSwingIsBridgedAsOneExcludedStride) {
    GaitSignalConfig c = walk_config(100.0, 1.4, 60.0, 10, 17);
    c.weak_steps[5] = {12.0, 0.1};
    const GaitSignal sig = make_gait_signal(c);
    const GaitSide side = analyse_gait({sig.input()});
    EXPECT_EQ(side.bout_count, 1);
    ASSERT_EQ(side.excluded.size(), 1u);
    EXPECT_EQ(side.excluded[0].reason, ExclusionReason::MissingSwing);
    EXPECT_NEAR(side.excluded[0].start_s, sig.heel_strike_s[4], 0.03);
    EXPECT_NEAR(side.excluded[0].end_s, sig.heel_strike_s[6], 0.03);
    const GaitScore s = score_gait(sig, side, 0.1);
    EXPECT_EQ(s.found, s.truth_strides - 2);
    EXPECT_EQ(s.extra, 0);
}

// Online == batch and the delay bounds also with a bridged swing and a weak one.
TEST(GaitRobust, OnlineEqualsBatchWithWeakAndBridgedSwings) {
    GaitSignalConfig c = walk_config(100.0, 1.2, 58.0, 16, 18);
    c.weak_steps[1] = {12.0, 0.1};  // bridged right at the start: the longest wait for confirmation
    c.weak_steps[9] = {30.0, 0.3};
    const GaitInput in = make_gait_signal(c).input();
    GaitParams p;
    p.polarity = SwingPolarity::Positive;
    const auto batch = detect_gait_events(in, p);
    GaitEventDetector det(in.rate_hz, p);
    std::vector<GaitEvent> live;
    double max_delay = 0;
    for (std::size_t k = 0; k < in.size(); ++k)
        for (const auto& e : det.update(in.time_s[k], in.shank_rate_rad_s[k], in.knee_flexion_rad[k])) {
            max_delay = std::max(max_delay, static_cast<double>(k - e.sample) / in.rate_hz);
            live.push_back(e);
        }
    for (const auto& e : det.finish()) live.push_back(e);
    ASSERT_EQ(live.size(), batch.size());
    ASSERT_GT(live.size(), 40u);
    for (std::size_t i = 0; i < live.size(); ++i) {
        EXPECT_EQ(live[i].sample, batch[i].sample) << i;
        EXPECT_EQ(live[i].swing, batch[i].swing) << i;
    }
    EXPECT_LE(max_delay, det.max_delay_s() + 1e-9);
}

TEST(SitToStand, RepetitionsCountedAgainstTruth) {
    const Trial t = run_trial(sim_config(SimMotion::SitToStand, 31.0, SimMounting::Random, 3, 6), calibration_for(SimMounting::Random, 3));
    const GaitSide side = analyse_gait({t.in});
    const auto& truth = t.sim.truth.stand_up_s;
    ASSERT_EQ(truth.size(), 5u);
    const auto& reps = side.sit_to_stand.repetitions;
    ASSERT_EQ(reps.size(), truth.size());
    for (std::size_t i = 0; i < reps.size(); ++i) {
        EXPECT_NEAR(reps[i].start_s, truth[i], 0.2) << i;
        EXPECT_NEAR(reps[i].stand_up_duration_s, 1.5, 0.4) << i;   // the simulator: 1.5 s up (slow ends)
        EXPECT_NEAR(reps[i].duration_s, 4.5, 0.5) << i;            // up, 1.5 s standing, 1.5 s down
        EXPECT_NEAR(reps[i].peak_flexion_deg, 90.0, 3.0) << i;
        EXPECT_LT(reps[i].standing_flexion_deg, 5.0) << i;
    }
    EXPECT_EQ(side.sit_to_stand.chair_stand_30s_count, 5);
    EXPECT_NEAR(side.sit_to_stand.five_times_sit_to_stand_s, 4 * 6.0 + 4.5, 0.5);
    EXPECT_EQ(side.strides.size(), 0u);
}

// --- angles.csv input -------------------------------------------------------------------------

class AnglesFile : public TempDirTest {
protected:
    std::string write(const std::string& name, const std::string& text) {
        const std::string path = p(name);
        write_file(path, text);
        return path;
    }
    // The error message of reading `text` as angles.csv ("" when it reads).
    std::string error_of(const std::string& text) {
        const std::string p = write("a.csv", text);
        try {
            load_gait_inputs(p);
        } catch (const Error& e) {
            return e.what();
        }
        return "";
    }
};

constexpr const char* kHeader = "time_s,knee_flexion_deg,gyr_only_deg,acc_only_deg,shank_rate_deg_s,flags\n";

TEST_F(AnglesFile, MalformedFilesNameFileLineAndReason) {
    const std::string good = "0.00,1,1,1,2,0\n0.01,1,1,,2,0\n";
    EXPECT_EQ(error_of(std::string(kHeader) + good), "");
    std::string e = error_of("time_s,knee_flexion_deg,flags\n0,1,0\n");
    EXPECT_NE(e.find("a.csv:1: missing column 'shank_rate_deg_s'"), std::string::npos) << e;
    e = error_of(std::string(kHeader) + good + "0.02,abc,1,1,2,0\n");
    EXPECT_NE(e.find("a.csv:4: column 'knee_flexion_deg': 'abc' is not a number"), std::string::npos) << e;
    e = error_of(std::string(kHeader) + good + "nan,1,1,1,2,0\n");
    EXPECT_NE(e.find("a.csv:4: column 'time_s': 'nan' is not finite"), std::string::npos) << e;
    e = error_of(std::string(kHeader) + good + "0.005,1,1,1,2,0\n");
    EXPECT_NE(e.find("a.csv:4: time_s 0.005 does not increase"), std::string::npos) << e;
    e = error_of(std::string(kHeader) + good + "0.02,1,1,1\n");
    EXPECT_NE(e.find("a.csv:4: 4 fields, the header has 6"), std::string::npos) << e;
    e = error_of(kHeader);
    EXPECT_NE(e.find("0 data rows"), std::string::npos) << e;
}

// What write_angles_csv writes, load_gait_inputs reads back (4 decimals), split at segment gaps.
TEST_F(AnglesFile, RoundTripAndSplitAtGaps) {
    const Trial t = run_trial(sim_config(SimMotion::Walking, 12.0, SimMounting::Upright, 1, 3), calibration_for(SimMounting::Upright, 1));
    AlignedSegment later = t.seg;
    later.t0_s = t.seg.time_s(t.seg.size() - 1) + 2.0;
    const std::string p = (dir / "angles.csv").string();
    write_angles_csv(p, {{&t.seg, t.angles}, {&later, t.angles}});
    const auto tracks = load_gait_inputs(p);
    ASSERT_EQ(tracks.size(), 2u);
    ASSERT_EQ(tracks[0].size(), t.in.size());
    EXPECT_NEAR(tracks[0].rate_hz, 100.0, 0.01);
    for (std::size_t k = 0; k < t.in.size(); k += 97) {
        EXPECT_NEAR(tracks[0].knee_flexion_rad[k], t.in.knee_flexion_rad[k], 1e-4 / kDegPerRad);
        EXPECT_NEAR(tracks[1].shank_rate_rad_s[k], t.in.shank_rate_rad_s[k], 1e-3 / kDegPerRad);
    }
}

// Both knees: the right knee stiffer (the simulator's gait knee curve x 0.8), each leg with its own
// mounting and calibration. The symmetry indices of gait.json against the ones the truth gives.
TEST_F(AnglesFile, TwoKneesSymmetryIndicesAgainstTruth) {
    SimConfig lc = sim_config(SimMotion::Walking, 30.0, SimMounting::Random, 5, 11);
    SimConfig rc = sim_config(SimMotion::Walking, 30.0, SimMounting::Random, 6, 12);
    rc.knee_motion_scale = 0.8;
    const Trial l = run_trial(lc, calibration_for(SimMounting::Random, 5));
    const Trial r = run_trial(rc, calibration_for(SimMounting::Random, 6));
    const GaitSide gl = analyse_gait({l.in}), gr = analyse_gait({r.in});
    // Truth per leg: mean over its strides (heel strike to heel strike) of the peak and the range.
    auto truth_of = [](const SimTruth& tr, double& peak, double& rom, double& stride) {
        const auto& hs = tr.heel_strike_s;
        double p = 0, m = 0;
        for (std::size_t i = 0; i + 1 < hs.size(); ++i) {
            double mx = -1e9, mn = 1e9;
            for (std::size_t k = 0; k < tr.time_s.size(); ++k)
                if (tr.time_s[k] >= hs[i] && tr.time_s[k] <= hs[i + 1]) {
                    mx = std::max(mx, tr.knee_flexion_rad[k] * kDegPerRad);
                    mn = std::min(mn, tr.knee_flexion_rad[k] * kDegPerRad);
                }
            p += mx;
            m += mx - mn;
        }
        const double n = static_cast<double>(hs.size() - 1);
        peak = p / n;
        rom = m / n;
        stride = (hs.back() - hs.front()) / n;
    };
    double lp, lr, ls, rp, rr, rs;
    truth_of(l.sim.truth, lp, lr, ls);
    truth_of(r.sim.truth, rp, rr, rs);
    ASSERT_NEAR(rp / lp, 0.8, 0.02);  // the stiffer knee is there
    const std::string g = (dir / "gait2.json").string();
    write_gait_json(g, gl, &gr);
    std::ifstream js(g);
    const auto j = nlohmann::json::parse(js);
    const auto& si = j.at("symmetry_index_percent");
    const double want_peak = symmetry_index_percent(lp, rp), want_rom = symmetry_index_percent(lr, rr);
    std::printf("[ figures  ] two knees: peak swing %.1f / %.1f deg (truth %.1f / %.1f), symmetry index %.2f %% "
                "(truth %.2f %%); range of motion %.2f %% (truth %.2f %%); stride time %.2f %%\n",
                gl.peak_swing_flexion_deg.mean, gr.peak_swing_flexion_deg.mean, lp, rp,
                si.at("peak_swing_flexion").get<double>(), want_peak, si.at("range_of_motion").get<double>(), want_rom,
                si.at("stride_time").get<double>());
    EXPECT_GT(want_peak, 20.0);
    EXPECT_NEAR(si.at("peak_swing_flexion").get<double>(), want_peak, 1.0);
    EXPECT_NEAR(si.at("range_of_motion").get<double>(), want_rom, 1.5);
    EXPECT_NEAR(si.at("stride_time").get<double>(), symmetry_index_percent(ls, rs), 0.5);
    // Top level: the left leg. On each leg every complete truth stride is found, once (the truth
    // lists heel strikes after the 2-stride start ramp; a ramp stride may be found before them).
    for (const auto* leg : {&j, &j.at("right")}) {
        const auto& tr = (leg == &j ? l : r).sim.truth.heel_strike_s;
        int found = 0;
        for (const auto& st : leg->at("strides"))
            found += st.at("start_s").get<double>() > tr.front() - 0.05 ? 1 : 0;
        EXPECT_EQ(found, static_cast<int>(tr.size()) - 1) << (leg == &j ? "left" : "right");
    }
}

// The command line: gait.json and the strides CSV beside it; a malformed file is one line, exit 1.
TEST_F(AnglesFile, CommandLine) {
    const Trial t = run_trial(sim_config(SimMotion::Walking, 15.0, SimMounting::Upright, 1, 3), calibration_for(SimMounting::Upright, 1));
    const std::string a = (dir / "angles.csv").string();
    write_angles_csv(a, {{&t.seg, t.angles}});
    auto run = [](const std::string& args, std::string& out) {
        const auto r = run_cli(args);
        out = r.out;
        return r.status;
    };
    std::string out;
    const std::string g = (dir / "gait.json").string();
    ASSERT_EQ(run("gait --angles " + a + " -o " + g + " --angles-right " + a, out), 0) << out;
    ASSERT_TRUE(fs::exists(dir / "gait_strides.csv"));
    const std::string json = slurp(g);
    for (const char* key : {"\"stride_count\"", "\"cadence_steps_per_min\"", "\"strides\"", "\"excluded_strides\"",
                            "\"mean_curve_deg\"", "\"sd_curve_deg\"", "\"start_s\"", "\"end_s\"", "\"stance_percent\"",
                            "\"peak_swing_flexion_deg\"", "\"sit_to_stand\"", "\"walk_over_time\"", "\"right\"",
                            "\"symmetry_index_percent\""})
        EXPECT_NE(json.find(key), std::string::npos) << key;
    // The same file as both legs: symmetric.
    EXPECT_NE(json.find("\"stride_time\": 0.0"), std::string::npos);

    const std::string bad = write("bad.csv", std::string(kHeader) + "0,1,1,1,2,0\nnan,1,1,1,2,0\n");
    EXPECT_EQ(run("gait --angles " + bad + " -o " + (dir / "g2.json").string(), out), 1);
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
    EXPECT_NE(out.find("bad.csv:3:"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir / "g2.json"));
}

// --- stairs -----------------------------------------------------------------------------------

// The simulated stair course (4 level, 6 ascent, 4 level, 6 descent, level strides): every
// truth stride (transitions included) is found with the truth's activity; one ascent and one descent bout
// within 0.1 stride of the truth's, peak flexion within 3 deg of the truth's over the bout.
using StairCase = WalkCase;
class SimStairs : public ::testing::TestWithParam<StairCase> {};

TEST_P(SimStairs, StridesClassifiedAndBoutsAgainstTruth) {
    const auto& p = GetParam();
    SimConfig c = sim_config(SimMotion::Stairs, 2.0 + 26 * p.stride_s, p.mounting, p.seed, 60 + p.seed);
    c.stride_time_s = p.stride_s;
    const Trial t = run_trial(c, calibration_for(p.mounting, p.seed));
    const GaitSide side = analyse_gait({t.in});
    const auto& truth = t.sim.truth.strides;
    ASSERT_GE(truth.size(), 22u);
    EXPECT_EQ(side.bout_count, 1) << p.name;

    auto to_gait = [](SimActivity a) {
        return a == SimActivity::StairAscent ? StrideActivity::StairAscent
               : a == SimActivity::StairDescent ? StrideActivity::StairDescent : StrideActivity::Level;
    };
    // Each truth stride (with half a stride of data after it), the transitions included, is found
    // with its activity.
    const double end_s = t.in.time_s.back();
    int checked = 0, wrong = 0;
    for (const auto& ts : truth) {
        if (ts.end_s > end_s - 0.5 * p.stride_s) continue;
        const Stride* found = nullptr;
        for (const auto& s : side.strides)
            if (std::abs(s.start_s - ts.start_s) < 0.1 * p.stride_s && std::abs(s.end_s - ts.end_s) < 0.1 * p.stride_s) found = &s;
        ASSERT_NE(found, nullptr) << p.name << ": no stride for the truth's " << to_string(ts.activity) << " stride at "
                                  << ts.start_s << " s";
        ++checked;
        wrong += found->activity != to_gait(ts.activity);
        EXPECT_EQ(to_string(found->activity), std::string(to_string(ts.activity)))
            << p.name << " stride at " << ts.start_s << " s: contact " << found->flexion_initial_contact_deg
            << " deg, stance min " << found->stance_min_flexion_deg << " deg, loaded " << found->loaded_window_flexion_deg << " deg";
    }
    EXPECT_GE(checked, 18);

    // Truth bouts: the runs of one stair activity in the truth's strides.
    struct Run { StrideActivity type; double start_s, end_s; };
    std::vector<Run> runs;
    for (std::size_t i = 0; i < truth.size(); ++i) {
        if (truth[i].activity == SimActivity::Level) continue;
        if (i == 0 || truth[i - 1].activity != truth[i].activity) runs.push_back({to_gait(truth[i].activity), truth[i].start_s, 0.0});
        runs.back().end_s = truth[i].end_s;
    }
    ASSERT_EQ(runs.size(), 2u);
    ASSERT_EQ(side.stair_bouts.size(), 2u) << p.name;
    double max_peak_err = 0, max_time_err = 0;
    for (std::size_t i = 0; i < 2; ++i) {
        const auto& b = side.stair_bouts[i];
        const auto& r = runs[i];
        EXPECT_EQ(b.type, r.type) << p.name << " bout " << i;
        // The bout is the truth's flight: the simulator's first stair stride lands with the stair
        // pattern (late swing blends into it), so only the heel strikes' own error remains,
        // bounded as in the stride matching above (0.1 stride).
        EXPECT_NEAR(b.start_s, r.start_s, 0.1 * p.stride_s) << p.name << " bout " << i;
        EXPECT_NEAR(b.end_s, r.end_s, 0.1 * p.stride_s) << p.name << " bout " << i;
        max_time_err = std::max({max_time_err, std::abs(b.start_s - r.start_s), std::abs(b.end_s - r.end_s)});
        double truth_peak = -1e9;
        for (double tt = r.start_s; tt <= r.end_s; tt += 0.002) truth_peak = std::max(truth_peak, truth_flexion_deg(t.sim.truth, tt));
        EXPECT_NEAR(b.peak_flexion_deg, truth_peak, 3.0) << p.name << " bout " << i;
        max_peak_err = std::max(max_peak_err, std::abs(b.peak_flexion_deg - truth_peak));
        EXPECT_GE(b.stride_count, 5);
        EXPECT_LE(b.stride_count, 7);
        std::printf("[ figures  ] %s: %s bout %.2f-%.2f s (truth %.2f-%.2f s), %d strides, peak flexion %.1f deg "
                    "(truth %.1f), peak swing %.1f +- %.1f deg\n",
                    p.name, to_string(b.type), b.start_s, b.end_s, r.start_s, r.end_s, b.stride_count, b.peak_flexion_deg,
                    truth_peak, b.peak_swing_flexion_deg.mean, b.peak_swing_flexion_deg.sd);
    }
    // The clinical summaries are over the level strides: the level curve (peak ~62.5 deg), not
    // the stairs' (~95 deg).
    EXPECT_EQ(side.level_stride_count + side.stair_ascent.stride_count + side.stair_descent.stride_count,
              static_cast<int>(side.strides.size()));
    ASSERT_EQ(side.mean_curve_deg.size(), 101u);
    const double level_peak = *std::max_element(side.mean_curve_deg.begin(), side.mean_curve_deg.end());
    EXPECT_NEAR(level_peak, 62.5, 3.0) << p.name;
    EXPECT_NEAR(side.cadence_steps_per_min, 120.0 / p.stride_s, 0.01 * 120.0 / p.stride_s) << p.name;
    ASSERT_EQ(side.stair_ascent.mean_curve_deg.size(), 101u);
    ASSERT_EQ(side.stair_descent.mean_curve_deg.size(), 101u);
    EXPECT_NEAR(side.stair_ascent.flexion_initial_contact_deg.mean, 57.5, 6.0) << p.name;
    EXPECT_LT(side.stair_descent.flexion_initial_contact_deg.mean, 20.0) << p.name;
    std::printf("[ figures  ] %s: %d of %d strides misclassified; %d level, %d ascent, %d descent strides; "
                "bout start/end error max %.2f s; peak flexion error max %.2f deg\n",
                p.name, wrong, checked, side.level_stride_count, side.stair_ascent.stride_count,
                side.stair_descent.stride_count, max_time_err, max_peak_err);
}

INSTANTIATE_TEST_SUITE_P(Stairs, SimStairs,
                         ::testing::Values(StairCase{1.1, SimMounting::Random, 5, "stairs_1_10_random_5"},
                                           StairCase{1.3, SimMounting::UpsideDown, 2, "stairs_1_30_upside_down"}),
                         [](const auto& info) { return std::string(info.param.name); });

// A crouch-like gait (the level knee curve shifted by a constant flexion: lands flexed but does
// not extend under load, nor flex under load) is level, whatever the offset.
TEST(GaitStairs, CrouchGaitIsNoStairGait) {
    const Trial t = run_trial(sim_config(SimMotion::Walking, 30.0, SimMounting::Upright, 1, 9), calibration_for(SimMounting::Upright, 1));
    for (double offset_deg : {15.0, 30.0, 40.0, 50.0}) {
        GaitInput in = t.in;
        for (auto& f : in.knee_flexion_rad) f += offset_deg / kDegPerRad;
        const GaitSide side = analyse_gait({in});
        ASSERT_GE(side.strides.size(), 20u) << offset_deg;
        for (const auto& s : side.strides) EXPECT_EQ(s.activity, StrideActivity::Level) << offset_deg << " deg, stride at " << s.start_s;
        EXPECT_TRUE(side.stair_bouts.empty()) << offset_deg;
        if (offset_deg == 40.0) EXPECT_GE(side.flexion_initial_contact_deg.mean, 40.0) << "the ascent contact threshold is passed";
    }
}

// The rule itself, on hand-made strides: each threshold decides where it says.
TEST(GaitStairs, ClassifyStrideThresholds) {
    GaitParams p;
    Stride s;
    s.flexion_initial_contact_deg = 40.0;
    s.stance_min_flexion_deg = 20.0;
    s.loaded_window_flexion_deg = 45.0;
    EXPECT_EQ(classify_stride(s, p), StrideActivity::StairAscent);
    s.stance_min_flexion_deg = 20.1;
    EXPECT_EQ(classify_stride(s, p), StrideActivity::Level);
    s.flexion_initial_contact_deg = 30.0;
    s.stance_min_flexion_deg = 5.0;  // extends by 25 deg, but contact below 40 deg: no ascent
    s.loaded_window_flexion_deg = 49.75;
    EXPECT_EQ(classify_stride(s, p), StrideActivity::Level);
    s.loaded_window_flexion_deg = 50.0;
    EXPECT_EQ(classify_stride(s, p), StrideActivity::StairDescent);
    s.flexion_initial_contact_deg = 40.0;  // landing flexed is no descent
    s.stance_min_flexion_deg = 30.0;
    s.loaded_window_flexion_deg = 70.0;
    EXPECT_EQ(classify_stride(s, p), StrideActivity::Level);
    s.flexion_initial_contact_deg = 30.0;
    s.loaded_window_flexion_deg = 50.0;
    EXPECT_EQ(classify_stride(s, p), StrideActivity::StairDescent);
    p.stair_descent_min_loaded_flexion_deg = 25.0;
    EXPECT_EQ(classify_stride(s, p), StrideActivity::Level);
}

// gait.json and the strides CSV carry the stairs: stair_bouts, per-activity counts, each stride's activity.
TEST_F(AnglesFile, StairsInGaitJsonAndStridesCsv) {
    SimConfig c = sim_config(SimMotion::Stairs, 30.0, SimMounting::Upright, 1, 3);
    const Trial t = run_trial(c, calibration_for(SimMounting::Upright, 1));
    const GaitSide side = analyse_gait({t.in});
    ASSERT_EQ(side.stair_bouts.size(), 2u);
    const std::string g = (dir / "gait.json").string(), csv = (dir / "strides.csv").string();
    write_gait_json(g, side);
    write_gait_strides_csv(csv, side);
    std::ifstream js(g);
    const auto j = nlohmann::json::parse(js);
    ASSERT_EQ(j["stair_bouts"].size(), 2u);
    EXPECT_EQ(j["stair_bouts"][0]["type"], "stair_ascent");
    EXPECT_EQ(j["stair_bouts"][1]["type"], "stair_descent");
    for (const char* k : {"start_s", "end_s", "stride_count", "peak_flexion_deg", "peak_swing_flexion_deg"})
        EXPECT_TRUE(j["stair_bouts"][0].contains(k)) << k;
    EXPECT_EQ(j["stride_count_by_activity"]["stair_ascent"].get<int>(), side.stair_ascent.stride_count);
    EXPECT_EQ(j["stride_count_by_activity"]["level"].get<int>(), side.level_stride_count);
    EXPECT_EQ(j["stair_activities"]["stair_descent"]["mean_curve_deg"].size(), 101u);
    int ascents = 0;
    for (const auto& st : j["strides"]) ascents += st["activity"] == "stair_ascent";
    EXPECT_EQ(ascents, side.stair_ascent.stride_count);
    EXPECT_EQ(j["parameters"]["stair_ascent_min_contact_deg"].get<double>(), 40.0);
    std::ifstream cf(csv);
    std::string header, line;
    std::getline(cf, header);
    EXPECT_TRUE(header.ends_with(",excluded_reason,activity")) << header;
    int rows_ascent = 0;
    while (std::getline(cf, line)) rows_ascent += line.ends_with(",stair_ascent");
    EXPECT_EQ(rows_ascent, side.stair_ascent.stride_count);
}

// gait.json read back typed: writing what load_gait_json read gives the same file, byte for byte,
// for both legs, excluded strides, sit-to-stand, walk windows, stairs and non-default settings.
TEST_F(AnglesFile, GaitJsonReadBackWritesTheSameFile) {
    const Trial stairs = run_trial(sim_config(SimMotion::Stairs, 30.0, SimMounting::Upright, 1, 3),
                                   calibration_for(SimMounting::Upright, 1));
    const Trial walk = run_trial(sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 2, 4),
                                 calibration_for(SimMounting::Upright, 2));
    GaitParams params;
    params.min_stride_s = 0.55;
    params.heel_strike_rule = HeelStrikeRule::FirstMinimum;
    params.min_stair_bout_strides = 3;
    params.toe_off_stride_share = 0.4;
    GaitSide left = analyse_gait({stairs.in}), right = analyse_gait({walk.in});
    left.source = "left \"knee\".csv";
    right.close_swing_peaks = 7;  // not 0, so that a loader dropping it would write another file
    left.excluded.push_back({1, 2.5, 2.9, ExclusionReason::StrideTimeTooShort});
    right.excluded.push_back({0, 7.0, 9.9, ExclusionReason::MissingSwing});
    right.sit_to_stand.repetitions.push_back({1.0, 2.5, 5.0, std::nan(""), std::nan(""), 1.5, 95.0, 2.0});
    ASSERT_FALSE(left.stair_bouts.empty());
    ASSERT_FALSE(right.walk_over_time.empty());
    const std::string g = p("gait.json"), again = p("again.json");
    write_gait_json(g, left, &right, params);
    const GaitResult r = load_gait_json(g);
    ASSERT_TRUE(r.right.has_value());
    EXPECT_EQ(r.side.strides.size(), left.strides.size());
    EXPECT_EQ(r.side.excluded.at(0).reason, ExclusionReason::StrideTimeTooShort);
    EXPECT_EQ(r.right->excluded.at(0).reason, ExclusionReason::MissingSwing);
    EXPECT_EQ(r.side.stair_bouts.size(), left.stair_bouts.size());
    EXPECT_EQ(r.params.min_stride_s, 0.55);
    EXPECT_EQ(r.params.heel_strike_rule, HeelStrikeRule::FirstMinimum);
    EXPECT_EQ(r.params.min_stair_bout_strides, 3);
    EXPECT_EQ(r.params.toe_off_stride_share, 0.4);
    EXPECT_EQ(r.right->close_swing_peaks, 7);
    EXPECT_EQ(r.side.stride_time_s.mean, left.stride_time_s.mean);
    EXPECT_TRUE(std::isnan(r.right->sit_to_stand.repetitions.at(0).end_s));
    EXPECT_EQ(r.symmetry_index_percent.at("peak_swing_flexion"),
              symmetry_index_percent(left.peak_swing_flexion_deg.mean, right.peak_swing_flexion_deg.mean));
    write_gait_json(again, r.side, &*r.right, r.params);
    EXPECT_EQ(slurp(again), slurp(g));
}

// A gait.json the writer could not have written: one line naming the field and what is wrong.
TEST_F(AnglesFile, GaitJsonWrongWordsCountsAndWholeNumbersAreNamed) {
    const Trial t = run_trial(sim_config(SimMotion::Walking, 15.0, SimMounting::Upright, 1, 3), calibration_for(SimMounting::Upright, 1));
    GaitSide side = analyse_gait({t.in});
    side.excluded.push_back({0, 1.0, 1.2, ExclusionReason::MissingToeOff});
    ASSERT_GE(side.strides.size(), 3u);
    write_gait_json(p("g.json"), side);
    const auto good = nlohmann::json::parse(slurp(p("g.json")));
    auto error_of = [&](const nlohmann::json& j) -> std::string {
        write_file(p("bad.json"), j.dump());
        try {
            (void)load_gait_json(p("bad.json"));
        } catch (const Error& e) {
            return e.reason();
        }
        return "accepted";
    };
    auto j = good;
    j["excluded_strides"][0]["reason"] = "<b>x</b>";
    EXPECT_EQ(error_of(j), "excluded_strides[0].reason: unknown word '<b>x</b>'");
    j = good;
    j["strides"][2]["activity"] = "jumping";
    EXPECT_EQ(error_of(j), "strides[2].activity: unknown word 'jumping'");
    j = good;
    j["stride_count"] = side.strides.size() + 1;
    EXPECT_EQ(error_of(j), "stride_count: " + std::to_string(side.strides.size() + 1) + ", but strides has " +
                               std::to_string(side.strides.size()) + " entries");
    j = good;
    j["strides"][1]["bout"] = 0.5;
    EXPECT_EQ(error_of(j), "strides[1].bout: expected a whole number");
    j = good;
    j.erase("strides");
    EXPECT_EQ(error_of(j), "strides: missing (expected an array)");
    j = good;
    j["parameters"]["heel_strike_rule"] = "last_minimum";
    EXPECT_EQ(error_of(j), "parameters.heel_strike_rule: unknown word 'last_minimum'");
    EXPECT_EQ(error_of(good), "accepted");
}

// Every enum word reads back as its value; any other word is refused.
TEST(GaitWords, EveryEnumWordReadsBack) {
    for (auto r : {ExclusionReason::MissingHeelStrike, ExclusionReason::MissingSwing, ExclusionReason::StrideTimeTooShort,
                   ExclusionReason::StrideTimeTooLong, ExclusionReason::MissingToeOff, ExclusionReason::StancePercentOutOfRange}) {
        ExclusionReason back = r == ExclusionReason::MissingSwing ? ExclusionReason::MissingToeOff : ExclusionReason::MissingSwing;
        EXPECT_TRUE(from_string(to_string(r), back)) << to_string(r);
        EXPECT_EQ(back, r);
    }
    EXPECT_STREQ(to_string(ExclusionReason::StancePercentOutOfRange), "stance_percent_out_of_range");
    for (auto a : {StrideActivity::Level, StrideActivity::StairAscent, StrideActivity::StairDescent}) {
        StrideActivity back{};
        EXPECT_TRUE(from_string(to_string(a), back) && back == a) << to_string(a);
    }
    for (auto e : {GaitEventType::ToeOff, GaitEventType::MidSwing, GaitEventType::HeelStrike}) {
        GaitEventType back{};
        EXPECT_TRUE(from_string(to_string(e), back) && back == e) << to_string(e);
    }
    for (auto e : {SwingPolarity::Auto, SwingPolarity::Positive, SwingPolarity::Negative}) {
        SwingPolarity back{};
        EXPECT_TRUE(from_string(to_string(e), back) && back == e) << to_string(e);
    }
    for (auto e : {HeelStrikeRule::FirstMinimum, HeelStrikeRule::ZeroCrossing}) {
        HeelStrikeRule back{};
        EXPECT_TRUE(from_string(to_string(e), back) && back == e) << to_string(e);
    }
    ExclusionReason r{};
    EXPECT_FALSE(from_string("Missing_Swing", r));
    EXPECT_FALSE(from_string("", r));
}

// The parameter table is what gait.json and the strides CSV hold: each parameter a mean/SD object
// of the side, a value of each stride and a column of the CSV, with the stride's value.
TEST_F(AnglesFile, ParameterTableDrivesGaitJsonAndStridesCsv) {
    const Trial t = run_trial(sim_config(SimMotion::Walking, 15.0, SimMounting::Upright, 1, 3), calibration_for(SimMounting::Upright, 1));
    const GaitSide side = analyse_gait({t.in});
    ASSERT_FALSE(side.strides.empty());
    write_gait_json(p("g.json"), side);
    write_gait_strides_csv(p("s.csv"), side);
    const auto j = nlohmann::json::parse(slurp(p("g.json")));
    std::istringstream csv(slurp(p("s.csv")));
    std::string header, row;
    std::getline(csv, header);
    std::getline(csv, row);
    auto fields = [](const std::string& line) {
        std::vector<std::string> f;
        std::istringstream ss(line);
        for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
        return f;
    };
    const auto names = fields(header), values = fields(row);
    EXPECT_EQ(kGaitParameterCount, 10u);
    for (const auto& g : kGaitParameters) {
        EXPECT_EQ(j.at(g.name).at("mean").get<double>(), (side.*g.summary).mean) << g.name;
        EXPECT_EQ(j.at("strides").at(0).at(g.name).get<double>(), side.strides[0].*g.stride) << g.name;
        const auto col = std::find(names.begin(), names.end(), g.name) - names.begin();
        ASSERT_LT(static_cast<std::size_t>(col), names.size()) << g.name;
        EXPECT_NEAR(std::stod(values.at(static_cast<std::size_t>(col))), side.strides[0].*g.stride, 0.5e-2) << g.name;
    }
}

// One angles.csv reader for both later stages: the gait stage needs the shank rate, the report
// the two estimates (an empty acc_only_deg is undefined, NaN).
TEST_F(AnglesFile, OneReaderGivesEachStageItsColumns) {
    const std::string path = write("a.csv", std::string(kHeader) + "0.00,1.5,1.25,,20,4\n0.01,2.5,2.25,2.0,21,0\n");
    const AnglesCsv report = load_angles_csv(path, {.estimates = true});
    ASSERT_EQ(report.size(), 2u);
    EXPECT_TRUE(report.has_gyr_only && report.has_acc_only && report.has_flags);
    EXPECT_EQ(report.knee_flexion_deg[1], 2.5);
    EXPECT_EQ(report.gyr_only_deg[0], 1.25);
    EXPECT_TRUE(std::isnan(report.acc_only_deg[0]));
    EXPECT_EQ(report.acc_only_deg[1], 2.0);
    EXPECT_EQ(report.flags[0], 4);
    EXPECT_TRUE(report.shank_rate_deg_s.empty());
    const auto tracks = load_gait_inputs(path);
    ASSERT_EQ(tracks.size(), 1u);
    EXPECT_DOUBLE_EQ(tracks[0].shank_rate_rad_s[1], 21 * kRadPerDeg);
    EXPECT_DOUBLE_EQ(tracks[0].knee_flexion_rad[0], 1.5 * kRadPerDeg);
    // Without the shank rate: the report reads it, the gait stage names the column.
    const std::string no_rate = write("b.csv", "time_s,knee_flexion_deg\n0,1\n0.01,2\n");
    EXPECT_EQ(load_angles_csv(no_rate).size(), 2u);
    EXPECT_NE(error_of("time_s,knee_flexion_deg\n0,1\n0.01,2\n").find("a.csv:1: missing column 'shank_rate_deg_s'"),
              std::string::npos);
}

// --- real data --------------------------------------------------------------------------------

// Starts of the runs of 1 in the reference's left_foot_stationary column [s] (frame 1-based).
std::vector<double> stationary_run_starts(const std::string& path, double rate_hz) {
    std::ifstream f(path);
    std::string line;
    std::getline(f, line);
    std::vector<double> starts;
    int prev = 0;
    while (std::getline(f, line)) {
        const auto c = line.find(',');
        const int frame = std::stoi(line.substr(0, c)), v = std::stoi(line.substr(c + 1));
        if (v == 1 && prev == 0) starts.push_back((frame - 1) / rate_hz);
        prev = v;
    }
    return starts;
}

TEST(GaitRealData, NeuraWalkLeftStridesAndMeanCurve) {
    const std::string base = "data/neura-walk-left/";
    KNEEIMU_REQUIRE_SHARED(base + "S02-Trial-Walk-1-left-foot-stationary.csv");
    const ImuRecording thigh = read_xsens_text(shared_path(base + "S02-Trial-Walk-1-000_00B40C45.txt"));
    const ImuRecording shank = read_xsens_text(shared_path(base + "S02-Trial-Walk-1-000_00B40C44.txt"));
    const auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    const Calibration cal = calibrate(segs[0]);
    const auto angles = estimate_angles(segs[0], cal);
    const GaitInput in = gait_input(segs[0], angles);
    const GaitSide side = analyse_gait({in});
    EXPECT_EQ(side.polarity, SwingPolarity::Positive);
    for (const auto& n : gait_notices(side, GaitParams{}, "")) ADD_FAILURE() << "real walk: " << n.text;

    const double rate = in.rate_hz;
    const double bout_from = (1120 - 1) / rate, bout_to = (2074 - 1) / rate;
    const auto ref = stationary_run_starts(shared_path(base + "S02-Trial-Walk-1-left-foot-stationary.csv"), rate);
    ASSERT_GE(ref.size(), 6u);
    // Every stride inside the walking bout.
    ASSERT_FALSE(side.strides.empty());
    for (const auto& s : side.strides) {
        EXPECT_GE(s.start_s, bout_from - 0.5);
        EXPECT_LE(s.end_s, bout_to + 0.5);
    }
    // Reference: the runs of 1 (foot stationary) follow each heel strike by a fraction of stance
    // (0.3-0.45 s here): each detected heel strike precedes its own reference run start.
    const auto hs = times_of(side.events, GaitEventType::HeelStrike);
    std::vector<int> run_of;
    for (double h : hs) {
        int which = -1;
        for (std::size_t i = 0; i < ref.size(); ++i)
            if (ref[i] - h > -0.10 && ref[i] - h < 0.45) which = static_cast<int>(i);
        EXPECT_GE(which, 0) << "heel strike at " << h << " s has no reference run after it";
        if (!run_of.empty()) EXPECT_GT(which, run_of.back()) << "two heel strikes before one run, at " << h;
        run_of.push_back(which);
    }
    // The first run starts with the data (frame 1120: standing before the first step), so no
    // heel strike precedes it: the reference has ref.size() - 2 strides with a heel strike at
    // each end, one per pair of consecutive runs from the second on.
    const std::size_t ref_strides = ref.size() - 2;
    std::printf("[ figures  ] neura-walk-left: %zu strides (%zu excluded), reference %zu strides\n",
                side.strides.size(), side.excluded.size(), ref_strides);
    EXPECT_EQ(side.strides.size(), ref_strides);
    EXPECT_EQ(hs.size(), ref_strides + 1);
    // Stride times: each within 0.15 s of its reference run-to-run time (the run onsets are a
    // hand-judged foot-flat, jittering by ~0.1 s), the mean within 4 %.
    double ours = 0, theirs = 0;
    // The last stride ends in the stopping step, whose foot is stationary at once (no roll-over):
    // its run onset is no heel-strike reference; it is left out of this comparison.
    for (std::size_t i = 0; i + 2 < hs.size() && i + 1 < run_of.size(); ++i) {
        if (run_of[i] < 0 || run_of[i + 1] < 0) continue;
        const double r = ref[static_cast<std::size_t>(run_of[i + 1])] - ref[static_cast<std::size_t>(run_of[i])];
        EXPECT_NEAR(hs[i + 1] - hs[i], r, 0.15) << "stride from " << hs[i] << " s";
        ours += hs[i + 1] - hs[i];
        theirs += r;
    }
    EXPECT_NEAR(ours / theirs, 1.0, 0.04);
    std::printf("[ figures  ] neura-walk-left: mean stride time %.3f s, reference %.3f s\n",
                ours / static_cast<double>(ref_strides - 1), theirs / static_cast<double>(ref_strides - 1));
    // Vicon mean curve with the same events.
    std::ifstream vf(shared_path(base + "S02-Trial-Walk-1-vicon-left-knee-flexion.csv"));
    std::string line;
    std::getline(vf, line);
    GaitInput vicon;
    vicon.rate_hz = rate;
    while (std::getline(vf, line)) {
        const auto c = line.find(',');
        vicon.time_s.push_back(std::stod(line.substr(0, c)));
        vicon.knee_flexion_rad.push_back(std::stod(line.substr(c + 1)) / kDegPerRad);
    }
    std::vector<double> vmean(101, 0.0);
    for (const auto& s : side.strides) {
        const auto curve = normalised_curve_deg(vicon, s.start_s - segs[0].t0_s, s.end_s - segs[0].t0_s);
        for (std::size_t i = 0; i <= 100; ++i) vmean[i] += curve[i] / static_cast<double>(side.strides.size());
    }
    const double imu_peak = *std::max_element(side.mean_curve_deg.begin(), side.mean_curve_deg.end());
    const double vicon_peak = *std::max_element(vmean.begin(), vmean.end());
    std::printf("[ figures  ] mean-curve peak swing flexion: IMU %.1f deg, Vicon %.1f deg (difference %.1f deg); "
                "cadence %.1f steps/min, stance %.1f %%\n",
                imu_peak, vicon_peak, imu_peak - vicon_peak, side.cadence_steps_per_min, side.stance_percent.mean);
    EXPECT_NEAR(imu_peak, vicon_peak, 5.0) << "depends on the real-data calibration (being improved)";
    // Level walking: no stride is a stair stride.
    for (const auto& s : side.strides) {
        std::printf("[ figures  ] neura-walk-left stride at %.2f s: contact %.1f deg, stance min %.1f deg, "
                    "30-50 %% mean %.1f deg -> %s\n",
                    s.start_s, s.flexion_initial_contact_deg, s.stance_min_flexion_deg, s.loaded_window_flexion_deg,
                    to_string(s.activity));
        EXPECT_EQ(s.activity, StrideActivity::Level) << "stride at " << s.start_s;
    }
    EXPECT_TRUE(side.stair_bouts.empty());
}

}  // namespace
