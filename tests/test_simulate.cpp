// Tests of the simulator against independent facts: kinematic identities that any correct rigid
// two-segment hinge must satisfy, gravity, the configured statistics, and the stated gait curve.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/temp_dir.hpp"
#include "kneeimu/units.hpp"
#include <nlohmann/json.hpp>

#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"

namespace {

using kneeimu::SimConfig;
using kneeimu::SimMotion;
using kneeimu::SimMounting;
using kneeimu::kRadPerDeg;
using kneeimu::SimResult;
using Eigen::Vector3d;

constexpr double kG = 9.81;

const SimMounting kMountings[] = {SimMounting::Upright, SimMounting::UpsideDown, SimMounting::Random};
const SimMotion kMotions[] = {SimMotion::Calibration, SimMotion::Walking, SimMotion::SitToStand,
                              SimMotion::StaticHold};

SimConfig noise_free(SimMotion motion, SimMounting mounting, double duration_s, double rate_hz) {
    SimConfig c;
    c.motion = motion;
    c.mounting = mounting;
    c.duration_s = duration_s;
    c.rate_hz = rate_hz;
    c.gyr_noise_rad_s = c.gyr_bias_rad_s = c.gyr_bias_walk_rad_s2 = c.acc_noise_m_s2 = 0.0;
    c.packet_loss = 0.0;
    return c;
}

/// Fourth-order (5-point) central first derivative of samples x at index k.
template <class T>
T derivative(const std::vector<T>& x, std::size_t k, double dt) {
    return (x[k - 2] - 8.0 * x[k - 1] + 8.0 * x[k + 1] - x[k + 2]) / (12.0 * dt);
}

std::string name(SimMounting m) {
    return m == SimMounting::Upright ? "Upright" : m == SimMounting::UpsideDown ? "UpsideDown" : "Random";
}
std::string name(SimMotion m) {
    switch (m) {
    case SimMotion::Calibration: return "Calibration";
    case SimMotion::Walking: return "Walking";
    case SimMotion::SitToStand: return "SitToStand";
    case SimMotion::StaticHold: return "StaticHold";
    case SimMotion::Stairs: return "Stairs";
    }
    return "?";
}

// --- kinematic identities ---------------------------------------------------------------------

// d theta/dt (from the truth angle, differentiated here) = gyr_thigh . j_thigh - gyr_shank . j_shank.
TEST(Simulate, FlexionRateIdentityEveryMountingAndMotion) {
    for (SimMounting mounting : kMountings) {
        for (SimMotion motion : kMotions) {
            SCOPED_TRACE(name(mounting) + " " + name(motion));
            const double rate = 1000.0;
            const SimResult sim = simulate(noise_free(motion, mounting, 8.0, rate));
            const auto& tr = sim.truth;
            ASSERT_EQ(sim.thigh.size(), tr.time_s.size());
            ASSERT_EQ(sim.shank.size(), tr.time_s.size());
            double worst = 0.0, worst_flipped = 0.0, max_rate = 0.0;
            for (std::size_t k = 2; k + 2 < tr.time_s.size(); ++k) {
                const double truth_rate = derivative(tr.knee_flexion_rad, k, 1.0 / rate);
                const double g1 = sim.thigh.gyr_rad_s[k].dot(tr.j_thigh);
                const double g2 = sim.shank.gyr_rad_s[k].dot(tr.j_shank);
                worst = std::max(worst, std::abs(truth_rate - (g1 - g2)));
                worst_flipped = std::max(worst_flipped, std::abs(truth_rate - (g1 + g2)));
                max_rate = std::max(max_rate, std::abs(truth_rate));
            }
            EXPECT_LT(worst, 1e-6) << "rad/s";
            EXPECT_GT(max_rate, 0.5) << "the knee must move for the identity to mean anything";
            EXPECT_GT(worst_flipped, 0.1) << "the identity must discriminate the sign of j_shank";
        }
    }
}

// The accelerations shifted to the joint centre are one physical vector: in world coordinates
// R_i (acc_i - gyr_i x (gyr_i x o_i) - dgyr_i/dt x o_i) agree for both sensors.
TEST(Simulate, ShiftedAccelerationsAgreeAtTheJointCentre) {
    for (SimMounting mounting : kMountings) {
        for (SimMotion motion : {SimMotion::Calibration, SimMotion::Walking}) {
            SCOPED_TRACE(name(mounting) + " " + name(motion));
            const double rate = 1000.0, dt = 1.0 / rate;
            const SimResult sim = simulate(noise_free(motion, mounting, 8.0, rate));
            const auto& tr = sim.truth;
            const auto& g1 = sim.thigh.gyr_rad_s;
            const auto& g2 = sim.shank.gyr_rad_s;
            auto shifted = [&](const Vector3d& a, const Vector3d& w, const Vector3d& dw, const Vector3d& o) {
                return Vector3d(a - w.cross(w.cross(o)) - dw.cross(o));
            };
            double worst = 0.0, worst_unshifted = 0.0, max_dynamic = 0.0;
            for (std::size_t k = 2; k + 2 < tr.time_s.size(); ++k) {
                const Vector3d s1 = tr.thigh_orientation[k] *
                                    shifted(sim.thigh.acc_m_s2[k], g1[k], derivative(g1, k, dt), tr.o_thigh_m);
                const Vector3d s2 = tr.shank_orientation[k] *
                                    shifted(sim.shank.acc_m_s2[k], g2[k], derivative(g2, k, dt), tr.o_shank_m);
                worst = std::max(worst, (s1 - s2).norm());
                const Vector3d u1 = tr.thigh_orientation[k] * sim.thigh.acc_m_s2[k];
                const Vector3d u2 = tr.shank_orientation[k] * sim.shank.acc_m_s2[k];
                worst_unshifted = std::max(worst_unshifted, (u1 - u2).norm());
                max_dynamic = std::max(max_dynamic, (s1 - Vector3d(0, 0, kG)).norm());
            }
            EXPECT_LT(worst, 1e-4) << "m/s^2";
            EXPECT_GT(worst_unshifted, 1.0) << "without the shift the accelerations must differ";
            EXPECT_GT(max_dynamic, 0.3) << "the joint centre must accelerate (hip moves)";
        }
    }
}

// The world orientations agree with the gyroscopes: R(t+dt) ~ R(t) exp(gyr dt).
TEST(Simulate, OrientationTruthMatchesGyroscopes) {
    const double rate = 1000.0, dt = 1.0 / rate;
    const SimResult sim = simulate(noise_free(SimMotion::Calibration, SimMounting::Random, 6.0, rate));
    const auto& tr = sim.truth;
    double worst = 0.0;
    for (std::size_t k = 1; k + 1 < tr.time_s.size(); ++k) {
        for (int s = 0; s < 2; ++s) {
            const auto& q = s == 0 ? tr.thigh_orientation : tr.shank_orientation;
            const auto& g = s == 0 ? sim.thigh.gyr_rad_s : sim.shank.gyr_rad_s;
            const Eigen::AngleAxisd d(q[k - 1].conjugate() * q[k + 1]);
            const Vector3d w = d.angle() / (2 * dt) * d.axis();
            worst = std::max(worst, (w - g[k]).norm());
        }
    }
    EXPECT_LT(worst, 1e-3);  // O(dt^2) of the finite difference on this side
}

// --- still periods and gravity ----------------------------------------------------------------

TEST(Simulate, StillStandingMeasuresOnlyGravity) {
    for (SimMounting mounting : kMountings) {
        for (SimMotion motion : {SimMotion::Calibration, SimMotion::Walking, SimMotion::StaticHold}) {
            SCOPED_TRACE(name(mounting) + " " + name(motion));
            const SimResult sim = simulate(noise_free(motion, mounting, 3.0, 100.0));
            const auto& tr = sim.truth;
            // In straight, upright standing the thigh frame is the world frame: gravity in the thigh
            // sensor is M1^T (0,0,1), in the shank sensor M2^T (0,0,1).
            const Vector3d up1 = tr.thigh_from_sensor.transpose() * Vector3d::UnitZ();
            const Vector3d up2 = tr.shank_from_sensor.transpose() * Vector3d::UnitZ();
            for (std::size_t k = 0; tr.time_s[k] < 1.9; ++k) {
                const auto& a1 = sim.thigh.acc_m_s2[k];
                const auto& a2 = sim.shank.acc_m_s2[k];
                ASSERT_NEAR(a1.norm(), kG, 1e-6);
                ASSERT_NEAR(a2.norm(), kG, 1e-6);
                ASSERT_LT(sim.thigh.gyr_rad_s[k].norm(), 1e-9);
                ASSERT_LT(sim.shank.gyr_rad_s[k].norm(), 1e-9);
                ASSERT_LT((a1 - kG * up1).norm(), 1e-6);
                ASSERT_LT((a2 - kG * up2).norm(), 1e-6);
                // The hinge axis is horizontal when standing straight.
                ASSERT_LT(std::abs(tr.j_thigh.dot(a1)), 1e-6);
                ASSERT_LT(std::abs(tr.j_shank.dot(a2)), 1e-6);
                // Consistent with the orientation truth.
                ASSERT_LT((tr.thigh_orientation[k] * a1 - Vector3d(0, 0, kG)).norm(), 1e-6);
                ASSERT_LT((tr.shank_orientation[k] * a2 - Vector3d(0, 0, kG)).norm(), 1e-6);
            }
            const auto& a1 = sim.thigh.acc_m_s2[0];
            const auto& a2 = sim.shank.acc_m_s2[0];
            const double tol = std::cos(5.0 * kRadPerDeg);  // misalignment is at most 4 deg
            if (mounting != SimMounting::Random) {
                EXPECT_GT(a1.x(), kG * tol) << "thigh sensor x points up the leg";
                EXPECT_GT(-tr.j_thigh.z(), tol) << "thigh sensor z is lateral, j medial";
                EXPECT_GT(-tr.j_shank.z(), tol);
            }
            if (mounting == SimMounting::Upright) EXPECT_GT(a2.x(), kG * tol) << "shank x up";
            if (mounting == SimMounting::UpsideDown) EXPECT_LT(a2.x(), -kG * tol) << "shank x down";
        }
    }
}

TEST(Simulate, AxesAndPositionsArePlausible) {
    for (std::uint64_t seed : {1u, 2u, 3u, 77u}) {
        SimConfig c = noise_free(SimMotion::Calibration, SimMounting::Upright, 1.0, 100.0);
        c.mounting_seed = seed;
        const auto tr = simulate(c).truth;
        EXPECT_NEAR(tr.j_thigh.norm(), 1.0, 1e-12);
        EXPECT_NEAR(tr.j_shank.norm(), 1.0, 1e-12);
        // Upright: sensor x up the segment, z lateral. Thigh sensor 0.15-0.25 m above the knee,
        // shank sensor 0.10-0.20 m below, both 0.05-0.08 m lateral (up to 4 deg misalignment).
        EXPECT_GT(tr.o_thigh_m.x(), 0.13);
        EXPECT_LT(tr.o_thigh_m.x(), 0.26);
        EXPECT_LT(tr.o_shank_m.x(), -0.08);
        EXPECT_GT(tr.o_shank_m.x(), -0.21);
        EXPECT_GT(tr.o_thigh_m.z(), 0.03);
        EXPECT_LT(tr.o_thigh_m.z(), 0.10);
        EXPECT_GT(tr.o_shank_m.z(), 0.03);
        EXPECT_LT(tr.o_shank_m.z(), 0.10);
        c.mounting = SimMounting::UpsideDown;
        const auto ud = simulate(c).truth;
        EXPECT_LT((ud.j_thigh - tr.j_thigh).norm(), 1e-12) << "the thigh is mounted as in Upright";
        EXPECT_LT((ud.o_thigh_m - tr.o_thigh_m).norm(), 1e-12);
        // Turned 180 deg about its own z: x and y change sign, z (lateral, the axis) does not.
        EXPECT_NEAR(ud.o_shank_m.x(), -tr.o_shank_m.x(), 1e-12);
        EXPECT_NEAR(ud.o_shank_m.y(), -tr.o_shank_m.y(), 1e-12);
        EXPECT_NEAR(ud.o_shank_m.z(), tr.o_shank_m.z(), 1e-12);
        EXPECT_NEAR(ud.j_shank.x(), -tr.j_shank.x(), 1e-12);
        EXPECT_NEAR(ud.j_shank.y(), -tr.j_shank.y(), 1e-12);
        EXPECT_NEAR(ud.j_shank.z(), tr.j_shank.z(), 1e-12);
    }
}

// --- mounting seeds ---------------------------------------------------------------------------

TEST(Simulate, SameMountingSeedSameMountingInEveryRecording) {
    for (SimMounting mounting : kMountings) {
        SCOPED_TRACE(name(mounting));
        SimConfig a;
        a.motion = SimMotion::Calibration;
        a.mounting = mounting;
        a.duration_s = 3.0;
        a.mounting_seed = 42;
        a.noise_seed = 1;
        SimConfig b = a;
        b.motion = SimMotion::Walking;
        b.noise_seed = 999;
        b.start_flexion_deg = 30.0;
        const auto ta = simulate(a).truth, tb = simulate(b).truth;
        EXPECT_EQ(ta.j_thigh, tb.j_thigh);
        EXPECT_EQ(ta.j_shank, tb.j_shank);
        EXPECT_EQ(ta.o_thigh_m, tb.o_thigh_m);
        EXPECT_EQ(ta.o_shank_m, tb.o_shank_m);
        SimConfig c = a;
        c.mounting_seed = 43;
        const auto tc = simulate(c).truth;
        auto angle = [](const Vector3d& x, const Vector3d& y) { return std::acos(std::clamp(x.dot(y), -1.0, 1.0)); };
        EXPECT_GT(angle(ta.j_thigh, tc.j_thigh), 0.05 * kRadPerDeg);
        EXPECT_GT(angle(ta.j_shank, tc.j_shank), 0.05 * kRadPerDeg);
        EXPECT_GT((ta.o_thigh_m - tc.o_thigh_m).norm(), 1e-4);
        EXPECT_GT((ta.o_shank_m - tc.o_shank_m).norm(), 1e-4);
        // And the whole simulation is deterministic.
        const SimResult r1 = simulate(a), r2 = simulate(a);
        ASSERT_EQ(r1.thigh.size(), r2.thigh.size());
        for (std::size_t k = 0; k < r1.thigh.size(); ++k) {
            ASSERT_EQ(r1.thigh.gyr_rad_s[k], r2.thigh.gyr_rad_s[k]);
            ASSERT_EQ(r1.shank.acc_m_s2[k], r2.shank.acc_m_s2[k]);
        }
    }
}

// --- noise, loss, counters --------------------------------------------------------------------

TEST(Simulate, NoiseHasTheConfiguredStatistics) {
    const SimConfig clean = noise_free(SimMotion::Walking, SimMounting::Upright, 60.0, 100.0);
    SimConfig white = clean;
    white.gyr_noise_rad_s = 0.01;
    white.acc_noise_m_s2 = 0.05;
    const SimResult c = simulate(clean), w = simulate(white);
    const std::size_t n = c.thigh.size();
    for (int s = 0; s < 2; ++s) {
        const auto& cr = s == 0 ? c.thigh : c.shank;
        const auto& wr = s == 0 ? w.thigh : w.shank;
        double sg = 0, sa = 0, mg = 0;
        for (std::size_t k = 0; k < n; ++k) {
            const Vector3d dg = wr.gyr_rad_s[k] - cr.gyr_rad_s[k];
            sg += dg.squaredNorm();
            mg += dg.sum();
            sa += (wr.acc_m_s2[k] - cr.acc_m_s2[k]).squaredNorm();
        }
        // 18000 values each: the sample std is within about 1.5 % (3 sigma).
        EXPECT_NEAR(std::sqrt(sg / (3.0 * n)), 0.01, 0.01 * 0.03);
        EXPECT_NEAR(std::sqrt(sa / (3.0 * n)), 0.05, 0.05 * 0.03);
        EXPECT_NEAR(mg / (3.0 * n), 0.0, 5 * 0.01 / std::sqrt(3.0 * n)) << "no bias configured";
    }
    // A constant bias only: the difference is constant per axis, the same in every sample.
    SimConfig biased = clean;
    biased.gyr_bias_rad_s = 0.01;
    const SimResult b = simulate(biased);
    const Vector3d b0 = b.thigh.gyr_rad_s[0] - c.thigh.gyr_rad_s[0];
    EXPECT_GT(b0.norm(), 1e-4);
    EXPECT_LT(b0.norm(), 0.06);
    for (std::size_t k = 0; k < n; ++k) ASSERT_LT((b.thigh.gyr_rad_s[k] - c.thigh.gyr_rad_s[k] - b0).norm(), 1e-12);
    EXPECT_GT((b.shank.gyr_rad_s[0] - c.shank.gyr_rad_s[0] - b0).norm(), 1e-6) << "each sensor its own bias";
    // A random walk only: the bias wanders; its increments have std walk * sqrt(dt).
    SimConfig walking = clean;
    walking.gyr_bias_walk_rad_s2 = 1e-3;
    const SimResult rw = simulate(walking);
    double s2 = 0;
    for (std::size_t k = 1; k < n; ++k) {
        const Vector3d d0 = rw.thigh.gyr_rad_s[k - 1] - c.thigh.gyr_rad_s[k - 1];
        const Vector3d d1 = rw.thigh.gyr_rad_s[k] - c.thigh.gyr_rad_s[k];
        s2 += (d1 - d0).squaredNorm();
    }
    EXPECT_NEAR(std::sqrt(s2 / (3.0 * (n - 1))), 1e-3 * std::sqrt(0.01), 1e-4 * 0.05);
}

TEST(Simulate, PacketLossRemovesRowsAndLeavesCounterGaps) {
    SimConfig c;
    c.motion = SimMotion::Walking;
    c.duration_s = 60.0;
    c.rate_hz = 100.0;
    c.first_counter = 0;
    SimConfig lossy = c;
    lossy.packet_loss = 0.02;
    const SimResult full = simulate(c), sim = simulate(lossy);
    const std::size_t n = full.thigh.size();
    ASSERT_EQ(n, 6000u);
    ASSERT_EQ(sim.truth.time_s.size(), n) << "truth keeps every sample";
    std::set<std::int64_t> kept[2];
    for (int s = 0; s < 2; ++s) {
        const auto& r = s == 0 ? sim.thigh : sim.shank;
        const std::size_t lost = n - r.size();
        // Binomial(5998, 0.02): mean 120, sd 10.8; 5 sd bounds.
        EXPECT_GT(lost, 65u);
        EXPECT_LT(lost, 175u);
        ASSERT_EQ(r.acc_m_s2.size(), r.size());
        ASSERT_EQ(r.gyr_rad_s.size(), r.size());
        ASSERT_EQ(r.line.size(), r.size());
        EXPECT_EQ(r.counter.front(), 0);
        EXPECT_EQ(r.counter.back(), static_cast<std::int64_t>(n) - 1) << "the last sample is never lost";
        std::size_t gaps = 0;
        for (std::size_t i = 0; i < r.size(); ++i) {
            EXPECT_EQ(r.line[i], i + 1);
            if (i > 0) {
                ASSERT_GT(r.counter[i], r.counter[i - 1]);
                if (r.counter[i] - r.counter[i - 1] > 1) ++gaps;
            }
            // A kept row is the same sample as without loss.
            const auto k = static_cast<std::size_t>(r.counter[i]);
            const auto& f = s == 0 ? full.thigh : full.shank;
            ASSERT_EQ(r.gyr_rad_s[i], f.gyr_rad_s[k]);
            ASSERT_EQ(r.acc_m_s2[i], f.acc_m_s2[k]);
            kept[s].insert(r.counter[i]);
        }
        EXPECT_GT(gaps, 50u);
    }
    EXPECT_NE(kept[0], kept[1]) << "the sensors lose packets independently";
    EXPECT_EQ(sim.thigh.source, "simulated thigh");
    EXPECT_EQ(sim.shank.source, "simulated shank");
    EXPECT_FALSE(sim.thigh.device_id.empty());
    EXPECT_NE(sim.thigh.device_id, sim.shank.device_id);
    EXPECT_EQ(sim.thigh.rate_hz, 100.0);
}

TEST(Simulate, FirstAndLastSamplesAreNeverLost) {
    SimConfig c = noise_free(SimMotion::StaticHold, SimMounting::Upright, 5.0, 100.0);
    c.packet_loss = 0.9;
    c.first_counter = 100;
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
        c.noise_seed = seed;
        const SimResult sim = simulate(c);
        for (const auto* r : {&sim.thigh, &sim.shank}) {
            ASSERT_GE(r->size(), 2u);
            EXPECT_LT(r->size(), 120u) << "about 10 % of 500 kept";
            EXPECT_EQ(r->counter.front(), 100);
            EXPECT_EQ(r->counter.back(), 599);
        }
    }
}

