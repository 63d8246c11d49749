// Olsson's axis fit is the module libkneeimu_olsson.so (docs/modules.md), the one fit that uses
// Ceres; no command line option asks for it, so it is tested through the library: a missing module
// is an error naming the recording, the module and where it was looked for; found, it fits.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/simulate.hpp"
#include "support/sim_cases.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;

namespace {

CalibrationOptions olsson() {
    CalibrationOptions o;
    o.axis_method = AxisMethod::Olsson;
    return o;
}

class OlssonModule : public test::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        const SimResult s = simulate(test::sim_config(SimMotion::Calibration, 15.0, SimMounting::Random, 3, 1));
        seg = align(s.thigh, s.shank).front();
    }
    void TearDown() override {
        ::unsetenv("KNEEIMU_MODULE_DIR");
        TempDirTest::TearDown();
    }
    AlignedSegment seg;
};

}  // namespace

TEST_F(OlssonModule, MissingModuleNamesTheRecording) {
    fs::create_directories(p("none"));
    ::setenv("KNEEIMU_MODULE_DIR", p("none").c_str(), 1);
    try {
        calibrate(seg, olsson(), {"cal_thigh.txt", "cal_shank.txt"});
        FAIL() << "calibrated without libkneeimu_olsson.so";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()), "cal_thigh.txt: Olsson's axis fit needs kneeimu's module libkneeimu_olsson.so, "
                                         "which is in none of " + p("none") + " (see KNEEIMU_MODULE_DIR)");
    }
    // The default fits need no module.
    EXPECT_EQ(calibrate(seg, {}, {"cal_thigh.txt"}).quality.axis_method, AxisMethod::Hinge);
}

TEST_F(OlssonModule, FoundInTheBuildTree) {
    const Calibration c = calibrate(seg, olsson());
    EXPECT_EQ(c.quality.axis_method, AxisMethod::Olsson);
    EXPECT_EQ(c.quality.verdict, CalibrationVerdict::Good);
}
