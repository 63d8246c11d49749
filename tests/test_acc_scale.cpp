// The checks of a trial's physics: the accelerometers' scale against gravity (acc_scale.hpp):
// simulated motions of every kind pass, a recording in g read as m/s^2 (or in mg) is an error naming
// the sensor's file, in calibrate() and at the end of a trial's angles, before anything is committed;
// and a flexion no knee reaches (a gyroscope in deg/s read as rad/s) is an error at that end too.
#include <gtest/gtest.h>

#include "kneeimu/acc_scale.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/pipeline.hpp"
#include "sim_pipeline.hpp"

namespace kneeimu {
namespace {

AlignedSegment walk(SimMotion motion = SimMotion::Walking, double duration_s = 20.0, SimMounting m = SimMounting::Random) {
    SimConfig c;
    c.motion = motion;
    c.duration_s = duration_s;
    c.mounting = m;
    AlignedSegment s = test::aligned(simulate(c));
    s.thigh_sensor.file = "thigh.csv";
    s.shank_sensor.file = "shank.csv";
    return s;
}

void scale(std::vector<Eigen::Vector3d>& acc, double factor) {
    for (auto& a : acc) a *= factor;
}

std::string error_of(const AccScaleCheck& c) {
    try {
        c.check();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

TEST(AccScale, EveryMotionInMetresPerSecondSquaredPasses) {
    for (SimMotion m : {SimMotion::Calibration, SimMotion::Walking, SimMotion::SitToStand, SimMotion::StaticHold,
                        SimMotion::Stairs}) {
        AccScaleCheck c;
        c.add(walk(m));
        EXPECT_EQ(error_of(c), "") << static_cast<int>(m);
    }
}

TEST(AccScale, GReadAsMetresPerSecondSquaredIsAnErrorNamingTheFile) {
    AlignedSegment s = walk();
    scale(s.shank_acc_m_s2, 1.0 / kStandardGravity_m_s2);  // the shank's file in g
    AccScaleCheck c;
    c.add(s);
    const std::string e = error_of(c);
    EXPECT_EQ(e.rfind("shank.csv: the shank accelerometer's magnitude has an RMS of 1", 0), 0u) << e;
    EXPECT_NE(e.find("--acc-unit g"), std::string::npos) << e;
    scale(s.thigh_acc_m_s2, 1000.0 / kStandardGravity_m_s2);  // the thigh's in mg: named first
    AccScaleCheck mg;
    mg.add(s);
    EXPECT_EQ(error_of(mg).rfind("thigh.csv: the thigh accelerometer", 0), 0u) << error_of(mg);
    EXPECT_NE(error_of(mg).find("in mg"), std::string::npos) << error_of(mg);
}

TEST(AccScale, UnderTwoSecondsIsNotJudged) {
    AlignedSegment s = walk(SimMotion::Walking, 1.5);
    scale(s.thigh_acc_m_s2, 1.0 / kStandardGravity_m_s2);
    AccScaleCheck c;
    c.add(s);
    EXPECT_EQ(error_of(c), "");
}

TEST(AccScale, CalibrateRefusesItEvenWithForce) {
    AlignedSegment s = walk(SimMotion::Calibration, 30.0);
    scale(s.thigh_acc_m_s2, 1.0 / kStandardGravity_m_s2);
    scale(s.shank_acc_m_s2, 1.0 / kStandardGravity_m_s2);
    CalibrationOptions o;
    o.force = true;
    try {
        calibrate(s, o, {"thigh.csv", "shank.csv"});
        FAIL() << "calibrated a recording in g";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("not in m/s^2"), std::string::npos) << e.what();
    }
}

TEST(AccScale, TrialAnglesEndsWithTheErrorBeforeTheCallerCommits) {
    const AlignedSegment cal_seg = walk(SimMotion::Calibration, 30.0, SimMounting::Upright);
    const Calibration cal = calibrate(cal_seg, CalibrationOptions{}, {"thigh.csv", "shank.csv"});
    AlignedSegment s = walk(SimMotion::Walking, 20.0, SimMounting::Upright);
    const double rate = s.rate_hz;
    scale(s.thigh_acc_m_s2, 1.0 / kStandardGravity_m_s2);
    scale(s.shank_acc_m_s2, 1.0 / kStandardGravity_m_s2);
    TrialAngles run(chunks_of({s}), cal, rate, KneeAngleParams{});
    std::size_t angles = 0;
    EXPECT_TRUE(run.next([&](const AlignedChunk&, const std::vector<KneeAngleSample>& a) { angles += a.size(); }));
    EXPECT_GT(angles, 0u);
    EXPECT_THROW(run.next({}), Error);  // the end: judged there
}

TEST(TrialEnd, FlexionNoKneeReachesIsAnErrorWithItsTime) {
    const AlignedSegment cal_seg = walk(SimMotion::Calibration, 30.0, SimMounting::Upright);
    const Calibration cal = calibrate(cal_seg, CalibrationOptions{}, {"thigh.csv", "shank.csv"});
    for (const double gyr_factor : {1.0, kDegPerRad}) {  // as recorded; deg/s read as rad/s
        AlignedSegment s = walk(SimMotion::SitToStand, 20.0, SimMounting::Upright);
        scale(s.thigh_gyr_rad_s, gyr_factor);
        scale(s.shank_gyr_rad_s, gyr_factor);
        // The bound alone (GyrScaleCheck, off as with --force, names the unit first otherwise).
        TrialAngles run(chunks_of({s}), cal, s.rate_hz, KneeAngleParams{}, true, false);
        double lowest = 0, highest = 0;
        const AngleSink sink = [&](const AlignedChunk&, const std::vector<KneeAngleSample>& a) {
            for (const auto& x : a) lowest = std::min(lowest, x.fused_rad), highest = std::max(highest, x.fused_rad);
        };
        ASSERT_TRUE(run.next(sink));
        if (gyr_factor == 1.0) {
            EXPECT_FALSE(run.next(sink));  // a sit-to-stand: 0 to ~100 deg
            EXPECT_GT(highest * kDegPerRad, 60.0);
            continue;
        }
        ASSERT_TRUE(lowest * kDegPerRad < kMinPlausibleFlexion_deg || highest * kDegPerRad > kMaxPlausibleFlexion_deg)
            << "the case does not test the bound: " << lowest * kDegPerRad << ".." << highest * kDegPerRad;
        try {
            run.next(sink);
            FAIL() << "angles of a gyroscope in deg/s were accepted";
        } catch (const Error& e) {
            EXPECT_EQ(std::string(e.what()).rfind("thigh.csv: the knee flexion reaches ", 0), 0u) << e.what();
            EXPECT_NE(std::string(e.what()).find("deg/s read as rad/s"), std::string::npos) << e.what();
        }
    }
}

}  // namespace
}  // namespace kneeimu