TEST(Simulate, CountersAreStoredUnwrapped) {
    SimConfig c = noise_free(SimMotion::StaticHold, SimMounting::Upright, 30.0, 100.0);
    c.first_counter = 65000;
    const SimResult sim = simulate(c);
    ASSERT_EQ(sim.thigh.size(), 3000u);
    for (std::size_t k = 0; k < sim.thigh.size(); ++k) {
        ASSERT_EQ(sim.thigh.counter[k], 65000 + static_cast<std::int64_t>(k));
        ASSERT_EQ(sim.shank.counter[k], 65000 + static_cast<std::int64_t>(k));
    }
    EXPECT_GT(sim.thigh.counter.back(), 65535);
}

// --- motions ----------------------------------------------------------------------------------

TEST(Simulate, WalkingHasANormalKneeCurveEveryStride) {
    for (double stride : {1.1, 0.95}) {
        SCOPED_TRACE(stride);
        SimConfig c = noise_free(SimMotion::Walking, SimMounting::Upright, 30.0, 100.0);
        c.stride_time_s = stride;
        const auto tr = simulate(c).truth;
        const auto& hs = tr.heel_strike_s;
        ASSERT_GE(hs.size(), static_cast<std::size_t>((30.0 - 2.0) / stride) - 3);
        EXPECT_GE(hs.front(), 2.0) << "no heel strike while standing still";
        EXPECT_LE(hs.back(), 30.0);
        for (std::size_t i = 1; i < hs.size(); ++i) EXPECT_NEAR(hs[i] - hs[i - 1], stride, 1e-9);
        for (std::size_t i = 0; i + 1 < hs.size(); ++i) {
            SCOPED_TRACE(hs[i]);
            double peak = -1e9, peak_t = 0, at_ic = 0, loading = -1e9, lo = 1e9;
            for (std::size_t k = 0; k < tr.time_s.size(); ++k) {
                const double t = tr.time_s[k], deg = tr.knee_flexion_rad[k] / kRadPerDeg;
                if (t < hs[i] || t >= hs[i + 1]) continue;
                const double phase = (t - hs[i]) / stride;
                if (phase < 0.01) at_ic = deg;
                if (deg > peak) { peak = deg; peak_t = phase; }
                if (phase > 0.05 && phase < 0.25) loading = std::max(loading, deg);
                lo = std::min(lo, deg);
            }
            EXPECT_GT(peak, 55.0);
            EXPECT_LT(peak, 70.0);
            EXPECT_GT(peak_t, 0.65);
            EXPECT_LT(peak_t, 0.80);
            EXPECT_NEAR(at_ic, 5.0, 4.0);
            EXPECT_GT(loading, 12.0);
            EXPECT_LT(loading, 25.0);
            EXPECT_GT(lo, -2.0) << "no hyperextension";
        }
    }
}

