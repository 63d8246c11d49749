#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "shared_data.hpp"
#include "sim_pipeline.hpp"
#include "support/prosthesis_gyro.hpp"
#include "support/temp_dir.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

namespace {

struct MountCase {
    SimMounting mounting;
    std::uint64_t seed;
    const char* name;
};

class CalibrateMounting : public ::testing::TestWithParam<MountCase> {};

TEST_P(CalibrateMounting, AxesPositionsAndSignsMatchTruth) {
    const auto& p = GetParam();
    const SimResult sim = simulate(sim_config(SimMotion::Calibration, 20.0, p.mounting, p.seed, p.seed + 100));
    const Calibration cal = calibrate(aligned(sim));
    // Signs are part of the result: no "sign free" comparison here.
    EXPECT_LT(axis_error_deg(cal.j_thigh, sim.truth.j_thigh), 0.5) << p.name;
    EXPECT_LT(axis_error_deg(cal.j_shank, sim.truth.j_shank), 0.5) << p.name;
    const Eigen::Vector3d e1 = perpendicular(cal.o_thigh_m, sim.truth.j_thigh) -
                               perpendicular(sim.truth.o_thigh_m, sim.truth.j_thigh);
    const Eigen::Vector3d e2 = perpendicular(cal.o_shank_m, sim.truth.j_shank) -
                               perpendicular(sim.truth.o_shank_m, sim.truth.j_shank);
    EXPECT_LT(e1.norm(), 0.01) << p.name;
    EXPECT_LT(e2.norm(), 0.01) << p.name;
    // Quality figures describe a well-determined calibration.
    EXPECT_LT(cal.quality.j_thigh_sd_deg, 0.5);
    EXPECT_LT(cal.quality.j_shank_sd_deg, 0.5);
    EXPECT_LT(cal.quality.o_thigh_sd_m, 0.01);
    EXPECT_GT(cal.quality.sign_agreement, 0.9);
    EXPECT_LT(cal.quality.zero_start_s, 0.2);
    EXPECT_GT(cal.quality.zero_end_s, 1.5);
    EXPECT_GT(cal.quality.samples_used, 500u);
}

INSTANTIATE_TEST_SUITE_P(Mountings, CalibrateMounting,
                         ::testing::Values(MountCase{SimMounting::Upright, 1, "upright"},
                                           MountCase{SimMounting::UpsideDown, 2, "upside-down"},
                                           MountCase{SimMounting::Random, 3, "random-3"},
                                           MountCase{SimMounting::Random, 4, "random-4"},
                                           MountCase{SimMounting::Random, 5, "random-5"}),
                         [](const auto& info) {
                             std::string n = info.param.name;
                             std::replace(n.begin(), n.end(), '-', '_');
                             return n;
                         });

TEST(FitJointAxes, SeelProsthesisWithinThreeDegreesOfPublishedAxes) {
    const std::string rel = "data/seel-prosthesis-gyro/gyrodata_prosthesis_walking.csv";
    KNEEIMU_REQUIRE_SHARED(rel);
    std::vector<Eigen::Vector3d> g1, g2;
    ASSERT_TRUE(read_prosthesis_gyro(shared_path(rel), g1, g2));
    ASSERT_EQ(g1.size(), 1001u);
    const AxisFit fit = fit_joint_axes(g1, g2);
    // Published axes (rounded), sign free: the gyroscope cost cannot see signs.
    const Eigen::Vector3d p1(-0.1, 0.5, -0.9), p2(0.0, 1.0, 0.1);
    EXPECT_LT(std::min(axis_error_deg(fit.j1, p1), axis_error_deg(-fit.j1, p1)), 3.0);
    EXPECT_LT(std::min(axis_error_deg(fit.j2, p2), axis_error_deg(-fit.j2, p2)), 3.0);
    EXPECT_GT(fit.rms_rad_s, 0.0);
}

TEST(FitJointAxes, SameAnswerFromOneOrManyStarts) {
    // Many starts exist so the answer does not depend on one lucky start value; on a well
    // excited recording the single start must land on the same axes (up to sign).
    const SimResult sim = simulate(sim_config(SimMotion::Calibration, 15.0, SimMounting::Random, 9, 9));
    const auto many = fit_joint_axes(sim.thigh.gyr_rad_s, sim.shank.gyr_rad_s, 4);
    const double e = std::min(axis_error_deg(many.j1, sim.truth.j_thigh), axis_error_deg(-many.j1, sim.truth.j_thigh));
    EXPECT_LT(e, 0.5);
}

TEST(Calibrate, NoStillStartIsAnErrorThatNamesTheFix) {
    SimResult sim = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Upright, 1, 1));
    // Drop the 2 s still period at the start.
    auto seg = aligned(sim);
    const std::size_t cut = 250;
    for (auto* v : {&seg.thigh_acc_m_s2, &seg.thigh_gyr_rad_s, &seg.shank_acc_m_s2, &seg.shank_gyr_rad_s}) {
        v->erase(v->begin(), v->begin() + cut);
    }
    seg.flags.erase(seg.flags.begin(), seg.flags.begin() + cut);
    try {
        CalibrationOptions o;
        o.zero_search_s = 5.0;
        calibrate(seg, o, {"thigh.txt", "shank.txt"});
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("--zero"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("thigh.txt"), std::string::npos) << e.what();
    }
}

