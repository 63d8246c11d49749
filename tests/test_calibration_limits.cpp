// The one table of calibrate's limits (kneeimu/calibration_limits.hpp): calibrate refuses exactly
// where a limit of the table is not kept, and the report's margins are the table's rows.
#include <gtest/gtest.h>

#include <string>

#include "kneeimu/calibration.hpp"
#include "kneeimu/calibration_limits.hpp"
#include "report/html_model.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;
namespace L = kneeimu::calibration_limits;

namespace {

const AlignedSegment& calibration_motion() {
    static const AlignedSegment seg =
        test::aligned(simulate(test::sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 3, 4)));
    return seg;
}

// The problems of a forced calibration of the simulated motion with these options.
std::vector<std::string> problems(const CalibrationOptions& opt) {
    CalibrationOptions o = opt;
    o.force = true;
    return calibrate(calibration_motion(), o).quality.problems;
}

// Options whose threshold of `l` lies a little past (or short of) the figure `value`.
CalibrationOptions threshold_near(const CalibrationLimit& l, double value, bool past) {
    CalibrationOptions o;
    const bool tighter = past == l.upper;  // an upper limit below the figure, a lower one above it
    o.*l.threshold = value * (tighter ? 0.98 : 1.02);
    return o;
}

std::size_t limits_not_kept(const CalibrationQuality& q, const CalibrationOptions& opt) {
    std::size_t n = 0;
    for (const CalibrationLimit* l : L::all) n += l->kept(q, opt) ? 0 : 1;
    return n;
}

TEST(CalibrationLimits, CalibrateRefusesExactlyWhereATableLimitIsNotKept) {
    const CalibrationQuality q = calibrate(calibration_motion()).quality;  // accepted at the defaults
    ASSERT_TRUE(q.problems.empty());
    for (const CalibrationLimit* l : L::all) {
        const double v = l->value(q);
        ASSERT_GT(v, 0.0) << l->name;
        const CalibrationOptions beyond = threshold_near(*l, v, true), within = threshold_near(*l, v, false);
        EXPECT_FALSE(l->kept(q, beyond)) << l->name;
        EXPECT_TRUE(l->kept(q, within)) << l->name;
        // One problem per limit not kept (thigh and shank share one threshold), none else.
        EXPECT_EQ(problems(beyond).size(), limits_not_kept(q, beyond)) << l->name << " at " << v;
        EXPECT_EQ(problems(within).size(), limits_not_kept(q, within)) << l->name << " at " << v;
    }
}

TEST(CalibrationLimits, NotANumberKeepsNoLimit) {
    CalibrationQuality q;
    for (const CalibrationLimit* l : L::all) {
        q.residual_ratio = q.j_thigh_sd_deg = q.o_thigh_sd_m = q.split_axis_deg = q.split_position_m =
            q.thigh_motion_rms_rad_s = q.shank_motion_rms_rad_s = q.relative_motion_rms_rad_s = q.flexion_p98_deg = std::nan("");
        EXPECT_FALSE(l->kept(q, CalibrationOptions{})) << l->name;
    }
}

TEST(CalibrationLimits, ReportMarginsAreTheTableAtTheDefaults) {
    CalibrationQuality q = calibrate(calibration_motion()).quality;
    q.thigh_motion_rms_rad_s = 0.2;  // beyond the default's 0.3 rad/s
    q.split_axis_deg = 9.0;          // near the default's 10 deg
    const auto m = detail::calibration_margins(q);
    ASSERT_EQ(m.size(), L::all.size());
    const CalibrationOptions defaults;
    for (std::size_t i = 0; i < m.size(); ++i) {
        const CalibrationLimit& l = *L::all[i];
        EXPECT_EQ(m[i].name.rfind(std::string(l.name), 0), 0u) << m[i].name;
        EXPECT_EQ(m[i].value, l.value(q)) << l.name;
        EXPECT_EQ(m[i].limit, l.limit(defaults)) << l.name;
        EXPECT_EQ(m[i].upper, l.upper) << l.name;
        EXPECT_EQ(m[i].state == detail::MarginState::Beyond, !l.kept(q, defaults)) << l.name;
    }
    EXPECT_EQ(m[5].name, "thigh motion (RMS) [rad/s]");
    EXPECT_EQ(m[5].state, detail::MarginState::Beyond);
    EXPECT_EQ(m[3].state, detail::MarginState::Near);
    EXPECT_EQ(m[0].name, "gyroscope residual / motion (hinge fit)");  // a ratio: no unit
}

}  // namespace