TEST(Simulate, WalkingCanStartFlexedAndBlendsSmoothly) {
    SimConfig c = noise_free(SimMotion::Walking, SimMounting::Upright, 10.0, 100.0);
    c.start_flexion_deg = 30.0;
    const auto tr = simulate(c).truth;
    EXPECT_NEAR(tr.knee_flexion_rad[0] / kRadPerDeg, 30.0, 1e-9);
    for (std::size_t k = 0; tr.time_s[k] < 2.0; ++k) ASSERT_NEAR(tr.knee_flexion_rad[k] / kRadPerDeg, 30.0, 1e-9);
    // Smooth: the second difference of the angle stays bounded (no jump, no kink).
    for (std::size_t k = 1; k + 1 < tr.time_s.size(); ++k) {
        const double d2 = (tr.knee_flexion_rad[k + 1] - 2 * tr.knee_flexion_rad[k] + tr.knee_flexion_rad[k - 1]) * 1e4;
        ASSERT_LT(std::abs(d2), 300.0) << "rad/s^2 at " << tr.time_s[k];
    }
}

// The stair course: the stated sequence of strides in the truth, a stair-gait knee curve in each
// non-transition stride, smooth throughout, kinematically consistent over the whole course.
TEST(Simulate, StairsCourseTruthAndKneeCurves) {
    // 2 kHz: the stair curves are faster than level walking's; at 1 kHz the 5-point derivative
    // of the truth angle itself errs by up to 2e-6 rad/s in swing.
    const double stride = 1.1, rate = 2000.0;
    SimConfig c = noise_free(SimMotion::Stairs, SimMounting::Random, 32.0, rate);
    c.stride_time_s = stride;
    const SimResult sim = simulate(c);
    const auto& tr = sim.truth;
    // Heel strikes every stride from the end of the start ramp (stride 2); strides between them.
    const auto& hs = tr.heel_strike_s;
    ASSERT_GE(hs.size(), 26u);
    EXPECT_NEAR(hs.front(), 2.0 + 2 * stride, 1e-9);
    for (std::size_t i = 1; i < hs.size(); ++i) EXPECT_NEAR(hs[i] - hs[i - 1], stride, 1e-9);
    ASSERT_EQ(tr.strides.size(), hs.size() - 1);
    // Stride k (from the first after standing) is level for k < 4, ascent 4-9, level 10-13,
    // descent 14-19, level after; the truth list starts with stride 2.
    using kneeimu::SimActivity;
    for (std::size_t i = 0; i < tr.strides.size(); ++i) {
        const int k = static_cast<int>(i) + 2;
        const SimActivity want = k < 4 ? SimActivity::Level : k < 10 ? SimActivity::StairAscent : k < 14 ? SimActivity::Level
                                 : k < 20 ? SimActivity::StairDescent : SimActivity::Level;
        EXPECT_EQ(tr.strides[i].activity, want) << k;
        EXPECT_EQ(tr.strides[i].transition, k == 3 || k == 9 || k == 13 || k == 19) << k;
        EXPECT_DOUBLE_EQ(tr.strides[i].start_s, hs[i]);
        EXPECT_DOUBLE_EQ(tr.strides[i].end_s, hs[i + 1]);
    }
    // The knee curve of each non-transition stride (Riener 2002, Protopapadaki 2007).
    for (const auto& st : tr.strides) {
        if (st.transition) continue;
        SCOPED_TRACE(st.start_s);
        double ic = 0, peak = -1e9, stance_min = 1e9, loaded = 0;
        int n_loaded = 0;
        for (std::size_t k = 0; k < tr.time_s.size(); ++k) {
            const double t = tr.time_s[k], deg = tr.knee_flexion_rad[k] / kRadPerDeg;
            if (t < st.start_s || t >= st.end_s) continue;
            const double ph = (t - st.start_s) / stride;
            if (ph < 0.001) ic = deg;
            peak = std::max(peak, deg);
            if (ph > 0.15 && ph < 0.55) stance_min = std::min(stance_min, deg);
            if (ph >= 0.3 && ph <= 0.5) loaded += deg, ++n_loaded;
        }
        loaded /= n_loaded;
        if (st.activity == SimActivity::StairAscent) {
            EXPECT_NEAR(ic, 57.5, 3.0);
            EXPECT_LT(stance_min, 14.0);
            EXPECT_GT(peak, 89.0);
            EXPECT_LT(peak, 96.0);
        } else if (st.activity == SimActivity::StairDescent) {
            EXPECT_NEAR(ic, 10.0, 3.0);
            EXPECT_GT(loaded, 30.0) << "flexes under load";
            EXPECT_GT(peak, 94.0);
            EXPECT_LT(peak, 101.0);
        } else {
            EXPECT_NEAR(ic, 5.0, 4.0);
            EXPECT_GT(peak, 55.0);
            EXPECT_LT(peak, 70.0);
        }
    }
    // Smooth (C1 and more): the second difference of the angle stays bounded across the blends.
    double d2_max = 0;
    for (std::size_t k = 1; k + 1 < tr.time_s.size(); ++k)
        d2_max = std::max(d2_max, std::abs(tr.knee_flexion_rad[k + 1] - 2 * tr.knee_flexion_rad[k] + tr.knee_flexion_rad[k - 1]) * rate * rate);
    EXPECT_LT(d2_max, 400.0) << "rad/s^2";
    // The flexion-rate identity over the whole course (transitions included).
    double worst = 0;
    for (std::size_t k = 2; k + 2 < tr.time_s.size(); ++k) {
        const double truth_rate = derivative(tr.knee_flexion_rad, k, 1.0 / rate);
        worst = std::max(worst, std::abs(truth_rate - (sim.thigh.gyr_rad_s[k].dot(tr.j_thigh) - sim.shank.gyr_rad_s[k].dot(tr.j_shank))));
    }
    EXPECT_LT(worst, 1e-6) << "rad/s";
    // The hip climbs 2 x 0.17 m per ascent stride and goes 0.56 m forward (level: 1.2 m/s): the
    // thigh sensor's world acceleration (truth orientation times the accelerometer, minus
    // gravity) integrated twice from the still start, compared between the same phase of two
    // non-transition strides (same posture).
    std::vector<Vector3d> pos(tr.time_s.size(), Vector3d::Zero());
    {
        Vector3d v = Vector3d::Zero(), a_prev = tr.thigh_orientation[0] * sim.thigh.acc_m_s2[0] - Vector3d(0, 0, kG);
        const double dt = 1.0 / rate;
        for (std::size_t k = 1; k < tr.time_s.size(); ++k) {
            const Vector3d a = tr.thigh_orientation[k] * sim.thigh.acc_m_s2[k] - Vector3d(0, 0, kG);
            const Vector3d v_next = v + 0.5 * (a_prev + a) * dt;
            pos[k] = pos[k - 1] + 0.5 * (v + v_next) * dt;
            v = v_next;
            a_prev = a;
        }
    }
    auto at_stride = [&](int k) { return pos[static_cast<std::size_t>(std::lround((2.0 + k * stride + 0.5 * stride) * rate))]; };
    const Vector3d up = at_stride(9) - at_stride(5), down = at_stride(19) - at_stride(15), level = at_stride(13) - at_stride(11);
    EXPECT_NEAR(up.z(), 4 * 0.34, 0.01);
    EXPECT_NEAR(up.x(), 4 * 0.56, 0.01);
    EXPECT_NEAR(down.z(), -4 * 0.34, 0.01);
    EXPECT_NEAR(down.x(), 4 * 0.56, 0.01);
    EXPECT_NEAR(level.z(), 0.0, 0.01);
    EXPECT_NEAR(level.x(), 2 * 1.2 * stride, 0.01);
    namespace fs = std::filesystem;
    const kneeimu::test::TempDir tmp("sim");
    const fs::path& dir = tmp.dir;
    kneeimu::write_simulation(sim, (dir / "stairs").string());
    std::ifstream in(dir / "stairs_truth.json");
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j["motion"].get<std::string>(), "stairs");
    ASSERT_EQ(j["strides"].size(), tr.strides.size());
    for (std::size_t i = 0; i < tr.strides.size(); ++i) {
        EXPECT_EQ(j["strides"][i]["start_s"].get<double>(), tr.strides[i].start_s);
        EXPECT_EQ(j["strides"][i]["end_s"].get<double>(), tr.strides[i].end_s);
        EXPECT_EQ(j["strides"][i]["activity"].get<std::string>(), kneeimu::to_string(tr.strides[i].activity));
        EXPECT_EQ(j["strides"][i]["transition"].get<bool>(), tr.strides[i].transition);
    }
    EXPECT_EQ(j["heel_strike_s"].get<std::vector<double>>(), hs);
}

