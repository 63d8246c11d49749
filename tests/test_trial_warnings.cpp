// A knee beyond straight for more than 2 % of a trial is said beside the numbers: a shank sensor
// turned 15 deg about the knee axis since the calibration read -15 deg standing and every angle
// 15 deg low, with exit 0 and no word. The trial as calibrated gets no warning.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "kneeimu/pipeline.hpp"
#include "kneeimu/trial_checks.hpp"
#include "kneeimu/units.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;

namespace {

std::vector<std::string> trial_warnings(const AlignedSegment& seg, const Calibration& cal) {
    // The pairing check off: a turned sensor also fits a shifted pairing better (TimingCheck).
    TrialAngles run(chunks_of({seg}), cal, seg.rate_hz, KneeAngleParams{}, false, false);
    while (run.next({})) {
    }
    return run.warnings();
}

}  // namespace

TEST(TrialWarnings, ASensorTurnedSinceTheCalibrationIsSaid) {
    auto config = [](SimMotion m, double s) {
        return test::realistic_sim_config(m, s, SimMounting::Random, 6, 12);
    };
    const Calibration cal = calibrate(test::aligned(simulate(config(SimMotion::Calibration, 20.0))));
    const AlignedSegment walk = test::aligned(simulate(config(SimMotion::Walking, 30.0)));
    EXPECT_TRUE(trial_warnings(walk, cal).empty());

    // The shank sensor strapped on again turned 15 deg about the knee axis: its frame rotated.
    AlignedSegment turned = walk;
    // (Turned the other way it reads 15 deg bent instead, which a knee may be: not said.)
    const Eigen::Matrix3d r = Eigen::AngleAxisd(-15.0 * kRadPerDeg, cal.j_shank).toRotationMatrix();
    for (auto* v : {&turned.shank_acc_m_s2, &turned.shank_gyr_rad_s})
        for (auto& x : *v) x = r * x;
    const auto w = trial_warnings(turned, cal);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w.front().find("the knee reads beyond straight for more than 2 % of the trial"), std::string::npos)
        << w.front();
    EXPECT_NE(w.front().find("calibrate again"), std::string::npos) << w.front();
}
