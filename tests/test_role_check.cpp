// Thigh and shank exchanged at angle time without device ids (RoleCheck): refused on simulated
// trials of several motions, mountings and legs, and on both pairs of the real walk; never on the
// files as calibrated.
#include <gtest/gtest.h>

#include <string>

#include "kneeimu/error.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/role_check.hpp"
#include "shared_data.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;

namespace {

// Runs a trial's angles to the end; the error's text, or "" when none.
std::string trial_error(const AlignedSegment& seg, const Calibration& cal, bool check_roles = true) {
    TrialAngles run(chunks_of({seg}), cal, seg.rate_hz, KneeAngleParams{}, check_roles);
    try {
        while (run.next({})) {
        }
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

// RoleCheck alone over a trial: the error's text, or "" when none.
std::string role_error(const AlignedSegment& seg, const Calibration& cal) {
    RoleCheck check(cal, seg.rate_hz);
    check.add(seg, false);
    try {
        check.check("t.txt");
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

struct Case {
    SimMotion motion;
    SimMounting mounting;
    SimSide side;
    bool realistic;
    double rate_hz;
};

class SimulatedRoles : public ::testing::TestWithParam<Case> {};

TEST_P(SimulatedRoles, ExchangedFilesAreRefusedAndCalibratedOnesKept) {
    const Case& p = GetParam();
    for (std::uint64_t seed = 1; seed <= 2; ++seed) {
        auto config = [&](SimMotion m, double s) {
            SimConfig c = p.realistic ? test::realistic_sim_config(m, s, p.mounting, seed, seed + 20, p.side)
                                      : test::sim_config(m, s, p.mounting, seed, seed + 20);
            c.side = p.side;
            c.rate_hz = p.rate_hz;
            return c;
        };
        // The mounting seed is the same, so the trial's sensors sit as the calibration's did.
        const Calibration cal = calibrate(test::aligned(simulate(config(SimMotion::Calibration, 20.0))));
        const AlignedSegment trial = test::aligned(simulate(config(p.motion, 30.0)));
        EXPECT_EQ(trial_error(trial, cal), "") << seed;
        EXPECT_EQ(role_error(trial, cal), "") << seed;
        const std::string err = role_error(test::swapped(trial), cal);
        EXPECT_NE(err.find("thigh and shank appear exchanged"), std::string::npos) << seed << ": " << err;
        // The trial is refused: by RoleCheck, or first by the flexion no knee reaches, which names
        // exchanged files among its causes.
        const std::string trial_err = trial_error(test::swapped(trial), cal);
        EXPECT_TRUE(trial_err.find("appear exchanged") != std::string::npos ||
                    trial_err.find("thigh and shank exchanged") != std::string::npos)
            << seed << ": " << trial_err;
        EXPECT_EQ(trial_error(test::swapped(trial), cal, false).find("appear exchanged"), std::string::npos);
    }
}

INSTANTIATE_TEST_SUITE_P(
    Grid, SimulatedRoles,
    ::testing::Values(Case{SimMotion::Walking, SimMounting::Upright, SimSide::Left, false, 100.0},
                      Case{SimMotion::Walking, SimMounting::UpsideDown, SimSide::Right, true, 60.0},
                      Case{SimMotion::Walking, SimMounting::Random, SimSide::Left, true, 200.0},
                      Case{SimMotion::Stairs, SimMounting::Random, SimSide::Right, true, 100.0},
                      Case{SimMotion::SitToStand, SimMounting::Upright, SimSide::Left, true, 100.0}));

TEST(RoleCheck, AStillTrialIsNotJudged) {
    // No fast motion: no evidence either way, so no refusal.
    const Calibration cal =
        calibrate(test::aligned(simulate(test::sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 4, 5))));
    const AlignedSegment still =
        test::aligned(simulate(test::sim_config(SimMotion::StaticHold, 30.0, SimMounting::Random, 4, 6)));
    RoleCheck check(cal, still.rate_hz);
    check.add(test::swapped(still), false);
    EXPECT_NO_THROW(check.check("t.txt"));
    EXPECT_EQ(trial_error(test::swapped(still), cal), "");
}

TEST(RoleCheck, DeviceIdsConfirmOnlyWhenAllFourAgree) {
    Calibration c;
    c.thigh_sensor.device_id = "T";
    c.shank_sensor.device_id = "S";
    EXPECT_TRUE(roles_confirmed_by_device_ids(c, {"a", "T", 100}, {"b", "S", 100}));
    EXPECT_FALSE(roles_confirmed_by_device_ids(c, {"a", "", 100}, {"b", "S", 100}));
    EXPECT_FALSE(roles_confirmed_by_device_ids(c, {"a", "S", 100}, {"b", "T", 100}));
    c.thigh_sensor.device_id.clear();
    EXPECT_FALSE(roles_confirmed_by_device_ids(c, {"a", "T", 100}, {"b", "S", 100}));
}

TEST(RealWalk, ExchangedFilesAreRefused) {
    // Both pairs of ../shared's walk, calibrated from the walk: as given kept, exchanged refused
    // (before RoleCheck: -22..25 deg instead of -2..66, exit 0).
    const std::string dir = "data/neura-walk-left/S02-Trial-Walk-1-000_";
    KNEEIMU_REQUIRE_SHARED(dir + "00B40C45.txt");
    const auto thigh = read_imu(test::shared_path(dir + "00B40C45.txt"));
    for (const char* shank_id : {"00B40C44", "00B40BA5"}) {
        const auto seg = align(thigh, read_imu(test::shared_path(dir + shank_id + ".txt"))).front();
        const Calibration cal = calibrate(seg);
        EXPECT_EQ(trial_error(seg, cal), "") << shank_id;
        const std::string err = role_error(test::swapped(seg), cal);
        EXPECT_NE(err.find("thigh and shank appear exchanged"), std::string::npos) << shank_id << ": " << err;
        EXPECT_NE(trial_error(test::swapped(seg), cal), "") << shank_id;
        RoleCheck given(cal, seg.rate_hz), exchanged(cal, seg.rate_hz);
        given.add(seg, false);
        exchanged.add(test::swapped(seg), false);
        EXPECT_LT(given.medians()[0], given.medians()[1]) << shank_id;
        EXPECT_GT(exchanged.medians()[0], exchanged.medians()[1]) << shank_id;
    }
}

}  // namespace