TEST(Simulate, SitToStandStartsSeatedAndStandsUp) {
    const SimConfig c = noise_free(SimMotion::SitToStand, SimMounting::Upright, 20.0, 100.0);
    const SimResult sim = simulate(c);
    const auto& tr = sim.truth;
    EXPECT_NEAR(tr.knee_flexion_rad[0] / kRadPerDeg, 90.0, 5.0);
    // Seated, thigh horizontal: gravity is perpendicular to the thigh sensor's x (up the thigh).
    EXPECT_LT(std::abs(sim.thigh.acc_m_s2[0].x()), kG * std::sin(5.0 * kRadPerDeg));
    ASSERT_GE(tr.stand_up_s.size(), 3u);
    for (std::size_t i = 1; i < tr.stand_up_s.size(); ++i) EXPECT_NEAR(tr.stand_up_s[i] - tr.stand_up_s[i - 1], 6.0, 1e-9);
    for (double t0 : tr.stand_up_s) {
        if (t0 + 3.0 > 20.0) break;
        const auto k = static_cast<std::size_t>(std::lround((t0 + 2.0) * 100.0));  // standing
        EXPECT_LT(tr.knee_flexion_rad[k] / kRadPerDeg, 1.0);
        EXPECT_GT(sim.thigh.acc_m_s2[k].x(), kG * std::cos(5.0 * kRadPerDeg)) << "standing: thigh vertical";
    }
}