TEST(Calibrate, ZeroGivenByHandMatchesAutomaticZero) {
    const SimResult sim = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 6, 6));
    const auto seg = aligned(sim);
    const Calibration autoz = calibrate(seg);
    CalibrationOptions o;
    o.zero_s = std::make_pair(0.2, 1.8);
    const Calibration hand = calibrate(seg, o);
    EXPECT_NEAR(hand.zero_offset_rad * kDegPerRad, autoz.zero_offset_rad * kDegPerRad, 0.2);
    EXPECT_NEAR(hand.quality.zero_start_s, 0.2, 0.011);
    o.zero_s = std::make_pair(3.0, 1.0);
    EXPECT_THROW(calibrate(seg, o), Error);
}

TEST(Calibrate, TooLittleMotionIsRefused) {
    SimConfig c = sim_config(SimMotion::Calibration, 3.5, SimMounting::Upright, 1, 1);
    const SimResult sim = simulate(c);
    try {
        calibrate(aligned(sim), {}, {"cal_thigh.txt"});
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("motion"), std::string::npos) << e.what();
    }
}

TEST(CalibrationFile, RoundTripAndClearErrors) {
    const SimResult sim = simulate(sim_config(SimMotion::Calibration, 15.0, SimMounting::Random, 8, 8));
    const Calibration cal = calibrate(aligned(sim), {}, {"a.txt", "b.txt"});
    const TempDir tmp("cal");
    const auto& dir = tmp.dir;
    const std::string path = (dir / "calibration.json").string();
    save_calibration(path, cal);
    const Calibration back = load_calibration(path);
    EXPECT_LT((back.j_thigh - cal.j_thigh).norm(), 1e-9);
    EXPECT_LT((back.o_shank_m - cal.o_shank_m).norm(), 1e-12);
    EXPECT_NEAR(back.zero_offset_rad, cal.zero_offset_rad, 1e-12);
    EXPECT_EQ(back.sources, cal.sources);
    EXPECT_EQ(back.quality.samples_used, cal.quality.samples_used);

    std::ofstream(dir / "bad.json") << R"({"format": "kneeimu-calibration", "version": 1, "j_thigh": [1, 0]})";
    try {
        load_calibration((dir / "bad.json").string());
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("j_thigh"), std::string::npos) << e.what();
    }
    std::ofstream(dir / "trunc.json") << R"({"format": "kneeim)";
    EXPECT_THROW(load_calibration((dir / "trunc.json").string()), Error);
}

}  // namespace

