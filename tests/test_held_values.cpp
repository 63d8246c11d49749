// Held values: a logger or app that repeats a sensor's last sample for lost ones writes rows that
// look like measurements. While the leg turns, the gyroscope's stale rate is integrated as if it
// were measured, without a word (60 ms held mid-swing, measured here: 3.2 deg RMS over it and the
// second after; repaired 2.1; the untouched walk 1.9). Such a row (all six values equal to the
// previous row's, turning, the other sensor not repeating) is a bad value, repaired and flagged;
// a still leg, or both sensors repeating (a noise-free rigid turn), is kept.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <string>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/sim_cases.hpp"

using namespace kneeimu;

namespace {

// Rows [from, to) of `rec` repeat row from - 1 (a held sample).
void hold(ImuRecording& rec, std::size_t from, std::size_t to) {
    for (std::size_t i = from; i < to; ++i) {
        rec.acc_m_s2[i] = rec.acc_m_s2[from - 1];
        rec.gyr_rad_s[i] = rec.gyr_rad_s[from - 1];
    }
}

// The first row at or after `from` where the shank turns faster than 2 rad/s (mid-swing).
std::size_t swinging(const ImuRecording& shank, std::size_t from) {
    while (shank.gyr_rad_s[from].norm() < 2.0) ++from;
    return from;
}

}  // namespace

TEST(HeldValues, OneSensorRepeatingWhileTurningIsRepairedAndFlagged) {
    const SimConfig cal_c = test::realistic_sim_config(SimMotion::Calibration, 20.0, SimMounting::Upright, 4, 8);
    const SimResult cal_sim = simulate(cal_c);
    const Calibration cal = calibrate(align(cal_sim.thigh, cal_sim.shank).front());
    const SimResult walk = simulate(test::realistic_sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 4, 8));
    ImuRecording shank = walk.shank;
    const std::size_t from = swinging(shank, 1000), to = from + 6;  // 60 ms held
    hold(shank, from, to);

    AlignOptions o;
    o.max_gap_s = 0.25;
    const auto segs = align(walk.thigh, shank, o);
    ASSERT_EQ(segs.size(), 1u);
    const AlignedSegment& seg = segs.front();
    ASSERT_EQ(seg.size(), walk.thigh.size());
    for (std::size_t k = from - 1; k <= to; ++k)
        EXPECT_EQ(seg.flags[k] & kFlagBadValue, k >= from && k < to ? kFlagBadValue : 0) << k;
    // Repaired between the last measured row and the next, not held at the stale value.
    const std::size_t mid = (from + to) / 2;
    const Eigen::Vector3d expect = walk.shank.gyr_rad_s[from - 1] +
                                   (walk.shank.gyr_rad_s[to] - walk.shank.gyr_rad_s[from - 1]) *
                                       (static_cast<double>(mid - from + 1) / static_cast<double>(to - from + 1));
    EXPECT_LT((seg.shank_gyr_rad_s[mid] - expect).norm(), 1e-9);

    // The angle over the held stretch and the second after it, against the truth: as the
    // untouched walk's, where the held rows taken as measured (as before) are far off.
    auto rms_deg = [&](const AlignedSegment& s) {
        const auto angles = estimate_angles(s, cal);
        double se = 0.0;
        for (std::size_t k = from; k < to + 100; ++k) {
            const double e = (angles[k].fused_rad - walk.truth.knee_flexion_rad[k]) * kDegPerRad;
            se += e * e;
        }
        return std::sqrt(se / static_cast<double>(to + 100 - from));
    };
    const double untouched = rms_deg(align(walk.thigh, walk.shank, o).front());
    AlignedSegment as_measured = seg;
    for (std::size_t k = from; k < to; ++k) {
        as_measured.shank_acc_m_s2[k] = shank.acc_m_s2[k];
        as_measured.shank_gyr_rad_s[k] = shank.gyr_rad_s[k];
        as_measured.flags[k] = 0;
    }
    const double repaired = rms_deg(seg), held = rms_deg(as_measured);
    EXPECT_LT(repaired, untouched + 1.0) << "untouched " << untouched << ", held as measured " << held;
    EXPECT_GT(held, repaired + 0.5) << "untouched " << untouched << ", repaired " << repaired;
}

TEST(HeldValues, AStillLegAndBothSensorsRepeatingAreKept) {
    const SimResult walk = simulate(test::sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 4, 8));
    // Both sensors repeating at once (a noise-free rigid turn, a still leg): kept as measured.
    ImuRecording thigh = walk.thigh, shank = walk.shank;
    const std::size_t from = swinging(shank, 1000), to = from + 20;
    hold(thigh, from, to);
    hold(shank, from, to);
    auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    for (std::size_t k = from; k < to; ++k) EXPECT_EQ(segs.front().flags[k], 0) << k;

    // One sensor repeating while it does not turn (below kHeldValueMinRate_rad_s): kept.
    shank = walk.shank;
    std::size_t still = 0;
    while (shank.gyr_rad_s[still].norm() >= kHeldValueMinRate_rad_s || shank.gyr_rad_s[still + 1].norm() >= kHeldValueMinRate_rad_s)
        ++still;
    hold(shank, still + 1, still + 5);
    segs = align(walk.thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    for (std::size_t k = still + 1; k < still + 5; ++k) EXPECT_EQ(segs.front().flags[k], 0) << k;
}

// Held longer than --max-gap: the trial's error says the rows were held, not NaN/Inf (the file
// holds none: `kneeimu info` says 0 bad values).
TEST(HeldValues, AHoldLongerThanTheGapLimitIsNamedAsHeld) {
    const SimResult walk = simulate(test::realistic_sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 4, 8));
    ImuRecording shank = walk.shank;
    const std::size_t from = swinging(shank, 1000);
    hold(shank, from, from + 40);  // 0.4 s > the default 0.25 s
    try {
        align(walk.thigh, shank);
        FAIL() << "a 0.4 s hold was bridged";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("40 bad values (NaN/Inf, or held: rows repeating the previous row exactly while turning)"),
                  std::string::npos)
            << m;
    }
}