TEST(Simulate, SixMinuteStaticHoldIsFastAndHolds) {
    SimConfig c;
    c.motion = SimMotion::StaticHold;
    c.duration_s = 360.0;
    c.rate_hz = 100.0;
    c.hold_flexion_deg = 55.0;
    const auto t0 = std::chrono::steady_clock::now();
    const SimResult sim = simulate(c);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    RecordProperty("simulate_seconds", std::to_string(seconds));
    EXPECT_LT(seconds, 2.0) << "36000 samples must take well under a second (loaded machine: 2 s)";
    const auto& tr = sim.truth;
    ASSERT_EQ(tr.time_s.size(), 36000u);
    EXPECT_NEAR(tr.knee_flexion_rad[0], 0.0, 1e-12);
    const Eigen::Quaterniond ref = tr.thigh_orientation[400];
    for (std::size_t k = 0; k < tr.time_s.size(); ++k) {
        if (tr.time_s[k] < 4.0) continue;
        ASSERT_NEAR(tr.knee_flexion_rad[k] / kRadPerDeg, 55.0, 1.0);
        ASSERT_LT(ref.angularDistance(tr.thigh_orientation[k]) / kRadPerDeg, 2.0) << "sway < 1 deg about the mean";
    }
}

TEST(Simulate, RejectsBadConfig) {
    SimConfig c;
    c.rate_hz = 0.0;
    EXPECT_THROW(simulate(c), kneeimu::Error);
    c = SimConfig{};
    c.packet_loss = 1.5;
    EXPECT_THROW(simulate(c), kneeimu::Error);
    c = SimConfig{};
    c.duration_s = -1.0;
    EXPECT_THROW(simulate(c), kneeimu::Error);
    c = SimConfig{};
    c.acc_noise_m_s2 = -0.1;
    EXPECT_THROW(simulate(c), kneeimu::Error);
}

// --- files ------------------------------------------------------------------------------------

TEST(Simulate, WriteSimulationWritesFourFiles) {
    namespace fs = std::filesystem;
    const kneeimu::test::TempDir tmp("sim");
    const fs::path& dir = tmp.dir;
    SimConfig c;
    c.motion = SimMotion::Walking;
    c.duration_s = 12.0;
    c.packet_loss = 0.01;
    const SimResult sim = simulate(c);
    const std::string prefix = (dir / "walk").string();
    kneeimu::write_simulation(sim, prefix);
    for (const char* suffix : {"_thigh.txt", "_shank.txt", "_truth.csv", "_truth.json"})
        EXPECT_TRUE(fs::exists(prefix + suffix)) << suffix;
    EXPECT_GT(fs::file_size(prefix + "_thigh.txt"), 1000u);
    {
        std::ifstream csv(prefix + "_truth.csv");
        std::string line;
        ASSERT_TRUE(std::getline(csv, line));
        EXPECT_EQ(line, "time_s,knee_flexion_deg");
        std::size_t rows = 0;
        std::string last;
        while (std::getline(csv, line)) {
            ++rows;
            last = line;
        }
        EXPECT_EQ(rows, sim.truth.time_s.size());
        EXPECT_EQ(rows, 1200u);
        const double t_last = std::stod(last.substr(0, last.find(',')));
        const double deg_last = std::stod(last.substr(last.find(',') + 1));
        EXPECT_NEAR(t_last, 11.99, 1e-9);
        EXPECT_NEAR(deg_last, sim.truth.knee_flexion_rad.back() / kRadPerDeg, 1e-5);
    }
    {
        std::ifstream in(prefix + "_truth.json");
        const auto j = nlohmann::json::parse(in);
        for (int i = 0; i < 3; ++i) {
            EXPECT_DOUBLE_EQ(j["j_thigh"][i].get<double>(), sim.truth.j_thigh[i]);
            EXPECT_DOUBLE_EQ(j["j_shank"][i].get<double>(), sim.truth.j_shank[i]);
            EXPECT_DOUBLE_EQ(j["o_thigh_m"][i].get<double>(), sim.truth.o_thigh_m[i]);
            EXPECT_DOUBLE_EQ(j["o_shank_m"][i].get<double>(), sim.truth.o_shank_m[i]);
        }
        EXPECT_EQ(j["rate_hz"].get<double>(), 100.0);
        EXPECT_EQ(j["motion"].get<std::string>(), "walking");
        EXPECT_EQ(j["mounting"].get<std::string>(), "upright");
        EXPECT_EQ(j["mounting_seed"].get<std::uint64_t>(), 1u);
        EXPECT_EQ(j["noise_seed"].get<std::uint64_t>(), 1u);
        EXPECT_EQ(j["heel_strike_s"].get<std::vector<double>>(), sim.truth.heel_strike_s);
    }
    // The Xsens files read back as the recordings (counters cross 65535: wrapped in the file).
    for (int s = 0; s < 2; ++s) {
        const auto& rec = s == 0 ? sim.thigh : sim.shank;
        const auto back = kneeimu::read_xsens_text(prefix + (s == 0 ? "_thigh.txt" : "_shank.txt"));
        ASSERT_EQ(back.size(), rec.size());
        EXPECT_EQ(back.rate_hz, 100.0);
        EXPECT_GT(rec.counter.back(), 65535);
        for (std::size_t i = 0; i < rec.size(); ++i) {
            ASSERT_EQ(back.counter[i] - back.counter[0], rec.counter[i] - rec.counter[0]);
            ASSERT_LT((back.acc_m_s2[i] - rec.acc_m_s2[i]).norm(), 1e-6);
            ASSERT_LT((back.gyr_rad_s[i] - rec.gyr_rad_s[i]).norm(), 1e-6);
        }
    }
    // No temporary files left behind.
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
}

}  // namespace

