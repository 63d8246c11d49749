// The gyroscopes' scale against the accelerometers' angle (gyr_scale_check.hpp): a gyroscope in
// rad/s read as deg/s turned the knee 57 times too little and a walk read 26 deg of swing for 62
// without a word (calibrated on a recording in the right unit). Every simulated motion, realistic
// sensors, both legs, three mountings: ratios near 1 and no refusal; either unit error: refused,
// naming it; off as with --force.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/gyr_scale_check.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/units.hpp"
#include "sim_pipeline.hpp"
#include "support/sim_cases.hpp"

namespace kneeimu {
namespace {

void scale(std::vector<Eigen::Vector3d>& v, double factor) {
    for (auto& x : v) x *= factor;
}

// The trial's angles through TrialAngles; "" or the Error's text.
std::string run_trial(const AlignedSegment& s, const Calibration& cal, bool checks = true) {
    TrialAngles run(chunks_of({s}), cal, s.rate_hz, KneeAngleParams{}, checks, checks);
    try {
        while (run.next([](const AlignedChunk&, const std::vector<KneeAngleSample>&) {})) {
        }
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

TEST(GyrScale, EveryMotionAsRecordedPassesAndEitherUnitErrorIsNamed) {
    int judged = 0;
    double lo = 1e9, hi = 0;
    for (const SimMounting m : {SimMounting::Upright, SimMounting::UpsideDown, SimMounting::Random})
        for (const SimSide side : {SimSide::Left, SimSide::Right}) {
            const Calibration cal = calibrate(
                test::aligned(simulate(test::realistic_sim_config(SimMotion::Calibration, 30.0, m, 11, 12, side))));
            for (const SimMotion motion : {SimMotion::Walking, SimMotion::Stairs, SimMotion::SitToStand}) {
                SCOPED_TRACE(fmt::format("{} {} {}", static_cast<int>(m), to_string(side), static_cast<int>(motion)));
                AlignedSegment s =
                    test::aligned(simulate(test::realistic_sim_config(motion, 40.0, m, 11, 13, side)));
                s.thigh_sensor.file = "thigh.csv";
                GyrScaleCheck c(s.rate_hz);
                c.add(estimate_angles(s, cal), true);
                ASSERT_TRUE(c.median_ratio()) << c.windows() << " windows";
                EXPECT_GT(*c.median_ratio(), 0.5);
                EXPECT_LT(*c.median_ratio(), 2.0);
                ++judged;
                lo = std::min(lo, *c.median_ratio()), hi = std::max(hi, *c.median_ratio());
                EXPECT_EQ(run_trial(s, cal), "");
                if (motion != SimMotion::Walking) continue;
                AlignedSegment small = s, large = s;
                for (auto* v : {&small.thigh_gyr_rad_s, &small.shank_gyr_rad_s}) scale(*v, kRadPerDeg);
                for (auto* v : {&large.thigh_gyr_rad_s, &large.shank_gyr_rad_s}) scale(*v, kDegPerRad);
                const std::string e_small = run_trial(small, cal), e_large = run_trial(large, cal);
                EXPECT_EQ(e_small.rfind("thigh.csv: the gyroscopes turn the knee 1/", 0), 0u) << e_small;
                EXPECT_NE(e_small.find("rad/s read as deg/s"), std::string::npos) << e_small;
                EXPECT_NE(e_large.find("deg/s read as rad/s"), std::string::npos) << e_large;
                EXPECT_EQ(run_trial(small, cal, false), "");  // --force
            }
        }
    EXPECT_EQ(judged, 18);
    std::printf("[ figures  ] gyroscope / accelerometer angle span, 18 realistic trials: %.2f .. %.2f\n", lo, hi);
}

// calibrate() on such a recording sees no motion in the gyroscopes: it says the accelerometers saw
// it (before: "only 0.0 s of leg motion ... repeat the calibration, moving the whole leg").
TEST(GyrScale, CalibrateNamesTheUnitWhereOnlyTheAccelerometersMove) {
    AlignedSegment s = test::aligned(simulate(test::sim_config(SimMotion::Calibration, 30.0, SimMounting::Random, 1, 2)));
    for (auto* v : {&s.thigh_gyr_rad_s, &s.shank_gyr_rad_s}) scale(*v, kRadPerDeg);
    try {
        calibrate(s);
        FAIL() << "calibrated";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("a gyroscope in rad/s read as deg/s"), std::string::npos) << e.what();
    }
}

// Still trials at high rates, or with noisy accelerometers: the accelerometer angle's noise alone
// spanned 10 deg in 4 s at 500 Hz (its tangential term is the gyroscope's derivative) and was judged
// as motion, refusing correct data as a unit error. Its block means are judged.
TEST(GyrScale, NoiseOfAStillTrialIsNotMotion) {
    for (const auto& [rate_hz, acc_noise] : {std::pair{500.0, 0.0}, std::pair{1000.0, 0.0}, std::pair{100.0, 0.8}}) {
        SCOPED_TRACE(fmt::format("{} Hz, acc noise {}", rate_hz, acc_noise));
        SimConfig cc = test::realistic_sim_config(SimMotion::Calibration, 30.0, SimMounting::Random, 3, 4);
        SimConfig hc = test::realistic_sim_config(SimMotion::StaticHold, 40.0, SimMounting::Random, 3, 5);
        cc.rate_hz = hc.rate_hz = rate_hz;
        hc.acc_noise_m_s2 += acc_noise;  // the trial's sensors noisier than the calibration's
        const Calibration cal = calibrate(test::aligned(simulate(cc)));
        const AlignedSegment s = test::aligned(simulate(hc));
        EXPECT_EQ(run_trial(s, cal), "");
    }
}

// A trial too still to show the knee turning (a static hold) is not judged.
TEST(GyrScale, AStillTrialIsNotJudged) {
    const AlignedSegment s = test::aligned(simulate(test::sim_config(SimMotion::StaticHold, 30.0, SimMounting::Upright, 1, 2)));
    const Calibration cal =
        calibrate(test::aligned(simulate(test::sim_config(SimMotion::Calibration, 30.0, SimMounting::Upright, 1, 3))));
    GyrScaleCheck c(s.rate_hz);
    c.add(estimate_angles(s, cal), true);
    EXPECT_FALSE(c.median_ratio());
}

}  // namespace
}  // namespace kneeimu
