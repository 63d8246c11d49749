// Thigh and shank paired at different instants (TimingCheck): files without counters whose
// recordings did not start together used to give a knee angle of the wrong shape without a word.
// Refused on simulated trials and on the real walk when one file starts later; never on files as
// recorded; the offset named is the one made.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/timing_check.hpp"
#include "shared_data.hpp"
#include "sim_pipeline.hpp"
#include "support/command.hpp"
#include "support/temp_dir.hpp"

using namespace kneeimu;

namespace {

using test::offset;

TimingCheck::Result judged(const AlignedSegment& seg, const Calibration& cal) {
    TimingCheck check(cal, seg.rate_hz);
    check.add(seg, false);
    const auto r = check.judge();
    EXPECT_TRUE(r.has_value()) << "not judged";
    return r.value_or(TimingCheck::Result{NAN, NAN, NAN, 0.0});
}

bool refused(const TimingCheck::Result& r) { return TimingCheck(Calibration{}, 100.0).refuses(r); }

// The whole trial through TrialAngles: the error's text, or "" when none.
std::string trial_error(const AlignedSegment& seg, const Calibration& cal, bool check_timing = true) {
    TrialAngles run(chunks_of({seg}), cal, seg.rate_hz, KneeAngleParams{}, false, check_timing);
    try {
        while (run.next({})) {
        }
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(TimingCheck, SimulatedTrialsAsRecordedPassAndOffsetOnesAreRefusedWithTheirOffset) {
    for (const SimMounting m : {SimMounting::Upright, SimMounting::Random}) {
        for (const bool realistic : {false, true}) {
            auto config = [&](SimMotion motion, double s) {
                return realistic ? test::realistic_sim_config(motion, s, m, 3, 7) : test::sim_config(motion, s, m, 3, 7);
            };
            const Calibration cal = calibrate(test::aligned(simulate(config(SimMotion::Calibration, 20.0))));
            const AlignedSegment walk = test::aligned(simulate(config(SimMotion::Walking, 30.0)));
            const std::string what = fmt::format("mounting {} realistic {}", static_cast<int>(m), realistic);
            EXPECT_FALSE(refused(judged(walk, cal))) << what;
            EXPECT_EQ(trial_error(walk, cal), "") << what;
            for (const long shift : {20L, -50L}) {  // 0.2 s, -0.5 s at 100 Hz
                const auto r = judged(offset(walk, shift), cal);
                EXPECT_TRUE(refused(r)) << what << " shift " << shift << ": ratio " << r.ratio();
                // A walk repeats every stride: a stride off is as good a fit (the plain simulator's
                // are exactly periodic), so only the found offset modulo the stride is checked.
                const double stride_s = 1.1, miss = std::remainder(r.best_lag_s + shift / 100.0, stride_s);
                EXPECT_LT(std::abs(miss), 0.03) << what << " shift " << shift << ": found " << r.best_lag_s;
            }
        }
    }
}

// A slow trial whose joint-centre accelerations agree to within noise as paired is not refused,
// whatever a shift gives: this realistic sit-to-stand (kneeimu simulate --motion sit-to-stand
// --realistic --mounting upside-down --mounting-seed 1 --noise-seed 71 --side right, calibrated
// from --motion calibration --noise-seed 51) fits 2.1x better 2.4 s off at 0.18 m/s^2 as paired,
// and was refused before the residual floor; its angle is 0.3 deg RMS from the truth.
TEST(TimingCheck, ASlowTrialThatFitsAsPairedIsNotRefused) {
    auto config = [](SimMotion m, std::uint64_t noise_seed) {
        SimConfig c = test::realistic_sim_config(m, 30.0, SimMounting::UpsideDown, 1, noise_seed, SimSide::Right);
        return c;
    };
    const Calibration cal = calibrate(test::aligned(simulate(config(SimMotion::Calibration, 51))));
    const AlignedSegment trial = test::aligned(simulate(config(SimMotion::SitToStand, 71)));
    const auto r = judged(trial, cal);
    EXPECT_GE(r.ratio(), kTimingCheckLimits.max_ratio) << "no longer the case a shift fits better";
    EXPECT_LT(r.as_paired_m_s2, kTimingCheckLimits.min_residual_m_s2);
    EXPECT_FALSE(refused(r)) << "ratio " << r.ratio();
    EXPECT_EQ(trial_error(trial, cal), "");
}

TEST(TimingCheck, TheErrorSaysWhichFileStartsFirstAndForceKeepsThePairing) {
    const Calibration cal =
        calibrate(test::aligned(simulate(test::realistic_sim_config(SimMotion::Calibration, 20.0, SimMounting::Upright, 5, 9))));
    const AlignedSegment walk =
        test::aligned(simulate(test::realistic_sim_config(SimMotion::Walking, 30.0, SimMounting::Upright, 5, 9)));
    const std::string shank_late = trial_error(offset(walk, 50), cal);
    EXPECT_NE(shank_late.find("thigh and shank appear paired at different instants"), std::string::npos) << shank_late;
    EXPECT_NE(shank_late.find("with the thigh's recording starting 0.50 s before the shank's"), std::string::npos) << shank_late;
    const std::string thigh_late = trial_error(offset(walk, -30), cal);
    EXPECT_NE(thigh_late.find("with the shank's recording starting 0.30 s before the thigh's"), std::string::npos) << thigh_late;
    EXPECT_EQ(trial_error(offset(walk, 50), cal, false), "") << "--force keeps them as paired";
}

TEST(TimingCheck, RealWalkAsRecordedPassesAndOffsetByHalfASecondIsRefused) {
    const std::string dir = "data/neura-walk-left/";
    KNEEIMU_REQUIRE_SHARED(dir + "S02-Trial-Walk-1-000_00B40C45.txt");
    const auto f = [&](const char* id) { return test::shared_path(dir + "S02-Trial-Walk-1-000_" + id + ".txt"); };
    for (const char* shank : {"00B40C44", "00B40BA5"}) {
        const AlignedSegment walk = align(read_imu(f("00B40C45")), read_imu(f(shank))).front();
        const Calibration cal = calibrate(walk);
        // Measured: 1.00 / 1.05 as recorded (PacketCounter-synchronised sensors); 2.94 / 3.58 offset.
        EXPECT_LT(judged(walk, cal).ratio(), 1.2) << shank;
        EXPECT_EQ(trial_error(walk, cal), "") << shank;
        const auto r = judged(offset(walk, 50), cal);
        EXPECT_TRUE(refused(r)) << shank << ": ratio " << r.ratio();
        EXPECT_NEAR(r.best_lag_s, -0.5, 0.05) << shank;
    }
}

// End to end: generic CSVs without time columns (paired from their first rows), the shank's
// missing its first second. `angle` had written angles 30+ deg off with exit 0.
class TimingCheckCli : public test::TempDirTest {};

TEST_F(TimingCheckCli, AngleRefusesFilesThatStartedApartAndWritesNothing) {
    const SimResult cal = simulate(test::realistic_sim_config(SimMotion::Calibration, 30.0, SimMounting::Random, 2, 4));
    const SimResult walk = simulate(test::realistic_sim_config(SimMotion::Walking, 40.0, SimMounting::Random, 2, 4));
    auto csv = [&](const std::string& name, const ImuRecording& rec, std::size_t from) {
        std::string s = "ax,ay,az,gx,gy,gz\n";
        for (std::size_t i = from; i < rec.size(); ++i) {
            const auto& a = rec.acc_m_s2[i];
            const auto& g = rec.gyr_rad_s[i];
            s += fmt::format("{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n", a[0], a[1], a[2], g[0], g[1], g[2]);
        }
        std::ofstream(p(name), std::ios::binary) << s;
        return p(name);
    };
    const std::string c = "--columns acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz --rate 100";
    const auto run = [](const std::string& args) { return test::run_cli_split(args, {.stdin_data = {}, .timeout_s = 120.0}); };
    ASSERT_EQ(run(fmt::format("calibrate --thigh {} --shank {} {} -o {}", csv("ct.csv", cal.thigh, 0),
                              csv("cs.csv", cal.shank, 0), c, p("cal.json")))
                  .status,
              0);
    const std::string trial =
        fmt::format("angle --thigh {} --shank {} {} --calibration {} -o {}", csv("wt.csv", walk.thigh, 0),
                    csv("ws.csv", walk.shank, 100), c, p("cal.json"), p("angles.csv"));
    const auto r = run(trial);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(r.err.rfind("kneeimu: error: " + p("wt.csv") + ": thigh and shank appear paired at different instants", 0),
              0u)
        << r.err;
    EXPECT_NE(r.err.find("the thigh's recording starting 1.00 s before the shank's"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(p("angles.csv")));
    EXPECT_EQ(run(trial + " --force").status, 0);
}