// --- SimRealism: sensor errors, soft tissue, the right leg, jitter, variability --------------

namespace realism {

using kneeimu::SimRealism;
using kneeimu::SimSide;
using Eigen::Matrix3d;

/// Largest rotation between two orientations [rad].
double rotation_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
    return Eigen::AngleAxisd(a.conjugate() * b).angle();
}

SimConfig tissue_only(double rate_hz, double duration_s) {
    SimConfig c = noise_free(SimMotion::Walking, SimMounting::Random, duration_s, rate_hz);
    const SimRealism m = SimRealism::mtw();
    c.realism.tissue_displacement_m = m.tissue_displacement_m;
    c.realism.tissue_rotation_rad = m.tissue_rotation_rad;
    return c;
}

// The wobble is kinematically consistent: the sensor's gyroscope is the rate of its own (wobbling)
// orientation, its accelerometer the second derivative of its own position plus gravity, both
// from the truth by finite differences; and it is there, a few deg, and gone 0.3 s later.
TEST(SimulateRealism, SoftTissueWobbleIsSeenByGyroscopeAndAccelerometer) {
    const double rate = 4000.0, dt = 1.0 / rate;
    const SimConfig on = tissue_only(rate, 5.8);
    SimConfig off = on;
    off.realism = {};
    const SimResult w = simulate(on), c = simulate(off);
    const auto& tr = w.truth;
    ASSERT_GE(tr.heel_strike_s.size(), 2u);
    double worst_gyr = 0, worst_acc = 0, wobble_gyr = 0, wobble_acc = 0, wobble_rot = 0, late = 0, before = 0;
    for (std::size_t k = 2; k + 2 < tr.time_s.size(); ++k) {
        const double t = tr.time_s[k];
        for (int s = 0; s < 2; ++s) {
            const auto& q = s == 0 ? tr.thigh_orientation : tr.shank_orientation;
            const auto& p = s == 0 ? tr.thigh_position_m : tr.shank_position_m;
            const auto& rw = s == 0 ? w.thigh : w.shank;
            const auto& rc = s == 0 ? c.thigh : c.shank;
            const Eigen::AngleAxisd d(q[k - 1].conjugate() * q[k + 1]);
            worst_gyr = std::max(worst_gyr, (d.angle() / (2 * dt) * d.axis() - rw.gyr_rad_s[k]).norm());
            const Vector3d a = (-p[k + 2] + 16.0 * p[k + 1] - 30.0 * p[k] + 16.0 * p[k - 1] - p[k - 2]) / (12 * dt * dt);
            worst_acc = std::max(worst_acc, (q[k].conjugate() * Vector3d(a + Vector3d(0, 0, kG)) - rw.acc_m_s2[k]).norm());
            const double dg = (rw.gyr_rad_s[k] - rc.gyr_rad_s[k]).norm(), da = (rw.acc_m_s2[k] - rc.acc_m_s2[k]).norm();
            wobble_gyr = std::max(wobble_gyr, dg);
            wobble_acc = std::max(wobble_acc, da);
            const auto& qc = s == 0 ? c.truth.thigh_orientation : c.truth.shank_orientation;
            wobble_rot = std::max(wobble_rot, rotation_between(q[k], qc[k]));
            // Since the last heel strike, and to the next [s] (the simulator's own acceleration
            // stencil reaches 0.2 ms ahead):
            double since = 1e9, until = 1e9;
            for (double h : tr.heel_strike_s) {
                if (h <= t) since = t - h;
                else until = std::min(until, h - t);
            }
            if (until < 1e-3) continue;
            if (since > 0.31 && since < 1e8) late = std::max(late, dg + da);
            if (t < tr.heel_strike_s.front()) before = std::max(before, dg + da);
        }
    }
    // Both against the wobble's own size (the test's differences err O(dt^2) at the C3 onset).
    EXPECT_LT(worst_gyr, 0.01) << "rad/s: gyroscope = rate of the sensor's own orientation";
    EXPECT_LT(worst_acc, 0.1) << "m/s^2: accelerometer = sensor's own acceleration + gravity";
    EXPECT_GT(wobble_gyr, 1.0) << "rad/s: the wobble is in the gyroscope";
    EXPECT_GT(wobble_acc, 5.0) << "m/s^2: and in the accelerometer";
    EXPECT_GT(wobble_rot / kRadPerDeg, 1.0);
    EXPECT_LT(wobble_rot / kRadPerDeg, 2.0 * 1.3 + 0.1) << "deg: amplitude 2 deg, scaled 0.7-1.3 per heel strike";
    EXPECT_LT(late, 1e-6) << "faded out 0.3 s after the heel strike";
    EXPECT_LT(before, 1e-5) << "no wobble before the first heel strike (roundoff of the finer stencil)";
    EXPECT_EQ(tr.knee_flexion_rad, c.truth.knee_flexion_rad) << "the segments' motion is unchanged";
    // The wobble's rotation returns: the j-projected gyroscopes integrated over each wobble equal
    // the truth angle's change (the rate identity itself fails within the wobble).
    for (double h : tr.heel_strike_s) {
        const auto k0 = static_cast<std::size_t>(std::llround((h - 0.05) * rate));
        const auto k1 = static_cast<std::size_t>(std::llround((h + 0.35) * rate));
        if (k1 >= tr.time_s.size()) break;
        double integral = 0.0, worst_rate = 0.0;
        for (std::size_t k = k0; k < k1; ++k) {
            auto f = [&](std::size_t i) { return w.thigh.gyr_rad_s[i].dot(tr.j_thigh) - w.shank.gyr_rad_s[i].dot(tr.j_shank); };
            integral += 0.5 * (f(k) + f(k + 1)) * dt;
            worst_rate = std::max(worst_rate, std::abs(f(k) - derivative(tr.knee_flexion_rad, k, dt)));
        }
        EXPECT_NEAR(integral, tr.knee_flexion_rad[k1] - tr.knee_flexion_rad[k0], 2e-3) << "heel strike " << h;
        EXPECT_GT(worst_rate, 0.2) << "rad/s: within the wobble the sensors do not follow the hinge";
    }
}

