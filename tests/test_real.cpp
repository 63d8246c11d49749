// Accuracy on a real recording: ../shared/data/neura-walk-left, Xsens Awinda at 100 Hz with the
// Vicon knee angle, calibrated from the trial itself (no separate calibration recording).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/units.hpp"
#include "shared_data.hpp"
#include "support/angle_metrics.hpp"

using namespace kneeimu;

namespace {

const std::string kDir = "data/neura-walk-left/";

using Figures = test::AngleMetrics;

Figures walking_bout_figures(const std::string& shank_file, Calibration* cal_out = nullptr) {
    const auto thigh = read_xsens_text(test::shared_path(kDir + "S02-Trial-Walk-1-000_00B40C45.txt"));
    const auto shank = read_xsens_text(test::shared_path(kDir + shank_file));
    const auto seg = align(thigh, shank).front();
    const Calibration cal = calibrate(seg, {}, {thigh.source, shank.source});
    if (cal_out) *cal_out = cal;
    const auto angles = estimate_angles(seg, cal);
    std::ifstream in(test::shared_path(kDir + "S02-Trial-Walk-1-vicon-left-knee-flexion.csv"));
    std::string line;
    std::getline(in, line);
    std::vector<double> vicon;
    while (std::getline(in, line)) vicon.push_back(std::stod(line.substr(line.find(',') + 1)));
    // Walking bout: frames 1120..2074 (1-based rows of the IMU data = rows of the Vicon file).
    std::vector<double> e, v;
    for (std::size_t frame = 1120; frame <= 2074; ++frame) {
        e.push_back(angles.at(frame - 1).fused_rad * kDegPerRad);
        v.push_back(vicon.at(frame - 1));
    }
    return test::compare(e, v);
}

TEST(RealWalk, CalibratedFromTheTrialMeetsTheAccuracyTarget) {
    KNEEIMU_REQUIRE_SHARED(kDir + "S02-Trial-Walk-1-000_00B40C44.txt");
    Calibration cal;
    const Figures f = walking_bout_figures("S02-Trial-Walk-1-000_00B40C44.txt", &cal);
    RecordProperty("rmse_deg", std::to_string(f.rmse));
    EXPECT_LE(f.rmse_offset_removed, 5.0);
    EXPECT_GE(f.r, 0.95);
    EXPECT_LE(f.rmse, 6.0);
    // Only the samples in motion were used, and the zero came from the standing start.
    EXPECT_LT(cal.quality.samples_used, cal.quality.samples_total / 2);
    EXPECT_LT(cal.quality.zero_start_s, 1.0);
    EXPECT_GT(cal.quality.zero_end_s, 5.0);
    EXPECT_EQ(cal.quality.verdict, CalibrationVerdict::Good);
}

TEST(RealWalk, SecondShankSensorAgrees) {
    // 00B40BA5 sits on the same shank: the method, not one sensor, carries the accuracy.
    KNEEIMU_REQUIRE_SHARED(kDir + "S02-Trial-Walk-1-000_00B40BA5.txt");
    const Figures f = walking_bout_figures("S02-Trial-Walk-1-000_00B40BA5.txt");
    EXPECT_LE(f.rmse_offset_removed, 5.0);
    EXPECT_GE(f.r, 0.95);
}

TEST(RealWalk, PlainHingeFitIsTheThesisBaseline) {
    // The plain gyroscope fit on this trial: what the thesis method gets (about 16 deg RMSE,
    // METHOD-NOTES), so the gain above is measured, not assumed.
    KNEEIMU_REQUIRE_SHARED(kDir + "S02-Trial-Walk-1-000_00B40C44.txt");
    const auto thigh = read_xsens_text(test::shared_path(kDir + "S02-Trial-Walk-1-000_00B40C45.txt"));
    const auto shank = read_xsens_text(test::shared_path(kDir + "S02-Trial-Walk-1-000_00B40C44.txt"));
    const auto seg = align(thigh, shank).front();
    CalibrationOptions o;
    o.axis_method = AxisMethod::Hinge;
    // The motion does not determine the plain fit's axes: fitted to each half of the walk alone
    // they differ by tens of degrees, and it is refused saying so (issue 12).
    try {
        (void)calibrate(seg, o);
        FAIL() << "the plain hinge fit on the real walk was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("between the two halves of the motion"), std::string::npos) << e.what();
    }
    o.force = true;
    const Calibration cal = calibrate(seg, o);
    EXPECT_GT(cal.quality.split_axis_deg, 20.0);
    EXPECT_GT(cal.quality.hinge_tilt_deg, 30.0) << "the plain fit's thigh axis is far from horizontal";
    const Calibration level = calibrate(seg);
    EXPECT_EQ(level.quality.axis_method, AxisMethod::Level);
}

TEST(RealWalk, TwoSensorsOnOneSegmentAreRefused) {
    // 00B40C44 and 00B40BA5 both sit on the shank: a "knee" between them barely bends (a few
    // degrees of skin wobble), yet its hinge fit looks tight. Marked good before the knee range check.
    KNEEIMU_REQUIRE_SHARED(kDir + "S02-Trial-Walk-1-000_00B40BA5.txt");
    const auto a = read_xsens_text(test::shared_path(kDir + "S02-Trial-Walk-1-000_00B40BA5.txt"));
    const auto b = read_xsens_text(test::shared_path(kDir + "S02-Trial-Walk-1-000_00B40C44.txt"));
    for (const bool exchanged : {false, true}) {
        const auto seg = exchanged ? align(b, a).front() : align(a, b).front();
        try {
            calibrate(seg, {}, {"t.txt", "s.txt"});
            FAIL() << "accepted two sensors on one segment (exchanged: " << exchanged << ")";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("the knee bent only"), std::string::npos) << e.what();
        }
    }
}

}  // namespace
