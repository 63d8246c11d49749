// The orientation-based knee angle (issue 13.2): 6D filters, hinge heading, fusion by reliability.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Geometry>

#include "kneeimu/error.hpp"
#include "kneeimu/orientation_angle.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

namespace {

// Offset-removed RMSE of the fused angle against the simulator's truth, from `from_s` on [deg].
double offset_removed_rmse_deg(const std::vector<OrientationAngleSample>& a, const AlignedSegment& seg,
                               const SimResult& sim, double from_s, bool orientation_only = false) {
    std::vector<double> e;
    for (std::size_t k = 0; k < a.size(); ++k) {
        if (seg.time_s(k) < from_s) continue;
        const auto idx = static_cast<std::size_t>(std::llround(seg.time_s(k) * seg.rate_hz));
        const double v = orientation_only ? a[k].orientation_rad : a[k].fused_rad;
        e.push_back(wrap_pi(v - sim.truth.knee_flexion_rad.at(idx)) * kDegPerRad);
    }
    return offset_removed_rms(e);
}

}  // namespace

// A sensor turning about a horizontal axis with gravity-only acceleration: the 6D filter's tilt
// follows the truth from the first sample on.
TEST(Orientation6d, FollowsARotatingSensor) {
    const double rate = 100.0, w = 0.8, dt = 1.0 / rate;
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    std::uint64_t n = 0;
    double worst_deg = 0;
    for (int k = 0; k < 3000; ++k) {
        const Eigen::Vector3d up_true = Eigen::AngleAxisd(-w * k * dt, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ();
        q = orientation_6d_step(q, Eigen::Vector3d(w, 0, 0), kNominalGravity_m_s2 * up_true, dt, dt / 3.0, 4.0, n);
        const Eigen::Vector3d up = q.conjugate() * Eigen::Vector3d::UnitZ();
        worst_deg = std::max(worst_deg, std::acos(std::clamp(up.dot(up_true), -1.0, 1.0)) * kDegPerRad);
    }
    EXPECT_LT(worst_deg, 0.5);
}

// Two filters whose worlds differ by a heading of 0.7 rad: the mismatch of one common axis names
// that offset, and it weighs nothing where the axis is vertical.
TEST(HeadingMismatch, NamesTheHeadingOffsetOfACommonAxis) {
    const Eigen::Quaterniond q1(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
    const Eigen::Quaterniond q2 = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())) * q1;
    const Eigen::Vector3d j(0.2, 0.9, -0.1);
    const Eigen::Vector2d m = heading_mismatch(q1, j.normalized(), q2, j.normalized());
    EXPECT_NEAR(std::atan2(m.y(), m.x()), -0.7, 1e-12);
    const Eigen::Vector3d vertical = q1.conjugate() * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(heading_mismatch(q1, vertical, q2, q2.conjugate() * Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
}

// Without soft tissue and with today's sensor noise the orientation angle alone, its heading
// offset found from the hinge constraint, follows the truth: calibration motion (leg swinging,
// thigh turning too) and walking (measured 0.7-1.8 deg). The filters start with unrelated headings.
TEST(OrientationAngle, FollowsTheTruthWithoutSoftTissue) {
    for (SimMotion motion : {SimMotion::Calibration, SimMotion::Walking}) {
        for (std::uint64_t seed : {1, 2}) {
            const SimResult cs = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, seed, 10 + seed));
            const SimResult ts = simulate(sim_config(motion, 30.0, SimMounting::Random, seed, 20 + seed));
            const Calibration cal = calibrate(aligned(cs));
            const AlignedSegment seg = aligned(ts);
            OrientationAngleParams p;
            p.fusion = OrientationFusion::Orientation;
            const auto a = estimate_orientation_angles(seg, cal, p);
            EXPECT_LT(offset_removed_rmse_deg(a, seg, ts, 5.0, true), 2.5) << static_cast<int>(motion) << " seed " << seed;
        }
    }
}

// The fused angle on the realistic simulator's walk (soft tissue, MTw sensor errors), calibrated
// from a calibration recording: within what the default accelerometer fusion gives there
// (measured 0.5 / 0.7 deg; the default accelerometer fusion about 1.1 deg median in bench_accuracy --methods).
TEST(OrientationAngle, FusedOnRealisticWalk) {
    for (std::uint64_t seed : {1, 2}) {
        const SimResult cs = simulate(realistic_sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, seed, 10 + seed));
        const SimResult ts = simulate(realistic_sim_config(SimMotion::Walking, 20.0, SimMounting::Random, seed, 20 + seed));
        const Calibration cal = calibrate(aligned(cs));
        const AlignedSegment seg = aligned(ts);
        const auto a = estimate_orientation_angles(seg, cal, {});
        EXPECT_LT(offset_removed_rmse_deg(a, seg, ts, 3.0), 1.5) << "seed " << seed;
    }
}

// The live path is the offline path: one estimator fed sample by sample, its state saved and
// restored into a fresh one half-way, gives the batch call's output bit for bit.
TEST(OrientationAngle, LiveEqualsOfflineAcrossAStateHandOver) {
    const SimResult cs = simulate(realistic_sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 3, 13));
    const SimResult ts = simulate(realistic_sim_config(SimMotion::Walking, 10.0, SimMounting::Random, 3, 23));
    const Calibration cal = calibrate(aligned(cs));
    const AlignedSegment seg = aligned(ts);
    const auto batch = estimate_orientation_angles(seg, cal, {});
    OrientationAngleEstimator first(cal, seg.rate_hz), second(cal, seg.rate_hz);
    ASSERT_EQ(batch.size(), seg.size());
    for (std::size_t k = 0; k < seg.size(); ++k) {
        if (k == seg.size() / 2) second.set_state(first.state());
        auto& est = k < seg.size() / 2 ? first : second;
        const auto s = est.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k], seg.shank_gyr_rad_s[k]);
        ASSERT_EQ(s.fused_rad, batch[k].fused_rad) << k;
        ASSERT_TRUE(s.orientation_rad == batch[k].orientation_rad || (std::isnan(s.orientation_rad) && std::isnan(batch[k].orientation_rad)));
    }
}

TEST(OrientationAngle, RejectsBadSettings) {
    Calibration cal;
    EXPECT_THROW(OrientationAngleEstimator(cal, 0.0), Error);
    OrientationAngleParams p;
    p.heading_time_constant_s = -1;
    EXPECT_THROW(OrientationAngleEstimator(cal, 100.0, p), Error);
}