// The right leg is the left's mirror image: the same flexion, positive, the rate identity with the
// right leg's truth axes, j to the walker's right on both legs, sensors on the lateral side.
TEST(SimulateRealism, RightLegIsTheMirrorImageWithConsistentTruth) {
    const Matrix3d Q = Vector3d(1, -1, 1).asDiagonal();
    for (SimMounting mounting : kMountings) {
        SCOPED_TRACE(name(mounting));
        const double rate = 500.0, dt = 1.0 / rate;
        SimConfig lc = noise_free(SimMotion::Walking, mounting, 6.0, rate);
        lc.mounting_seed = 7;
        SimConfig rc = lc;
        rc.side = SimSide::Right;
        const SimResult l = simulate(lc), r = simulate(rc);
        const auto& tr = r.truth;
        EXPECT_EQ(tr.knee_flexion_rad, l.truth.knee_flexion_rad);
        EXPECT_GT(*std::max_element(tr.knee_flexion_rad.begin(), tr.knee_flexion_rad.end()) / kRadPerDeg, 55.0);
        double worst = 0.0;
        for (std::size_t k = 2; k + 2 < tr.time_s.size(); ++k) {
            const double rate_truth = derivative(tr.knee_flexion_rad, k, dt);
            worst = std::max(worst, std::abs(rate_truth - (r.thigh.gyr_rad_s[k].dot(tr.j_thigh) -
                                                           r.shank.gyr_rad_s[k].dot(tr.j_shank))));
        }
        EXPECT_LT(worst, 1e-3) << "rad/s: flexion rate = g1.j1 - g2.j2 with the right leg's axes";
        for (const Matrix3d& M : {tr.thigh_from_sensor, tr.shank_from_sensor}) {
            EXPECT_NEAR(M.determinant(), 1.0, 1e-9) << "a real (right-handed) sensor";
            EXPECT_LT((M.transpose() * M - Matrix3d::Identity()).norm(), 1e-9);
        }
        EXPECT_LT((tr.j_thigh + tr.thigh_from_sensor.transpose() * Vector3d::UnitY()).norm(), 1e-12);
        EXPECT_LT((tr.j_shank + tr.shank_from_sensor.transpose() * Vector3d::UnitY()).norm(), 1e-12);
        EXPECT_LT((tr.j_thigh + Q * l.truth.j_thigh).norm(), 1e-12);
        EXPECT_LT((tr.o_shank_m - Q * l.truth.o_shank_m).norm(), 1e-12);
        // Standing at the start: j horizontal to the walker's right, each sensor lateral of its
        // knee (world y > 0.04 m on the left, < -0.04 m on the right; the hip is at y = 0).
        for (const SimResult* s : {&l, &r}) {
            const auto& t = s->truth;
            EXPECT_LT((t.thigh_orientation[0] * t.j_thigh - Vector3d(0, -1, 0)).norm(), 1e-9);
            EXPECT_LT((t.shank_orientation[0] * t.j_shank - Vector3d(0, -1, 0)).norm(), 1e-9);
            const double sign = s == &l ? 1.0 : -1.0;
            EXPECT_GT(sign * t.thigh_position_m[0].y(), 0.04);
            EXPECT_GT(sign * t.shank_position_m[0].y(), 0.04);
            // The truth positions agree with o: sensor = knee + R o.
            const Vector3d knee(0, 0, 0.08 + 0.43);
            EXPECT_LT((t.shank_position_m[0] - knee - t.shank_orientation[0] * t.o_shank_m).norm(), 1e-9);
        }
        if (mounting == SimMounting::Upright) {
            // x up, z laterally outward (world -y), y backward.
            const Matrix3d S = tr.thigh_orientation[0].toRotationMatrix();
            EXPECT_GT(S.col(0).z(), std::cos(5 * kRadPerDeg));
            EXPECT_GT(-S.col(2).y(), std::cos(5 * kRadPerDeg));
            EXPECT_GT(-S.col(1).x(), std::cos(5 * kRadPerDeg));
        }
        // The recordings are the mirrored left ones.
        for (std::size_t k = 0; k < tr.time_s.size(); k += 97) {
            ASSERT_LT((r.shank.gyr_rad_s[k] + Q * l.shank.gyr_rad_s[k]).norm(), 1e-9);
            ASSERT_LT((r.thigh.acc_m_s2[k] - Q * l.thigh.acc_m_s2[k]).norm(), 1e-9);
        }
    }
}

