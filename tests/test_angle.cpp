#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calibrate/plane_angle.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/error.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

namespace {

struct TrialRun {
    SimResult trial;
    AlignedSegment seg;
    std::vector<KneeAngleSample> angles;
};

Calibration calibration_for(SimMounting m, std::uint64_t mounting_seed) {
    return calibrate(aligned(simulate(sim_config(SimMotion::Calibration, 20.0, m, mounting_seed, 1000 + mounting_seed))));
}

TrialRun run_trial(const SimConfig& c, const Calibration& cal, const KneeAngleParams& p = {}) {
    TrialRun r{simulate(c), {}, {}};
    r.seg = aligned(r.trial);
    r.angles = estimate_angles(r.seg, cal, p);
    return r;
}

// Error of sample k against the truth at the same instant [deg].
double error_deg(const TrialRun& r, std::size_t k) {
    const auto idx = static_cast<std::size_t>(std::llround(r.seg.time_s(k) * r.seg.rate_hz));
    return (r.angles[k].fused_rad - r.trial.truth.knee_flexion_rad.at(idx)) * kDegPerRad;
}

double rmse_deg(const TrialRun& r, double from_s, double to_s = 1e9) {
    double se = 0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < r.angles.size(); ++k) {
        const double t = r.seg.time_s(k);
        if (t < from_s || t > to_s) continue;
        se += error_deg(r, k) * error_deg(r, k);
        ++n;
    }
    return std::sqrt(se / static_cast<double>(n));
}

struct MountCase {
    SimMounting mounting;
    std::uint64_t seed;
    const char* name;
};
class WalkingMounting : public ::testing::TestWithParam<MountCase> {};

TEST_P(WalkingMounting, FusedRmseBelowOneDegree) {
    const auto& p = GetParam();
    const Calibration cal = calibration_for(p.mounting, p.seed);
    const TrialRun r = run_trial(sim_config(SimMotion::Walking, 30.0, p.mounting, p.seed, 77), cal);
    const double rmse = rmse_deg(r, 3.0);
    EXPECT_LT(rmse, 1.0) << p.name;
    // Not a flat line: the walk really bends the knee, and kneeimu sees it.
    double peak = 0;
    for (const auto& a : r.angles) peak = std::max(peak, a.fused_rad * kDegPerRad);
    EXPECT_GT(peak, 50.0);
}

