// kneeimu's modules (issue 16.4, docs/modules.md): the APDM .h5 reader and Olsson's axis fit are
// shared objects loaded on first use. A command that needs neither loads neither HDF5 nor Ceres (the
// default calibration needs no module); a module that cannot be loaded is one line naming the file,
// the module and why; the installed tree (`cmake --install`) finds its modules relative to the
// program, wherever the tree is moved. Olsson's module, which no command loads: test_modules_olsson.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <string>

#include "apdm_h5_writer.hpp"
#include "support/command.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using kneeimu::test::run_shell;

namespace {

class Modules : public kneeimu::test::TempDirTest {
protected:
    /// An APDM .h5 file with two sensors of 50 samples.
    std::string write_h5(const std::string& name) {
        const std::string path = p(name);
        hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
        hid_t s = H5Gcreate2(f, "Sensors", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        kneeimu::test::h5_sensor(s, "1234", "Right Upper Leg", 50, true, 0.5);
        kneeimu::test::h5_sensor(s, "5678", "Right Lower Leg", 50, true, -0.25);
        H5Gclose(s);
        H5Fclose(f);
        return path;
    }
    std::string cal_inputs() const { return "--thigh " + p("cal_thigh.txt") + " --shank " + p("cal_shank.txt"); }
    /// The program under test, with KNEEIMU_MODULE_DIR set to `module_dir` where that is not empty.
    static std::string cli(const std::string& module_dir = "", const std::string& program = KNEEIMU_CLI) {
        return (module_dir.empty() ? "" : "KNEEIMU_MODULE_DIR='" + module_dir + "' ") + "'" + program + "'";
    }
};

/// The one line a command printed, or a failure naming all it printed.
std::string one_line(const kneeimu::test::CommandResult& r) {
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
    return r.err;
}

}  // namespace

// What the dynamic loader maps at start-up: HDF5 and Ceres (and the libraries they bring) only
// through their modules.
TEST_F(Modules, ProgramLinksNeitherHdf5NorCeres) {
    const auto r = run_shell("LD_TRACE_LOADED_OBJECTS=1 " + cli());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("libc.so"), std::string::npos) << r.out;
    for (const char* lib : {"hdf5", "ceres", "cholmod", "gfortran", "curl", "glog"})
        EXPECT_EQ(r.out.find(lib), std::string::npos) << lib << " in\n" << r.out;
}

TEST_F(Modules, H5FileThroughTheModule) {
    const auto r = run_shell(cli() + " info " + write_h5("opal.h5"));
    ASSERT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("Right Upper Leg"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("Right Lower Leg"), std::string::npos) << r.out;
}

TEST_F(Modules, MissingModuleIsOneLine) {
    const std::string h5 = write_h5("opal.h5");
    fs::create_directories(p("none"));
    auto r = run_shell(cli(p("none")) + " info " + h5);
    EXPECT_EQ(r.status, 1);
    const std::string line = one_line(r);
    EXPECT_EQ(line.rfind("kneeimu: error: " + h5 +
                             ": reading an APDM .h5 file needs kneeimu's module libkneeimu_apdm_h5.so, which is in "
                             "none of " + p("none") + " (see KNEEIMU_MODULE_DIR)\n",
                         0),
              0u)
        << line;
}

// Reading text exports, calibrating (the default fits) and applying a saved calibration need no
// module, and calibrating maps none of Ceres' libraries.
TEST_F(Modules, TextCalibrateAndSavedCalibrationNeedNoModule) {
    ASSERT_EQ(run_shell(cli() + " simulate --motion calibration --duration 15 -o " + p("cal")).status, 0);
    fs::create_directories(p("none"));
    auto r = run_shell("LD_DEBUG=files " + cli(p("none")) + " calibrate " + cal_inputs() + " -o " + p("c.json"));
    ASSERT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_NE(r.err.find("generating link map"), std::string::npos) << "LD_DEBUG=files printed nothing: " << r.err;
    for (const char* lib : {"ceres", "cholmod", "gfortran", "glog", "libkneeimu_"})
        EXPECT_EQ(r.err.find(lib), std::string::npos) << lib << " loaded by calibrate";
    r = run_shell(cli(p("none")) + " info " + p("cal_thigh.txt"));
    EXPECT_EQ(r.status, 0) << r.out << r.err;
    r = run_shell(cli(p("none")) + " angle --calibration " + p("c.json") + " " + cal_inputs() + " -o " +
                  p("angles.csv"));
    EXPECT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_TRUE(fs::exists(p("angles.csv")));
}

TEST_F(Modules, ModuleDirAndForeignModule) {
    const std::string h5 = write_h5("opal.h5");
    fs::create_directories(p("mods"));
    fs::copy_file(fs::path(KNEEIMU_MODULE_BUILD_DIR) / "libkneeimu_apdm_h5.so", p("mods/libkneeimu_apdm_h5.so"));
    auto r = run_shell(cli(p("mods")) + " info " + h5);
    EXPECT_EQ(r.status, 0) << r.out << r.err;
    // A shared object without the module's entry point.
    fs::create_directories(p("foreign"));
    fs::copy_file(fs::path(KNEEIMU_MODULE_BUILD_DIR) / "libkneeimu_olsson.so", p("foreign/libkneeimu_apdm_h5.so"));
    r = run_shell(cli(p("foreign")) + " info " + h5);
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(one_line(r).find("is not a kneeimu module (no kneeimu_apdm_h5_module)"), std::string::npos) << r.err;
}

// `cmake --install` to a prefix, the prefix moved: the program finds its modules from its own place
// (never in the build tree).
TEST_F(Modules, InstalledTreeFindsItsModules) {
    const auto inst = run_shell("'" KNEEIMU_CMAKE_COMMAND "' --install '" KNEEIMU_BUILD_DIR "' --prefix " + p("a"));
    ASSERT_EQ(inst.status, 0) << inst.out << inst.err;
    fs::rename(p("a"), p("b"));
    const std::string program = p("b/bin/kneeimu");
    auto r = run_shell(cli("", program) + " info " + write_h5("opal.h5"));
    EXPECT_EQ(r.status, 0) << r.out << r.err;
    ASSERT_EQ(run_shell(cli("", program) + " simulate --motion calibration --duration 15 -o " + p("cal")).status, 0);
    r = run_shell(cli("", program) + " calibrate " + cal_inputs() + " -o " + p("c.json"));
    EXPECT_EQ(r.status, 0) << r.out << r.err;
}

// A module whose own libraries are missing: the dynamic loader's reason, on the one line.
TEST_F(Modules, ModuleWithMissingLibrary) {
    const std::string h5 = write_h5("opal.h5");
    fs::create_directories(p("broken"));
    // The same module, its libhdf5 renamed to one that does not exist (same length, so the file stays valid).
    std::string bytes = kneeimu::test::slurp(fs::path(KNEEIMU_MODULE_BUILD_DIR) / "libkneeimu_apdm_h5.so");
    const std::string lib = "libhdf5_serial.so", gone = "libhdf5_absent.so";
    const auto at = bytes.find(lib);
    ASSERT_NE(at, std::string::npos);
    bytes.replace(at, gone.size(), gone);
    kneeimu::test::write_file(p("broken/libkneeimu_apdm_h5.so"), bytes);
    const auto r = run_shell(cli(p("broken")) + " info " + h5);
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(one_line(r).find("which cannot be loaded: libhdf5_absent.so"), std::string::npos) << r.err;
}
