// Offline zero-phase fusion (issue 13.3) and the causal path (= the live stream).
#include <gtest/gtest.h>

#include <cmath>

#include "kneeimu/angle.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

namespace {

struct Case {
    SimResult trial;
    AlignedSegment seg;
    Calibration cal;
};

Case realistic_walk(std::uint64_t seed) {
    SimConfig cc = realistic_sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, seed, 100 + seed);
    SimConfig tc = realistic_sim_config(SimMotion::Walking, 40.0, SimMounting::Random, seed, 200 + seed);
    Case c{simulate(tc), {}, {}};
    c.seg = aligned(c.trial);
    c.cal = calibrate(aligned(simulate(cc)));
    return c;
}

double rmse_deg(const Case& c, const std::vector<KneeAngleSample>& a, double from_s) {
    double se = 0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < a.size(); ++k) {
        const double t = c.seg.time_s(k);
        if (t < from_s) continue;
        const double e = (a[k].fused_rad - c.trial.truth.knee_flexion_rad.at(static_cast<std::size_t>(
                                               std::llround(t * c.seg.rate_hz)))) * kDegPerRad;
        se += e * e;
        ++n;
    }
    return std::sqrt(se / static_cast<double>(n));
}

}  // namespace

// The causal batch path is the per-sample stream estimator, bit for bit, whole or in chunks.
TEST(CausalPath, EqualsPerSampleStreamEstimator) {
    const Case c = realistic_walk(3);
    const auto batch = estimate_angles(c.seg, c.cal);
    KneeAngleEstimator live(c.cal, c.seg.rate_hz);
    ASSERT_EQ(batch.size(), c.seg.size());
    for (std::size_t k = 0; k < c.seg.size(); ++k) {
        const KneeAngleSample s = live.update(c.seg.thigh_acc_m_s2[k], c.seg.thigh_gyr_rad_s[k], c.seg.shank_acc_m_s2[k],
                                              c.seg.shank_gyr_rad_s[k], c.seg.flags[k]);
        ASSERT_EQ(s.fused_rad, batch[k].fused_rad) << k;
        ASSERT_EQ(s.gyr_rad, batch[k].gyr_rad) << k;
        ASSERT_EQ(s.flags, batch[k].flags) << k;
    }
}

// Zero-phase: closer to the truth than the causal filter on realistic walks (sensor errors, soft
// tissue), and its other columns are the causal filter's.
TEST(ZeroPhase, MoreAccurateThanCausalOnRealisticWalks) {
    for (std::uint64_t seed : {1, 2, 3}) {
        const Case c = realistic_walk(seed);
        const auto causal = estimate_angles(c.seg, c.cal);
        const auto zp = estimate_angles_zero_phase(c.seg, c.cal);
        ASSERT_EQ(zp.size(), causal.size());
        for (std::size_t k = 0; k < zp.size(); ++k) {
            ASSERT_EQ(zp[k].gyr_rad, causal[k].gyr_rad);
            ASSERT_EQ(zp[k].flags, causal[k].flags);
        }
        const double e_causal = rmse_deg(c, causal, 3.0), e_zp = rmse_deg(c, zp, 3.0);
        EXPECT_LT(e_zp, e_causal) << seed;
        EXPECT_LT(e_zp, 3.0) << seed;
    }
}

// Blocks of 2 s (bounded memory) give the whole recording's backward pass.
TEST(ZeroPhase, BlockwiseEqualsWholeRecording) {
    const Case c = realistic_walk(4);
    KneeAngleParams whole, blocks;
    whole.zero_phase_block_s = 1e6;
    blocks.zero_phase_block_s = 2.0;
    const auto a = estimate_angles_zero_phase(c.seg, c.cal, whole);
    const auto b = estimate_angles_zero_phase(c.seg, c.cal, blocks);
    ASSERT_EQ(a.size(), b.size());
    double worst = 0;
    for (std::size_t k = 0; k < a.size(); ++k) worst = std::max(worst, std::abs(a[k].fused_rad - b[k].fused_rad));
    EXPECT_LT(worst * kDegPerRad, 1e-6);
    ZeroPhaseKneeAngleEstimator est(c.cal, c.seg.rate_hz, blocks);
    EXPECT_LE(est.max_delay_samples(), static_cast<std::size_t>((2.0 + 20 * 0.5) * c.seg.rate_hz) + 2);
}

// A constant gyroscope bias the filter cannot learn (no still period): the forward filter lags
// by -b tau, the backward by +b tau; the zero-phase average cancels it.
TEST(ZeroPhase, CancelsTheLagOfAConstantBias) {
    Calibration cal;
    cal.j_thigh = cal.j_shank = Eigen::Vector3d::UnitZ();
    const double rate = 100.0, bias = 0.02;  // rad/s on the thigh's axis
    KneeAngleParams p;
    p.estimate_bias = false;
    AlignedSegment seg;
    seg.rate_hz = rate;
    for (int k = 0; k < 3000; ++k) {
        seg.thigh_acc_m_s2.emplace_back(kNominalGravity_m_s2, 0, 0);
        seg.shank_acc_m_s2.emplace_back(kNominalGravity_m_s2, 0, 0);
        seg.thigh_gyr_rad_s.emplace_back(0, 0, bias);
        seg.shank_gyr_rad_s.emplace_back(0, 0, 0);
        seg.flags.push_back(0);
    }
    const auto causal = estimate_angles(seg, cal, p);
    const auto zp = estimate_angles_zero_phase(seg, cal, p);
    EXPECT_NEAR(causal[1500].fused_rad, bias * p.fusion_time_constant_s, 1e-3);  // the lag it removes
    EXPECT_NEAR(zp[1500].fused_rad, 0.0, 1e-6);
}