INSTANTIATE_TEST_SUITE_P(Mountings, WalkingMounting,
                         ::testing::Values(MountCase{SimMounting::Upright, 1, "upright"},
                                           MountCase{SimMounting::UpsideDown, 2, "upside_down"},
                                           MountCase{SimMounting::Random, 3, "random_3"},
                                           MountCase{SimMounting::Random, 21, "random_21"}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(Angle, TrialMayStartAtThirtyDegreesOfFlexion) {
    const Calibration cal = calibration_for(SimMounting::Random, 3);
    SimConfig c = sim_config(SimMotion::Walking, 15.0, SimMounting::Random, 3, 5);
    c.start_flexion_deg = 30.0;
    const TrialRun r = run_trial(c, cal);
    ASSERT_NEAR(r.trial.truth.knee_flexion_rad.front() * kDegPerRad, 30.0, 1e-6);
    // From the first samples on, not only after the filter has converged.
    EXPECT_NEAR(r.angles[0].fused_rad * kDegPerRad, 30.0, 2.0);
    EXPECT_LT(rmse_deg(r, 0.0, 2.0), 1.0);
    EXPECT_LT(rmse_deg(r, 0.0), 1.0);
}

TEST(Angle, SixMinuteHoldAtFiftyFiveDegreesDoesNotDrift) {
    const Calibration cal = calibration_for(SimMounting::Upright, 1);
    SimConfig c = sim_config(SimMotion::StaticHold, 366.0, SimMounting::Upright, 1, 9);
    c.hold_flexion_deg = 55.0;
    const TrialRun r = run_trial(c, cal);
    double worst = 0;
    for (std::size_t k = 0; k < r.angles.size(); ++k) {
        if (r.seg.time_s(k) > 6.0) worst = std::max(worst, std::abs(error_deg(r, k)));
    }
    EXPECT_LT(worst, 1.0);
    // The gyroscope alone drifts: the fusion is doing work here.
    const double gyr_end = r.angles.back().gyr_rad * kDegPerRad;
    EXPECT_GT(std::abs(gyr_end - 55.0), 1.0) << "the simulated gyroscope bias should make the gyro angle drift";
}

TEST(Angle, TwoPercentPacketLossCostsAtMostTwoTenthsOfADegree) {
    const Calibration cal = calibration_for(SimMounting::Random, 3);
    SimConfig c = sim_config(SimMotion::Walking, 30.0, SimMounting::Random, 3, 31);
    const TrialRun clean = run_trial(c, cal);
    c.packet_loss = 0.02;
    const TrialRun lossy = run_trial(c, cal);
    std::size_t flagged = 0;
    for (auto f : lossy.seg.flags) flagged += (f & kFlagLostPacket) ? 1 : 0;
    EXPECT_GT(flagged, lossy.seg.size() / 100);  // both sensors lose ~2 %: ~4 % of samples flagged
    EXPECT_LT(rmse_deg(lossy, 3.0), rmse_deg(clean, 3.0) + 0.2);
    double worst_clean = 0, worst_lossy = 0;
    for (std::size_t k = 0; k < clean.angles.size(); ++k) worst_clean = std::max(worst_clean, std::abs(error_deg(clean, k)));
    for (std::size_t k = 0; k < lossy.angles.size(); ++k) worst_lossy = std::max(worst_lossy, std::abs(error_deg(lossy, k)));
    EXPECT_LT(worst_lossy, worst_clean + 0.2 + 0.5) << "max error with loss";
}

TEST(Angle, FusionBehavesTheSameAtAnyRate) {
    // Configured by a time constant, the filter tracks the same truth at 60 and 120 Hz.
    for (double rate : {60.0, 120.0}) {
        SimConfig cc = sim_config(SimMotion::Calibration, 20.0, SimMounting::Upright, 1, 3);
        cc.rate_hz = rate;
        const Calibration cal = calibrate(aligned(simulate(cc)));
        SimConfig c = sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 1, 4);
        c.rate_hz = rate;
        const TrialRun r = run_trial(c, cal);
        EXPECT_LT(rmse_deg(r, 3.0), 1.0) << rate << " Hz";
    }
}

TEST(Angle, LiveUpdateEqualsBatchAndStateRestores) {
    const Calibration cal = calibration_for(SimMounting::Upright, 1);
    const TrialRun r = run_trial(sim_config(SimMotion::Walking, 8.0, SimMounting::Upright, 1, 2), cal);
    KneeAngleEstimator est(cal, r.seg.rate_hz);
    KneeAngleState saved;
    for (std::size_t k = 0; k < r.seg.size(); ++k) {
        if (k == 300) saved = est.state();
        const auto a = est.update(r.seg.thigh_acc_m_s2[k], r.seg.thigh_gyr_rad_s[k], r.seg.shank_acc_m_s2[k],
                                  r.seg.shank_gyr_rad_s[k], r.seg.flags[k]);
        ASSERT_EQ(a.fused_rad, r.angles[k].fused_rad) << k;
    }
    est.set_state(saved);
    const auto a = est.update(r.seg.thigh_acc_m_s2[300], r.seg.thigh_gyr_rad_s[300], r.seg.shank_acc_m_s2[300],
                              r.seg.shank_gyr_rad_s[300], r.seg.flags[300]);
    EXPECT_EQ(a.fused_rad, r.angles[300].fused_rad);
}

TEST(Angle, AccelerometerAngleUndefinedWhenAxisIsVerticalIsFlagged) {
    // A shifted acceleration along the joint axis (lying on the side) leaves no angle in the
    // joint plane: the gyroscope must carry the estimate, and the sample says so.
    Calibration cal;
    cal.j_thigh = Eigen::Vector3d::UnitZ();
    cal.j_shank = Eigen::Vector3d::UnitZ();
    KneeAngleEstimator est(cal, 100.0);
    const Eigen::Vector3d up(0, 0, kNominalGravity_m_s2), level(kNominalGravity_m_s2, 0, 0), still = Eigen::Vector3d::Zero();
    const auto first = est.update(level, still, level, still);
    EXPECT_FALSE(first.flags & kFlagAccUndefined);
    const auto side = est.update(up, Eigen::Vector3d(0, 0, 0.5), up, still);
    EXPECT_TRUE(side.flags & kFlagAccUndefined);
    EXPECT_TRUE(std::isnan(side.acc_rad));
    EXPECT_NEAR(side.fused_rad, 0.5 * 0.5 * 0.01, 1e-9);  // trapezoid of 0 -> 0.5 rad/s over 10 ms
}

TEST(Angle, BadParametersAreErrors) {
    Calibration cal;
    EXPECT_THROW(KneeAngleEstimator(cal, 0.0), Error);
    KneeAngleParams p;
    p.fusion_time_constant_s = -1;
    EXPECT_THROW(KneeAngleEstimator(cal, 100.0, p), Error);
}

}  // namespace

