// The generic CSV reader's refusals that used to be wrong answers without a word: a --columns
// mapping that names one column for two keys or one key twice, and a sample rate outside
// [kMinSampleRateHz, kMaxSampleRateHz] (a time column in milliseconds read as seconds: 0.1 Hz,
// angles of tens of thousands of degrees), also from the other formats' own files.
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
    // --columns is the command line's (a UsageError, exit 2), the rest the file's.
    EXPECT_EQ(r.status, where == "--columns" ? 2 : 1) << r.out << r.err;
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

// ---- B: the sample rate from the time column -----------------------------------------------------

TEST_F(GenericCsv, MillisecondsReadAsSecondsAreRefused) {
    sim_csv("ms", 1e-3);
    const std::string f = p("ms_thigh.csv");
    // Before: a 0.1 Hz recording (a note that the rates differ, then angles of tens of thousands of degrees).
    auto r = cli("info " + f + " --columns " + kColumns);
    EXPECT_EQ(error_line(r, f),
              "sample rate 0.1 Hz from its time column is outside [1, 10000] Hz: the time column was read in seconds "
              "(--time-unit s, the default); if it is in milliseconds, give --time-unit ms (then 100 Hz); or leave "
              "time= out of --columns and give --rate HZ\n");
    // calibrate writes nothing.
    r = cli("calibrate --thigh " + f + " --shank " + p("ms_shank.csv") + " --columns " + kColumns + " -o " + p("c.json"));
    EXPECT_TRUE(has(error_line(r, f), "--time-unit ms")) << r.err;
    EXPECT_FALSE(fs::exists(p("c.json")));
    // With the unit it reads at 100 Hz.
    r = cli("calibrate --thigh " + f + " --shank " + p("ms_shank.csv") + " --columns " + kColumns +
            " --time-unit ms -o " + p("c.json"));
    EXPECT_EQ(r.status, 0) << r.err;
    ReadOptions o;
    o.columns = kColumns;
    o.time_unit = "ms";
    EXPECT_NEAR(read_imu(f, o).rate_hz, 100.0, 1e-6);
}

TEST_F(GenericCsv, MicrosecondsReadAsSecondsOrMillisecondsAreRefused) {
    sim_csv("us", 1e-6);
    const std::string f = p("us_thigh.csv");
    auto r = cli("info " + f + " --columns " + kColumns);
    EXPECT_EQ(error_line(r, f),
              "sample rate 0.0001 Hz from its time column is outside [1, 10000] Hz: the time column was read in "
              "seconds (--time-unit s, the default); if it is in microseconds, give --time-unit us (then 100 Hz); "
              "or leave time= out of --columns and give --rate HZ\n");
    r = cli("info " + f + " --columns " + kColumns + " --time-unit ms");
    EXPECT_TRUE(has(error_line(r, f), "sample rate 0.1 Hz from its time column is outside [1, 10000] Hz: the time "
                                      "column was read in milliseconds (--time-unit ms); if it is in microseconds, "
                                      "give --time-unit us (then 100 Hz)"))
        << r.err;
    EXPECT_EQ(cli("info " + f + " --columns " + kColumns + " --time-unit us").status, 0);
}

// The upper side (kMaxSampleRateHz was there; the message now names the likely unit).
TEST_F(GenericCsv, SecondsReadAsMillisecondsAreRefusedNamingTheUnit) {
    sim_csv("s", 1.0);
    const std::string f = p("s_thigh.csv");
    const auto r = cli("info " + f + " --columns " + kColumns + " --time-unit ms");
    EXPECT_EQ(error_line(r, f),
              "sample rate 100000 Hz from its time column is outside [1, 10000] Hz: the time column was read in "
              "milliseconds (--time-unit ms); if it is in seconds, give --time-unit s (then 100 Hz); or leave time= "
              "out of --columns and give --rate HZ\n");
}