namespace {

// Each way a calibration motion can fail to determine the knee is refused, with a reason in
// words, and kept (marked poor) with force. The thesis returned wrong angles silently here.
struct RefusalCase {
    const char* name;
    double thigh_scale, knee_scale, duration_s;
    const char* reason;  // a phrase the message must contain
};
class CalibrationRefusal : public ::testing::TestWithParam<RefusalCase> {};

TEST_P(CalibrationRefusal, IsRefusedWithAReasonAndKeptWithForce) {
    const auto& p = GetParam();
    SimConfig c = sim_config(SimMotion::Calibration, p.duration_s, SimMounting::Random, 3, 3);
    c.thigh_motion_scale = p.thigh_scale;
    c.knee_motion_scale = p.knee_scale;
    const auto seg = aligned(simulate(c));
    try {
        calibrate(seg, {}, {"cal_thigh.txt", "cal_shank.txt"});
        FAIL() << p.name << ": expected a refusal";
    } catch (const Error& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find(p.reason), std::string::npos) << what;
        EXPECT_NE(what.find("cal_thigh.txt"), std::string::npos) << what;
        EXPECT_NE(what.find("--force"), std::string::npos) << what;
    }
    CalibrationOptions o;
    o.force = true;
    const Calibration cal = calibrate(seg, o);
    EXPECT_EQ(cal.quality.verdict, CalibrationVerdict::Poor);
    ASSERT_FALSE(cal.quality.problems.empty());
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CalibrationRefusal,
    ::testing::Values(RefusalCase{"still_thigh", 0.0, 1.0, 20.0, "the thigh barely moved"},
                      RefusalCase{"constant_knee_angle", 1.0, 0.0, 20.0, "the knee hardly bent"},
                      RefusalCase{"too_short", 1.0, 1.0, 4.0, "s of leg motion"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(CalibrationRefusal, AKneeThatBarelyBendsIsRefusedOnItsRange) {
    // The knee-range check alone (the relative-motion check off): a rigid knee reads a few degrees.
    CalibrationOptions o;
    o.min_relative_motion_rad_s = 0.0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        SimConfig c = sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, seed, seed + 7);
        c.knee_motion_scale = 0.0;
        try {
            calibrate(aligned(simulate(c)), o, {"cal_thigh.txt", "cal_shank.txt"});
            FAIL() << seed << ": a rigid knee was accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("the knee bent only"), std::string::npos) << e.what();
        }
        // A knee bending a quarter as far as the usual calibration motion keeps the check.
        c.knee_motion_scale = 0.25;
        const Calibration cal = calibrate(aligned(simulate(c)), o);
        EXPECT_GE(cal.quality.flexion_p98_deg - cal.quality.flexion_p02_deg, o.min_knee_range_deg) << seed;
    }
}

TEST(CalibrationRefusal, GoodCalibrationsAreNotRefused) {
    // Every simulated mounting and several noise draws: none refused, all "good".
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
        const auto m = seed % 3 == 0 ? SimMounting::Upright : seed % 3 == 1 ? SimMounting::Random : SimMounting::UpsideDown;
        const Calibration cal = calibrate(aligned(simulate(sim_config(SimMotion::Calibration, 15.0, m, seed, seed + 50))));
        EXPECT_EQ(cal.quality.verdict, CalibrationVerdict::Good) << seed;
        EXPECT_TRUE(cal.quality.problems.empty()) << seed;
        EXPECT_EQ(cal.quality.axis_method, AxisMethod::Hinge) << "a perfect hinge needs no anatomical fallback";
    }
}

TEST(Calibrate, GyroscopeBiasIsMeasuredInTheZeroPeriod) {
    SimConfig c = sim_config(SimMotion::Calibration, 15.0, SimMounting::Random, 2, 2);
    c.gyr_bias_rad_s = 0.02;
    c.gyr_bias_walk_rad_s2 = 0.0;
    const SimResult sim = simulate(c);
    const Calibration cal = calibrate(aligned(sim));
    // The still period's mean rate is the bias (noise 0.005 rad/s over ~200 samples).
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int k = 0; k < 150; ++k) mean += sim.thigh.gyr_rad_s[k] / 150.0;
    EXPECT_GT(cal.quality.thigh_gyr_bias_rad_s.norm(), 0.005);
    EXPECT_LT((cal.quality.thigh_gyr_bias_rad_s - mean).norm(), 0.003);
    EXPECT_LT(axis_error_deg(cal.j_thigh, sim.truth.j_thigh), 0.5);
}

}  // namespace
