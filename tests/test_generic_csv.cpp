// The generic CSV reader's refusals that used to be wrong answers without a word: a --columns
// mapping that names one column for two keys or one key twice.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"
#include "support/command.hpp"
#include "support/sim_cases.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;

namespace {

constexpr const char* kColumns = "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";

class GenericCsv : public test::TempDirTest {
protected:
    std::string file(const std::string& name, const std::string& content) const {
        std::ofstream(p(name), std::ios::binary) << content;
        return p(name);
    }
    /// `rec` as a generic CSV `t,ax,ay,az,gx,gy,gz`, the time column in units of `unit_s` seconds.
    std::string csv(const std::string& name, const ImuRecording& rec, double unit_s) const {
        std::string s = "t,ax,ay,az,gx,gy,gz\n";
        for (std::size_t i = 0; i < rec.size(); ++i) {
            const auto& a = rec.acc_m_s2[i];
            const auto& g = rec.gyr_rad_s[i];
            s += fmt::format("{:.6f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n",
                             double(rec.counter[i] - rec.counter[0]) / rec.rate_hz / unit_s, a[0], a[1], a[2], g[0],
                             g[1], g[2]);
        }
        return file(name, s);
    }
    /// A simulated calibration recording (100 Hz) of thigh and shank as generic CSVs.
    void sim_csv(const std::string& prefix, double unit_s) const {
        const SimResult sim = simulate(test::sim_config(SimMotion::Calibration, 12.0, SimMounting::Upright, 3, 4));
        csv(prefix + "_thigh.csv", sim.thigh, unit_s);
        csv(prefix + "_shank.csv", sim.shank, unit_s);
    }
    static test::CommandResult cli(const std::string& args) {
        return test::run_cli_split(args, {.stdin_data = {}, .timeout_s = 120.0});
    }
};

/// The one line `kneeimu: error: WHERE: ...` (exit 1, nothing on stdout): its text after "WHERE: ",
/// or a failure naming what was printed.
std::string error_line(const test::CommandResult& r, const std::string& where) {
    EXPECT_EQ(r.status, 1) << r.out << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    const std::string head = "kneeimu: error: " + where + ": ";
    EXPECT_EQ(r.err.rfind(head, 0), 0u) << r.err;
    return r.err.rfind(head, 0) == 0 ? r.err.substr(head.size()) : r.err;
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string error_of(const std::function<void()>& fn) {
    try {
        fn();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace

// ---- A: --columns ------------------------------------------------------------------------------

TEST_F(GenericCsv, OneColumnForTwoAxesIsRefused) {
    sim_csv("cal", 1.0);
    const std::string in = "--thigh " + p("cal_thigh.csv") + " --shank " + p("cal_shank.csv");
    const std::string bad = "time=t,acc_x=ax,acc_y=ax,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
    // Before: read as if ay were ax (33 deg RMSE on a probe's walk, exit 0). (`info --json` also puts the
    // error into its JSON on stdout: the plain form here.)
    for (const std::string& cmd : {"info " + p("cal_thigh.csv"), "calibrate " + in + " -o " + p("c.json")}) {
        const auto r = cli(cmd + " --columns " + bad);
        EXPECT_EQ(error_line(r, "--columns"), "acc_x and acc_y both name column 'ax': each key needs a column of its own\n")
            << cmd;
    }
    EXPECT_FALSE(fs::exists(p("c.json")));
    // Header names are matched ignoring case, so AX is the same column; time and counter too.
    ReadOptions o;
    o.columns = "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z= AX ";
    EXPECT_EQ(error_of([&] { read_imu(p("cal_thigh.csv"), o); }),
              "--columns: acc_x ('ax') and gyr_z ('AX') name the same column (column names are matched ignoring "
              "case): each key needs a column of its own");
    o.columns = std::string(kColumns) + ",counter=t";
    EXPECT_EQ(error_of([&] { read_imu(p("cal_thigh.csv"), o); }),
              "--columns: time and counter both name column 't': each key needs a column of its own");
}

TEST_F(GenericCsv, KeyGivenTwiceIsRefused) {
    sim_csv("cal", 1.0);
    // Before: the last one won silently (here the time from column ax).
    const auto r = cli("info " + p("cal_thigh.csv") + " --columns " + kColumns + ",time=ax");
    EXPECT_EQ(error_line(r, "--columns"), "time is given twice ('t' and 'ax'): give each key once\n");
    ReadOptions o;
    o.columns = "time=t,acc_x=ax,ACC_X=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";  // keys ignore case
    EXPECT_EQ(error_of([&] { read_imu(p("cal_thigh.csv"), o); }),
              "--columns: acc_x is given twice ('ax' and 'ax'): give each key once");
}

TEST_F(GenericCsv, AngleRefusesADuplicateMappingAndWritesNothing) {
    sim_csv("cal", 1.0);
    const std::string in = "--thigh " + p("cal_thigh.csv") + " --shank " + p("cal_shank.csv");
    ASSERT_EQ(cli("calibrate " + in + " --columns " + kColumns + " -o " + p("c.json")).status, 0);
    const auto r = cli("angle --calibration " + p("c.json") + " " + in +
                       " --columns time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gx,gyr_z=gz -o " + p("a.csv"));
    EXPECT_EQ(error_line(r, "--columns"), "gyr_x and gyr_y both name column 'gx': each key needs a column of its own\n");
    EXPECT_FALSE(fs::exists(p("a.csv")));
    // The valid mapping still gives angles.
    EXPECT_EQ(cli("angle --calibration " + p("c.json") + " " + in + " --columns " + kColumns + " -o " + p("a.csv")).status,
              0);
    EXPECT_TRUE(fs::exists(p("a.csv")));
}
