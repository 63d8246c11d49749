// The axis methods beside Seel's hinge fit (issue 13.1): Olsson et al. 2020 and McGrath et al. 2018.
#include <gtest/gtest.h>

#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "sim_pipeline.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

namespace {

double axis_err(const Calibration& c, const SimResult& s) { return sign_free_axis_error_deg(c, s); }

Calibration with(AxisMethod m, const AlignedSegment& seg) {
    CalibrationOptions o;
    o.axis_method = m;
    return calibrate(seg, o);
}

}  // namespace

TEST(AxisMethodNames, RoundTrip) {
    for (AxisMethod m : {AxisMethod::Auto, AxisMethod::Hinge, AxisMethod::Level, AxisMethod::Olsson, AxisMethod::Pca}) {
        EXPECT_EQ(axis_method_from_string(to_string(m)), m);
    }
    EXPECT_FALSE(axis_method_from_string("Hinge").has_value());
    for (CalibrationVerdict v : {CalibrationVerdict::Good, CalibrationVerdict::Poor}) {
        EXPECT_EQ(verdict_from_string(to_string(v)), v);
    }
    EXPECT_EQ(to_string(CalibrationVerdict::Good), "good");
    EXPECT_FALSE(verdict_from_string("fine").has_value());
}

// Olsson on a realistic calibration recording (MTw-like errors, soft tissue) of any mounting:
// the axes within a degree of the truth, and the relative sign right.
TEST(OlssonAxes, RealisticCalibrationRecording) {
    for (std::uint64_t seed : {1, 2, 3}) {
        const SimResult s = simulate(realistic_sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, seed, 50 + seed));
        const Calibration c = with(AxisMethod::Olsson, aligned(s));
        EXPECT_EQ(c.quality.axis_method, AxisMethod::Olsson);
        EXPECT_LT(axis_err(c, s), 1.0) << seed;
        EXPECT_LT(axis_error_deg(c.j_thigh, s.truth.j_thigh), 90.0) << seed;
        EXPECT_LT(axis_error_deg(c.j_shank, s.truth.j_shank), 90.0) << seed;
    }
}

// The fit itself: from a start 40 deg off, the accelerometer term alone decides the relative sign.
TEST(OlssonAxes, FitFromAFarStart) {
    const SimResult s = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 7, 8));
    const AlignedSegment seg = aligned(s);
    AxisFit start;
    start.j1 = (s.truth.j_thigh + 0.8 * s.truth.j_thigh.unitOrthogonal()).normalized();
    start.j2 = -s.truth.j_shank;  // wrong relative sign
    const AxisFit f = fit_olsson_axes(seg.thigh_gyr_rad_s, seg.shank_gyr_rad_s, seg.thigh_acc_m_s2, seg.shank_acc_m_s2,
                                      seg.rate_hz, start);
    const double s1 = f.j1.dot(s.truth.j_thigh), s2 = f.j2.dot(s.truth.j_shank);
    EXPECT_GT(std::abs(s1), std::cos(0.5 * kRadPerDeg));
    EXPECT_GT(std::abs(s2), std::cos(0.5 * kRadPerDeg));
    EXPECT_GT(s1 * s2, 0.0) << "relative sign from the accelerometer term";
}

// PCA: where one axis carries most of a segment's rotation (gait's flexion), it is that axis,
// whatever the other axes' smaller rotations. (The simulated walk is not such a motion: its thigh
// and shank turn 13-15 deg off the knee axis in their principal directions, see docs/accuracy.md.)
TEST(PcaAxes, DominantRotationAxis) {
    const Eigen::Vector3d j1 = Eigen::Vector3d(0.3, -0.8, 0.5).normalized(), j2 = Eigen::Vector3d(-0.1, 0.2, 0.97).normalized();
    std::vector<Eigen::Vector3d> g1, g2;
    for (int k = 0; k < 2000; ++k) {
        const double t = 0.01 * k;
        const Eigen::Vector3d other1 = j1.unitOrthogonal(), other2 = j2.unitOrthogonal();
        g1.push_back(3.0 * std::sin(6.0 * t) * j1 + 0.5 * std::sin(11.0 * t) * other1 + 0.3 * std::cos(3.0 * t) * j1.cross(other1));
        g2.push_back(5.0 * std::sin(6.0 * t + 1.0) * j2 + 0.6 * std::cos(9.0 * t) * other2);
    }
    const AxisFit f = fit_pca_axes(g1, g2);
    EXPECT_GT(std::abs(f.j1.dot(j1)), std::cos(0.5 * kRadPerDeg));
    EXPECT_GT(std::abs(f.j2.dot(j2)), std::cos(0.5 * kRadPerDeg));
    EXPECT_LT(f.j1_sd_deg, 1.0);
}
