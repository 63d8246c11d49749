// The segments' inclination filter (issue 13.2) and the knee angle it gives.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Geometry>

#include "kneeimu/angle.hpp"
#include "kneeimu/inclination.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

// A sensor turning at a constant rate about a horizontal axis, its accelerometer reading gravity
// only: "up" follows the truth (gyroscope) and does not drift (accelerometer), from any start.
TEST(InclinationFilter, FollowsARotatingSensor) {
    const double rate = 100.0, w = 0.8;  // rad/s about sensor x
    InclinationFilter f(rate);
    double worst_deg = 0;
    for (int k = 0; k < 3000; ++k) {
        const double t = k / rate;
        // World up seen from a frame turned by w t about x.
        const Eigen::Vector3d up_true = Eigen::AngleAxisd(-w * t, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ();
        const Eigen::Vector3d& up = f.update(Eigen::Vector3d(w, 0, 0), kNominalGravity_m_s2 * up_true);
        if (k > 10) worst_deg = std::max(worst_deg, std::acos(std::clamp(up.dot(up_true), -1.0, 1.0)) * kDegPerRad);
    }
    EXPECT_LT(worst_deg, 0.5);
}

// A gyroscope bias the filter does not know: the accelerometer bounds the tilt it leaves to about
// bias x tau, instead of the bias' integral.
TEST(InclinationFilter, BoundsTheDriftOfAGyroscopeBias) {
    const double rate = 100.0, bias = 0.01;  // rad/s
    InclinationParams p;
    InclinationFilter f(rate, p);
    Eigen::Vector3d up;
    for (int k = 0; k < 6000; ++k) up = f.update(Eigen::Vector3d(bias, 0, 0), Eigen::Vector3d(0, 0, kNominalGravity_m_s2));
    const double tilt_rad = std::acos(std::clamp(up.z(), -1.0, 1.0));
    EXPECT_NEAR(tilt_rad, bias * p.acc_time_constant_s, 0.1 * bias * p.acc_time_constant_s);
    EXPECT_LT(tilt_rad, 0.1 * bias * 60.0);  // far below the 60 s integral
}

// The knee angle from the two inclinations in a slow motion (sit-to-stand, realistic sensors and
// soft tissue): within a degree of the truth (bench_accuracy --methods: 0.16 deg median).
TEST(InclinationCorrection, SitToStand) {
    for (std::uint64_t seed : {1, 2}) {
        const SimResult cs = simulate(realistic_sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, seed, 10 + seed));
        const SimResult ts = simulate(realistic_sim_config(SimMotion::SitToStand, 30.0, SimMounting::Random, seed, 20 + seed));
        const Calibration cal = calibrate(aligned(cs));
        const AlignedSegment seg = aligned(ts);
        KneeAngleParams p;
        p.correction = AngleCorrection::Inclination;
        const auto a = estimate_angles(seg, cal, p);
        double se = 0, mean_e = 0;
        std::vector<double> e;
        for (std::size_t k = 0; k < a.size(); ++k) {
            const auto idx = static_cast<std::size_t>(std::llround(seg.time_s(k) * seg.rate_hz));
            e.push_back((a[k].fused_rad - ts.truth.knee_flexion_rad.at(idx)) * kDegPerRad);
            mean_e += e.back() / static_cast<double>(a.size());
            ASSERT_TRUE(std::isfinite(a[k].incl_rad) || k < 2) << k;
        }
        for (double x : e) se += (x - mean_e) * (x - mean_e);
        EXPECT_LT(std::sqrt(se / static_cast<double>(e.size())), 1.0) << seed;
    }
}