TEST_F(GenericCsv, RateBoundsAreInclusiveAndAmbiguousUnitsAreAllNamed) {
    // One row a second: 1 Hz, the lowest rate read.
    std::string s = "t,ax,ay,az,gx,gy,gz\n";
    for (int i = 0; i < 5; ++i) s += fmt::format("{},0,0,9.81,0,0,0\n", i);
    ReadOptions o;
    o.columns = kColumns;
    EXPECT_DOUBLE_EQ(read_imu(file("one_hz.csv", s), o).rate_hz, 1.0);
    // 200 time units a row: as seconds 0.005 Hz; as ms 5 Hz and as us 5000 Hz, both readable: both named.
    s = "t,ax,ay,az,gx,gy,gz\n";
    for (int i = 0; i < 5; ++i) s += fmt::format("{},0,0,9.81,0,0,0\n", i * 200);
    const std::string msg = error_of([&] { read_imu(file("slow.csv", s), o); });
    EXPECT_TRUE(has(msg, "sample rate 0.005 Hz from its time column is outside [1, 10000] Hz")) << msg;
    EXPECT_TRUE(has(msg, "give --time-unit ms (then 5 Hz); if it is in microseconds, give --time-unit us (then 5000 Hz)"))
        << msg;
    // No unit helps: said so.
    s = "t,ax,ay,az,gx,gy,gz\n0,0,0,9.81,0,0,0\n1e9,0,0,9.81,0,0,0\n";
    const std::string none = error_of([&] { read_imu(file("none.csv", s), o); });
    EXPECT_TRUE(has(none, "no other --time-unit (s, ms, us) gives a rate in that range")) << none;
}

TEST_F(GenericCsv, RateOptionBelowTheFloorIsRefused) {
    std::string s = "ax,ay,az,gx,gy,gz\n";
    for (int i = 0; i < 5; ++i) s += "0,0,9.81,0,0,0\n";
    const std::string f = file("no_time.csv", s);
    const std::string cols = "acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
    // On the command line a usage error (exit 2) before the file is read; the reader's own bound
    // (for library callers) names the file.
    const auto r = cli("info " + f + " --columns " + cols + " --rate 0.5");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(r.err, "kneeimu: error: --rate: 0.5 is outside the plausible range 1..10000 Hz (0: the file's rate)\n");
    ReadOptions o;
    o.columns = cols;
    o.rate_hz = 0.5;
    EXPECT_EQ(error_of([&] { read_imu(f, o); }), f + ": invalid --rate 0.5: give a sample rate in [1, 10000] Hz");
    EXPECT_EQ(cli("info " + f + " --columns " + cols + " --rate 1").status, 0);
}

// ---- B: the other formats' own rates go through the same bound ----------------------------------

TEST_F(GenericCsv, OtherFormatsBelowTheFloorAreRefused) {
    // Xsens text: an Update Rate line, and SampleTimeFine 2 s (20000 ticks) a packet.
    const std::string cols = "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n";
    std::string rows;
    for (int i = 0; i < 5; ++i) rows += fmt::format("{:05d}\t{}\t0\t0\t9.81\t0\t0\t0\n", i + 1, 20000 * i);
    const std::string hdr = file("hdr.txt", "// Update Rate: 0.5Hz\n" + cols + rows);
    auto r = cli("info " + hdr);
    EXPECT_EQ(error_line(r, hdr + ":1"), "sample rate 0.5 Hz from its '// Update Rate' line is outside [1, 10000] Hz: "
                                         "check that this is the right file\n");
    const std::string stf = file("stf.txt", cols + rows);
    r = cli("info " + stf);
    EXPECT_TRUE(has(error_line(r, stf), "sample rate 0.5 Hz from its SampleTimeFine column is outside [1, 10000] Hz"))
        << r.err;
    // Movella DOT CSV: SampleTimeFine in microseconds, 2 s a packet.
    std::string dot = "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n";
    for (int i = 0; i < 5; ++i) dot += fmt::format("{},{},0,0,9.81,0,0,0\n", i + 1, 2000000 * i);
    const std::string d = file("dot.csv", dot);
    EXPECT_TRUE(has(error_of([&] { read_imu(d); }), "sample rate 0.5 Hz from its SampleTimeFine column (microseconds) "
                                                    "is outside [1, 10000] Hz"));
    // APDM CSV: a 'Sample Rate:' line.
    std::string apdm = "Test Name:,t\nSample Rate:,0.5,Hz\n"
                       "Time,A/Acceleration/X,A/Acceleration/Y,A/Acceleration/Z,A/Angular Velocity/X,"
                       "A/Angular Velocity/Y,A/Angular Velocity/Z\n";
    for (int i = 0; i < 5; ++i) apdm += fmt::format("{},0,0,9.81,0,0,0\n", 2 * i);
    const std::string a = file("apdm.csv", apdm);
    EXPECT_TRUE(has(error_of([&] { read_imu(a); }), "sample rate 0.5 Hz from its 'Sample Rate:' line is outside"));
    // At 100 Hz all of them read.
    std::string ok = "// Update Rate: 100.0Hz\n" + cols;
    for (int i = 0; i < 5; ++i) ok += fmt::format("{:05d}\t{}\t0\t0\t9.81\t0\t0\t0\n", i + 1, 100 * i);
    EXPECT_DOUBLE_EQ(read_imu(file("ok.txt", ok)).rate_hz, 100.0);
}