namespace {

TEST(Angle, SwappedThighAndShankFilesAreRefusedAndWithForceStillGiveTheKneeAngle) {
    // Issue 12: thigh and shank exchanged were called good, then gait ran on the thigh's rate.
    // The calibration now says so (the zero pose's geometry); with force the method, symmetric in
    // the two segments with the sign fixed by "flexion positive", still yields the knee angle.
    auto swap = [](SimResult s) {
        std::swap(s.thigh, s.shank);
        return s;
    };
    const auto cal_sim = swap(simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 5, 5)));
    try {
        (void)calibrate(aligned(cal_sim));
        FAIL() << "swapped sensors accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("thigh and shank appear swapped"), std::string::npos) << e.what();
    }
    CalibrationOptions force;
    force.force = true;
    const Calibration cal = calibrate(aligned(cal_sim), force);
    EXPECT_EQ(cal.quality.verdict, CalibrationVerdict::Poor);
    TrialRun r{swap(simulate(sim_config(SimMotion::Walking, 20.0, SimMounting::Random, 5, 6))), {}, {}};
    r.seg = aligned(r.trial);
    r.angles = estimate_angles(r.seg, cal);
    EXPECT_LT(rmse_deg(r, 3.0), 1.0);
}

}  // namespace

// wrap_pi returns an angle already in (-pi, pi] unchanged (its fast path) and agrees with the
// exact remainder beyond; the one-atan2 angle difference agrees with the difference of two.
TEST(WrapPi, InRangeUnchangedAndExactBeyond) {
    const double pi = std::numbers::pi;
    for (double a : {0.0, 1e-300, -1e-300, 3.0, -3.0, pi, std::nextafter(-pi, 0.0)}) EXPECT_EQ(wrap_pi(a), a);
    EXPECT_EQ(wrap_pi(-pi), pi);
    for (double a : {pi + 1e-9, -pi - 1e-9, 7.0, -7.0, 100.0, 2 * pi, -2 * pi}) {
        double r = std::remainder(a, 2.0 * pi);
        if (r <= -pi) r += 2.0 * pi;
        EXPECT_EQ(wrap_pi(a), r) << a;
        EXPECT_GT(wrap_pi(a), -pi);
        EXPECT_LE(wrap_pi(a), pi);
    }
}

TEST(AngleDifference, OneAtan2IsTheWrappedDifferenceOfTwo) {
    const double pi = std::numbers::pi;
    for (int i = 0; i < 200; ++i) {
        const double a1 = -3.1 + 0.031 * i, a2 = 3.05 - 0.047 * i, r1 = 0.5 + 0.01 * i, r2 = 9.0 - 0.04 * i;
        const double d = detail::angle_difference_rad(r1 * std::cos(a1), r1 * std::sin(a1), r2 * std::cos(a2),
                                                      r2 * std::sin(a2));
        EXPECT_NEAR(d, wrap_pi(a2 - a1), 1e-12) << i;
        EXPECT_GT(d, -pi);
        EXPECT_LE(d, pi);
    }
}
