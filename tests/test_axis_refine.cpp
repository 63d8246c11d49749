// Axes from the relative orientation integrated from both gyroscopes (axis_refine.hpp, issue 13).
#include <gtest/gtest.h>

#include <algorithm>

#include "kneeimu/angle.hpp"
#include "kneeimu/axis_refine.hpp"
#include "kneeimu/error.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

// A rigid hinge walking (no soft tissue), calibrated from the walk itself: the relative rotation
// is about the true axis in both frames, so the heading search finds it (measured 0.2-0.4 deg off,
// the strapdown's drift), and the relative rate is all about it (share 0.9999-1).
TEST(AxisRefine, RelativeOrientationFindsARigidHingesAxes) {
    for (std::uint64_t seed : {1, 2, 3}) {
        const SimResult ts = simulate(sim_config(SimMotion::Walking, 20.0, SimMounting::Random, seed, 40 + seed));
        const AlignedSegment seg = aligned(ts);
        const Calibration base = calibrate(seg);
        const RelativeAxisFit f = fit_relative_orientation_axes(seg, base);
        Calibration c = base;
        c.j_thigh = f.j_thigh, c.j_shank = f.j_shank;
        EXPECT_LT(sign_free_axis_error_deg(c, ts), 1.0) << "seed " << seed;
        EXPECT_GT(f.hinge_fraction, 0.99) << "seed " << seed;
        // The signs are base's: flexion positive, the relative sign the accelerations decided.
        EXPECT_GT(f.j_thigh.dot(base.j_thigh), 0.0);
        EXPECT_GT(f.j_shank.dot(base.j_shank), 0.0);
    }
}

// With soft tissue and MTw-like sensor errors the relative rate is no perfect hinge any more, but
// the axes stay within 2.1 deg of the truth on these seeds (the default's: 1.7-4.4) and the angle
// errs 1.1-3.6 deg offset-removed, as the default's does on them (1.1-3.5); the grid is in
// bench_accuracy --methods.
TEST(AxisRefine, RelativeOrientationUnderARealisticWalk) {
    for (std::uint64_t seed : {1, 2, 3}) {
        const SimResult ts = simulate(realistic_sim_config(SimMotion::Walking, 20.0, SimMounting::Random, seed, 50 + seed));
        const AlignedSegment seg = aligned(ts);
        CalibrationOptions o;
        o.force = true;
        const Calibration c = calibrate_relative_orientation(seg, o);
        auto err = [&](const Calibration& cc) {
            std::vector<double> e;
            const auto a = estimate_angles(seg, cc);
            for (std::size_t k = 0; k < a.size(); ++k) {
                if (seg.time_s(k) < 3.0) continue;
                const auto idx = static_cast<std::size_t>(std::llround(seg.time_s(k) * seg.rate_hz));
                e.push_back(wrap_pi(a[k].fused_rad - ts.truth.knee_flexion_rad.at(idx)) * kDegPerRad);
            }
            return e;
        };
        EXPECT_LT(sign_free_axis_error_deg(c, ts), 3.0) << "seed " << seed;
        EXPECT_LT(offset_removed_rms(err(c)), 4.0) << "seed " << seed;
    }
}

// The base's own axes (given with the other signs) and positions give back its axes and its zero
// (calibrate's includes the rotation terms of the zero period's gyroscope noise: 0.07 deg here).
TEST(AxisRefine, CalibrationWithItsOwnAxesIsUnchanged) {
    const SimResult cs = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 4, 14));
    const AlignedSegment seg = aligned(cs);
    const Calibration base = calibrate(seg);
    const Calibration c = calibration_with_axes(seg, base, -base.j_thigh, -base.j_shank, base.o_thigh_m, base.o_shank_m);
    EXPECT_NEAR(c.zero_offset_rad, base.zero_offset_rad, 0.2 * kRadPerDeg);
    EXPECT_LT(axis_error_deg(c.j_thigh, base.j_thigh), 1e-9);  // the signs nearest base's
    EXPECT_LT(axis_error_deg(c.j_shank, base.j_shank), 1e-9);
    EXPECT_LT((c.o_thigh_m - base.o_thigh_m).norm(), 1e-9);
}

// No motion after the zero pose: an error, not axes made up from noise.
TEST(AxisRefine, RefusesWithoutMotion) {
    const SimResult cs = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 5, 15));
    AlignedSegment seg = aligned(cs);
    const Calibration base = calibrate(seg);
    for (auto* v : {&seg.thigh_gyr_rad_s, &seg.shank_gyr_rad_s}) std::fill(v->begin(), v->end(), Eigen::Vector3d::Zero());
    EXPECT_THROW(fit_relative_orientation_axes(seg, base), Error);
}
