// Per-recording choice among the axis methods (issue 13.1): the criteria need no reference.
#include <gtest/gtest.h>

#include <algorithm>

#include "kneeimu/angle.hpp"
#include "kneeimu/axis_select.hpp"
#include "kneeimu/error.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

namespace {

// Offset-removed RMSE of the fused angle against the truth after the 2 s still start and 1 s [deg].
double offset_removed_rmse_deg(const std::vector<KneeAngleSample>& a, const AlignedSegment& seg, const SimResult& sim) {
    std::vector<double> e;
    for (std::size_t k = 0; k < a.size(); ++k) {
        if (seg.time_s(k) < 3.0) continue;
        const auto idx = static_cast<std::size_t>(std::llround(seg.time_s(k) * seg.rate_hz));
        e.push_back(wrap_pi(a[k].fused_rad - sim.truth.knee_flexion_rad.at(idx)) * kDegPerRad);
    }
    return offset_removed_rms(e);
}

}  // namespace

// A realistic walk calibrated from itself: the split-half choice is a good candidate with the
// lowest split-half score, and the knee angle it gives follows the truth (bench_accuracy --methods:
// 1.31 deg median offset-removed, worst 1.87). Split-half agreement measures precision, not bias:
// in one of the three cases it picks axes 13 deg off the truth (consistent between the halves),
// which still give a good angle in gait; so the axes themselves are not asserted.
TEST(AxisSelect, SplitHalfKeepsTheGoodCandidateThatAgreesWithItself) {
    for (std::uint64_t seed : {1, 2, 3}) {
        const SimResult ts = simulate(realistic_sim_config(SimMotion::Walking, 20.0, SimMounting::Random, seed, 30 + seed));
        const AlignedSegment seg = aligned(ts);
        CalibrationOptions o;
        o.force = true;
        const AxisSelection sel = calibrate_selecting_axes(seg, o, AxisSelectCriterion::SplitHalf);
        ASSERT_EQ(sel.candidates.size(), 4u);
        double best_ok = INFINITY;
        for (const auto& c : sel.candidates) {
            if (c.ok) best_ok = std::min(best_ok, c.score);
        }
        ASSERT_TRUE(std::isfinite(best_ok)) << "seed " << seed;
        EXPECT_EQ(sel.calibration.quality.split_axis_deg, best_ok) << "seed " << seed;
        EXPECT_EQ(sel.calibration.quality.verdict, CalibrationVerdict::Good);
        EXPECT_LT(offset_removed_rmse_deg(estimate_angles(seg, sel.calibration), seg, ts), 2.5) << "seed " << seed;
    }
}

// The consensus criterion on a rigid hinge without soft tissue: every method finds the axes, and
// the choice is within a degree of the truth.
TEST(AxisSelect, ConsensusOnARigidHinge) {
    const SimResult cs = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 4, 14));
    CalibrationOptions o;
    o.force = true;
    const AxisSelection sel = calibrate_selecting_axes(aligned(cs), o, AxisSelectCriterion::Consensus,
                                                       {AxisMethod::Hinge, AxisMethod::Olsson, AxisMethod::Level});
    EXPECT_LT(sign_free_axis_error_deg(sel.calibration, cs), 1.0);
    for (const auto& c : sel.candidates) EXPECT_TRUE(std::isfinite(c.score)) << to_string(c.method);
}

// Nothing to choose from, or no motion at all: an error, not a made-up calibration.
TEST(AxisSelect, RefusesWhatCalibrateRefuses) {
    const SimResult cs = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 5, 15));
    AlignedSegment still = aligned(cs);
    for (auto* v : {&still.thigh_gyr_rad_s, &still.shank_gyr_rad_s}) std::fill(v->begin(), v->end(), Eigen::Vector3d::Zero());
    EXPECT_THROW(calibrate_selecting_axes(still, {}, AxisSelectCriterion::SplitHalf), Error);
    EXPECT_THROW(calibrate_selecting_axes(aligned(cs), {}, AxisSelectCriterion::SplitHalf, {}), Error);
}