// Sensor errors: the constants in the truth explain the measurement up to white noise of the
// configured density (per-sample std density * sqrt(rate / 2), at two rates); and the integral of
// the j-projected gyroscopes, corrected with the truth's constants, follows the truth angle
// within what the remaining noise explains, even with soft tissue, jitter and variability on.
TEST(SimulateRealism, SensorErrorsHaveTheConfiguredStatisticsAndTruthStaysConsistent) {
    for (double rate : {40.0, 200.0}) {
        SCOPED_TRACE(rate);
        SimConfig e = SimConfig::realistic();
        e.duration_s = 30.0;
        e.rate_hz = rate;
        e.mounting = SimMounting::Random;
        const SimRealism m = e.realism;
        e.realism.tissue_displacement_m = e.realism.tissue_rotation_rad = e.realism.sample_jitter_s = 0.0;
        e.realism.stride_time_cv = e.realism.knee_amplitude_cv = 0.0;
        SimConfig clean = noise_free(SimMotion::Walking, SimMounting::Random, 30.0, rate);
        const SimResult s = simulate(e), c = simulate(clean);
        for (int i = 0; i < 2; ++i) {
            const auto& sr = i == 0 ? s.thigh : s.shank;
            const auto& cr = i == 0 ? c.thigh : c.shank;
            const Matrix3d& Cg = i == 0 ? s.truth.thigh_gyr_sensitivity : s.truth.shank_gyr_sensitivity;
            const Matrix3d& Ca = i == 0 ? s.truth.thigh_acc_sensitivity : s.truth.shank_acc_sensitivity;
            const Vector3d& bg = i == 0 ? s.truth.thigh_gyr_bias_rad_s : s.truth.shank_gyr_bias_rad_s;
            const Vector3d& ba = i == 0 ? s.truth.thigh_acc_bias_m_s2 : s.truth.shank_acc_bias_m_s2;
            EXPECT_GT((Cg - Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-4);
            EXPECT_LT((Cg - Matrix3d::Identity()).cwiseAbs().maxCoeff(), 5 * 0.002);
            EXPECT_LT((Ca - Matrix3d::Identity()).cwiseAbs().maxCoeff(), 5 * 0.002);
            EXPECT_GT(bg.norm(), 1e-4);
            EXPECT_LT(bg.cwiseAbs().maxCoeff(), 4 * 0.5 * kRadPerDeg);
            EXPECT_LT(ba.cwiseAbs().maxCoeff(), 4 * 0.05);
            double sg = 0, sa = 0;
            const std::size_t n = sr.size();
            for (std::size_t k = 0; k < n; ++k) {
                sg += (sr.gyr_rad_s[k] - Cg * cr.gyr_rad_s[k] - bg).squaredNorm();
                sa += (sr.acc_m_s2[k] - Ca * cr.acc_m_s2[k] - ba).squaredNorm();
            }
            // 3n values: the std within ~5 % (sampling, plus the tiny in-run biases).
            const double white_g = m.gyr_noise_density_rad_s_sqrt_hz * std::sqrt(rate / 2);
            const double white_a = m.acc_noise_density_m_s2_sqrt_hz * std::sqrt(rate / 2);
            EXPECT_NEAR(std::sqrt(sg / (3.0 * n)), white_g, 0.05 * white_g);
            EXPECT_NEAR(std::sqrt(sa / (3.0 * n)), white_a, 0.06 * white_a);
        }
    }
    // Everything on (and once without the wobble), right leg, 100 Hz, 30 s.
    for (bool tissue : {false, true}) {
        SCOPED_TRACE(tissue ? "with soft tissue" : "without soft tissue");
        SimConfig all = SimConfig::realistic();
        all.duration_s = 30.0;
        all.side = SimSide::Right;
        all.mounting = SimMounting::Random;
        if (!tissue) all.realism.tissue_displacement_m = all.realism.tissue_rotation_rad = 0.0;
        const SimResult s = simulate(all);
        const auto& tr = s.truth;
        const double dt = 1.0 / all.rate_hz;
        auto rate_of = [&](std::size_t k, bool corrected) {
            const Vector3d g1 = corrected ? Vector3d(tr.thigh_gyr_sensitivity.inverse() * (s.thigh.gyr_rad_s[k] - tr.thigh_gyr_bias_rad_s))
                                          : s.thigh.gyr_rad_s[k];
            const Vector3d g2 = corrected ? Vector3d(tr.shank_gyr_sensitivity.inverse() * (s.shank.gyr_rad_s[k] - tr.shank_gyr_bias_rad_s))
                                          : s.shank.gyr_rad_s[k];
            return g1.dot(tr.j_thigh) - g2.dot(tr.j_shank);
        };
        double worst = 0.0, raw_end = 0.0, integral = 0.0, raw = 0.0;
        for (std::size_t k = 0; k + 1 < tr.time_s.size(); ++k) {
            integral += 0.5 * (rate_of(k, true) + rate_of(k + 1, true)) * dt;
            raw += 0.5 * (rate_of(k, false) + rate_of(k + 1, false)) * dt;
            const double truth_change = tr.knee_flexion_rad[k + 1] - tr.knee_flexion_rad[0];
            worst = std::max(worst, std::abs(integral - truth_change));
            raw_end = raw - truth_change;
        }
        // What remains: white noise (density * sqrt(T/2) per sensor, 0.04 deg), the in-run bias
        // (10 deg/h over 30 s, 0.1 deg), and the jitter's random walk, sum of dt * jitter * the
        // flexion's angular acceleration (~0.01 s * sqrt(3000) * 0.5 ms * ~70 rad/s^2 = 1.1 deg
        // std). The wobble adds its transients (~2 deg) and, per heel strike, the small part of
        // the segment's rate that the tilted sensor sees off its rest axis (~0.1 deg, each stride).
        EXPECT_LT(worst / kRadPerDeg, tissue ? 4.0 : 1.5) << "deg";
        EXPECT_GT(std::abs(raw_end) / kRadPerDeg, 10.0) << "deg: the turn-on biases alone would drift this far";
    }
}

TEST(SimulateRealism, JitterTakesSamplesOffTheirNominalTimes) {
    SimConfig on = noise_free(SimMotion::Walking, SimMounting::Upright, 12.0, 100.0);
    on.realism.sample_jitter_s = 0.5e-3;
    SimConfig off = on;
    off.realism = {};
    const SimResult j = simulate(on), c = simulate(off);
    const auto& tr = j.truth;
    EXPECT_EQ(j.thigh.counter, c.thigh.counter) << "counters stay nominal";
    EXPECT_EQ(tr.time_s, c.truth.time_s);
    EXPECT_EQ(tr.knee_flexion_rad, c.truth.knee_flexion_rad);
    double s2 = 0, worst = 0, diff2 = 0, resid2 = 0;
    const double dt = 0.01;
    for (std::size_t k = 2; k + 2 < tr.time_s.size(); ++k) {
        const double d = tr.shank_sample_time_s[k] - tr.time_s[k];
        s2 += d * d;
        worst = std::max(worst, std::abs(d));
        // First order: gyr(t + d) = gyr(t) + d * dgyr/dt.
        const Vector3d diff = j.shank.gyr_rad_s[k] - c.shank.gyr_rad_s[k];
        const Vector3d pred = d * derivative(c.shank.gyr_rad_s, k, dt);
        diff2 += diff.squaredNorm();
        resid2 += (diff - pred).squaredNorm();
    }
    const double n = static_cast<double>(tr.time_s.size() - 4);
    EXPECT_NEAR(std::sqrt(s2 / n), 0.5e-3, 0.05e-3);
    EXPECT_LE(worst, 0.4 * dt + 1e-12);
    EXPECT_GT(std::sqrt(diff2 / n), 1e-4) << "rad/s: the jitter shows";
    EXPECT_LT(std::sqrt(resid2 / diff2), 0.1) << "the sample is the signal at t + jitter";
    EXPECT_NE(tr.thigh_sample_time_s, tr.shank_sample_time_s) << "each sensor its own clock";
}

TEST(SimulateRealism, WalkingVariabilityVariesStridesAndKeepsTheRateIdentity) {
    const double rate = 400.0, dt = 1.0 / rate;
    SimConfig v = noise_free(SimMotion::Walking, SimMounting::Random, 40.0, rate);
    v.realism.stride_time_cv = 0.03;
    v.realism.knee_amplitude_cv = 0.05;
    const SimResult s = simulate(v);
    const auto& tr = s.truth;
    std::vector<double> strides, peaks;
    for (const auto& st : tr.strides) {
        strides.push_back(st.end_s - st.start_s);
        double peak = 0;
        for (std::size_t k = 0; k < tr.time_s.size(); ++k)
            if (tr.time_s[k] >= st.start_s && tr.time_s[k] < st.end_s) peak = std::max(peak, tr.knee_flexion_rad[k]);
        peaks.push_back(peak);
    }
    ASSERT_GE(strides.size(), 25u);
    auto cv = [](const std::vector<double>& x) {
        double m = 0, s = 0;
        for (double v : x) m += v / x.size();
        for (double v : x) s += (v - m) * (v - m) / (x.size() - 1);
        return std::pair{m, std::sqrt(s) / m};
    };
    const auto [mean_stride, cv_stride] = cv(strides);
    const auto [mean_peak, cv_peak] = cv(peaks);
    EXPECT_NEAR(mean_stride, 1.1, 0.03);
    EXPECT_GT(cv_stride, 0.01);
    EXPECT_LT(cv_stride, 0.06);
    EXPECT_GT(cv_peak, 0.015);
    EXPECT_LT(cv_peak, 0.1);
    // Heel strikes are where the knee curve starts again: flexion near its contact value (4 deg).
    for (double h : tr.heel_strike_s) {
        const auto k = static_cast<std::size_t>(std::llround(h * rate));
        if (k < tr.time_s.size()) EXPECT_NEAR(tr.knee_flexion_rad[k] / kRadPerDeg, 4.0, 1.0) << h;
    }
    double worst = 0.0;
    for (std::size_t k = 2; k + 2 < tr.time_s.size(); ++k)
        worst = std::max(worst, std::abs(derivative(tr.knee_flexion_rad, k, dt) -
                                         (s.thigh.gyr_rad_s[k].dot(tr.j_thigh) - s.shank.gyr_rad_s[k].dot(tr.j_shank))));
    EXPECT_LT(worst, 1e-3);
}

TEST(SimulateRealism, TruthJsonNamesTheSideAndTheRealism) {
    SimConfig c = SimConfig::realistic();
    c.duration_s = 3.0;
    c.side = SimSide::Right;
    const kneeimu::test::TempDir tmp("sim");
    const std::string prefix = tmp.p("r");
    kneeimu::write_simulation(simulate(c), prefix);
    std::ifstream in(prefix + "_truth.json");
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j.at("side"), "right");
    EXPECT_NEAR(j.at("realism").at("gyr_noise_density_rad_s_sqrt_hz").get<double>(), 0.01 * kRadPerDeg, 1e-12);
    EXPECT_NE(j.at("conventions").get<std::string>().find("right leg"), std::string::npos);
}

TEST(SimulateRealism, RejectsBadRealismAndDefaultsAreOff) {
    const SimRealism none;
    EXPECT_EQ(none.gyr_noise_density_rad_s_sqrt_hz + none.tissue_rotation_rad + none.sample_jitter_s +
                  none.stride_time_cv + none.gyr_scale_error,
              0.0);
    auto bad = [](auto f) {
        SimConfig c;
        c.duration_s = 3;
        f(c);
        EXPECT_THROW(simulate(c), kneeimu::Error);
    };
    bad([](SimConfig& c) { c.realism.acc_noise_density_m_s2_sqrt_hz = -1; });
    bad([](SimConfig& c) { c.realism.tissue_freq_lo_hz = 20, c.realism.tissue_freq_hi_hz = 10; });
    bad([](SimConfig& c) { c.realism.tissue_decay_s = 0; });
    bad([](SimConfig& c) { c.realism.stride_time_cv = 0.5; });
    bad([](SimConfig& c) { c.realism.sample_jitter_s = NAN; });
}

}  // namespace realism
