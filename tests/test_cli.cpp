// The command line end to end: simulate -> calibrate -> angle, and its errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "support/command.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

using kneeimu::test::slurp;

// kneeimu ARGS, stdout and stderr merged in order.
kneeimu::test::CommandResult run(const std::string& args) { return kneeimu::test::run_cli(args); }

class Cli : public kneeimu::test::TempDirTest {};

// A command line and a phrase its error must hold.
struct UsageCase {
    std::string args, expect;
};
// Each is a usage error: exit 2, one line "kneeimu: error: ...", holding its phrase.
void expect_usage_errors(const std::vector<UsageCase>& cases) {
    for (const auto& c : cases) {
        const auto r = run(c.args);
        SCOPED_TRACE("kneeimu " + c.args);
        EXPECT_EQ(r.status, 2) << r.out;
        EXPECT_EQ(r.out.rfind("kneeimu: error: ", 0), 0u) << r.out;
        EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
        EXPECT_NE(r.out.find(c.expect), std::string::npos) << r.out;
    }
}

TEST_F(Cli, SimulateCalibrateAngle) {
    ASSERT_EQ(run("simulate --motion calibration --duration 15 --mounting random --mounting-seed 4 -o " + p("cal")).status, 0);
    ASSERT_EQ(run("simulate --motion walking --duration 10 --mounting random --mounting-seed 4 --noise-seed 2 "
                  "--packet-loss 0.01 -o " + p("walk")).status, 0);
    auto r = run("calibrate --thigh " + p("cal_thigh.txt") + " --shank " + p("cal_shank.txt") + " -o " + p("c.json"));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("axis thigh"), std::string::npos);
    r = run("angle --calibration " + p("c.json") + " --thigh " + p("walk_thigh.txt") + " --shank " +
            p("walk_shank.txt") + " -o " + p("angles.csv"));
    ASSERT_EQ(r.status, 0) << r.out;

    // angles.csv against the truth, row by row (lost packets are interpolated, so every truth
    // sample has a row).
    std::ifstream a(p("angles.csv")), t(p("walk_truth.csv"));
    std::string ha, ht;
    std::getline(a, ha);
    std::getline(t, ht);
    EXPECT_EQ(ha, "time_s,knee_flexion_deg,gyr_only_deg,acc_only_deg,shank_rate_deg_s,flags");
    EXPECT_EQ(ht, "time_s,knee_flexion_deg");
    std::string la, lt;
    double se = 0;
    int n = 0, flagged = 0;
    while (std::getline(a, la) && std::getline(t, lt)) {
        double ta, fa, tt, ft;
        ASSERT_EQ(std::sscanf(la.c_str(), "%lf,%lf", &ta, &fa), 2) << la;
        ASSERT_EQ(std::sscanf(lt.c_str(), "%lf,%lf", &tt, &ft), 2) << lt;
        ASSERT_NEAR(ta, tt, 1e-3);
        if (ta > 3.0) {
            se += (fa - ft) * (fa - ft);
            ++n;
        }
        flagged += la.back() != '0';
    }
    EXPECT_GT(n, 600);
    EXPECT_LT(std::sqrt(se / n), 1.0);
    EXPECT_GT(flagged, 0);
}

TEST_F(Cli, ErrorsAreOneLineAndLeaveNoOutput) {
    std::ofstream(p("bad.txt")) << "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\n1\t0\t0\t9.8\n";
    auto r = run("calibrate --rate 100 --thigh " + p("bad.txt") + " --shank " + p("bad.txt") + " -o " + p("c.json"));
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.out.find("bad.txt"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("gyroscope"), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_FALSE(fs::exists(p("c.json")));

    r = run("angle --calibration " + p("missing.json") + " --thigh " + p("bad.txt") + " --shank " + p("bad.txt") +
            " -o " + p("a.csv"));
    EXPECT_EQ(r.status, 1);
    EXPECT_FALSE(fs::exists(p("a.csv")));

    // An output may not name an input.
    ASSERT_EQ(run("simulate --motion calibration --duration 10 -o " + p("s")).status, 0);
    const auto before = fs::file_size(p("s_thigh.txt"));
    r = run("calibrate --thigh " + p("s_thigh.txt") + " --shank " + p("s_shank.txt") + " -o " + p("s_thigh.txt"));
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(fs::file_size(p("s_thigh.txt")), before);
}

TEST_F(Cli, DemoRunsAndReportsItsError) {
    const auto r = run("demo -o " + p("demo"));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(fs::exists(p("demo/angles.csv")));
    EXPECT_TRUE(fs::exists(p("demo/calibration.json")));
    EXPECT_NE(r.out.find("RMSE"), std::string::npos);
}


// Issue 15.1 / 18.7: every command-line error is one line "kneeimu: error: ...", exit 2, naming
// the option; an unknown option or command names the closest one.
TEST_F(Cli, UsageErrorsAreOneLineWithExitStatus2) {
    const std::vector<UsageCase> cases = {
        // every subcommand with an unknown option
        {"simulate --bogus 1 -o x", "unknown option --bogus for simulate"},
        {"calibrate --bogus --thigh a --shank b -o c", "unknown option --bogus for calibrate"},
        {"angle --bogus", "unknown option --bogus for angle"},
        {"demo --bogus", "unknown option --bogus for demo"},
        {"info --bogus a.txt", "unknown option --bogus for info"},
        {"gait --bogus", "unknown option --bogus for gait"},
        {"stream --bogus", "unknown option --bogus for stream"},
        {"report --bogus", "unknown option --bogus for report"},
        {"batch --bogus m.csv", "unknown option --bogus for batch"},
        // the closest option, by prefix or edit distance (not "--calibration is required")
        {"angle --calib c.json --thigh a --shank b -o x.csv", "unknown option --calib for angle (did you mean --calibration?)"},
        {"angle --thight a --shank b --calibration c -o x.csv", "(did you mean --thigh?)"},
        {"gait --angels a.csv -o g.json", "(did you mean --angles?)"},
        // a mistyped command, also with --help after it
        {"angles --thigh a", "unknown command angles (did you mean angle?)"},
        {"angles --help", "unknown command angles (did you mean angle?)"},
        {"calibrat", "unknown command calibrat (did you mean calibrate?)"},
        // values outside a list: the allowed ones
        {"angle --side Left --calibration c --thigh a --shank b -o x.mot", "--side: 'Left' is not allowed: use one of left, right"},
        {"calibrate --method best --thigh a --shank b -o c", "use one of auto, hinge, level"},
        {"angle --gyr-unit rad --calibration c --thigh a --shank b -o x.csv", "use one of rad/s, deg/s"},
        // numbers outside their plausible range (never reaching an allocation)
        {"angle --rate 1e300 --calibration c --thigh a --shank b -o x.csv", "--rate: 1e300 is outside the plausible range"},
        {"info --rate nan a.txt", "--rate: nan is outside the plausible range"},
        {"calibrate --max-gap 1e17 --thigh a --shank b -o c", "--max-gap: 1e17 is outside"},
        {"gait --min-stride 0 --angles a -o g.json", "--min-stride: 0 is outside"},
        {"gait --window abc --angles a -o g.json", "--window: 'abc' is not a number"},
        {"simulate --duration 1e300 -o x", "--duration: 1e300 is outside"},
        {"simulate --rate 0 -o x", "--rate: 0 is outside"},
        {"batch m.csv --jobs 100000", "--jobs: 100000 is outside"},
        {"angle --time-constant -1 --calibration c --thigh a --shank b -o x.csv", "--time-constant"},
        // missing required options, no command
        {"angle --thigh a --shank b -o x.csv", "missing --calibration"},
        {"", "no command given"},
    };
    expect_usage_errors(cases);
    // Help and version stay exit 0.
    EXPECT_EQ(run("--help").status, 0);
    EXPECT_EQ(run("angle --help").status, 0);
    EXPECT_EQ(run("--version").status, 0);
    // A value of the right kind still runs: --side left writes knee_angle_l.
    ASSERT_EQ(run("simulate --motion calibration --duration 10 -o " + p("c")).status, 0);
    ASSERT_EQ(run("calibrate --force --thigh " + p("c_thigh.txt") + " --shank " + p("c_shank.txt") + " -o " + p("c.json")).status, 0);
    const auto r = run("angle --side left --calibration " + p("c.json") + " --thigh " + p("c_thigh.txt") + " --shank " +
                       p("c_shank.txt") + " -o " + p("a.mot"));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(slurp(p("a.mot")).find("knee_angle_l"), std::string::npos);
}

// Option values and combinations the commands check after CLI11 has parsed (--zero, --min-stride
// against --max-stride, simulate's sample count, batch's exclusive flags, angle's .mot with
// --report): the same one line and exit 2 as CLI11's own usage errors (they were exit 1, the status
// of a problem with the data).
TEST_F(Cli, OptionErrorsFoundAfterParsingExitWith2) {
    const std::string out = " -o " + p("c.json");
    std::ofstream(p("m.csv")) << "patient,visit,thigh,shank\n";
    const std::vector<UsageCase> cases = {
        {"calibrate --zero 5:1 --thigh a --shank b" + out, "--zero: '5:1' is not START:END"},
        {"calibrate --zero abc --thigh a --shank b" + out, "--zero: 'abc' is not START:END"},
        {"calibrate --zero 0:1e6 --thigh a --shank b" + out, "--zero: '0:1e6' is not START:END"},
        {"gait --min-stride 2 --max-stride 1 --angles a -o " + p("g.json"), "--min-stride: 2 s is not below --max-stride 1 s"},
        {"simulate --duration 86400 --rate 2000 -o " + p("s"), "--duration: 86400 s at 2000 Hz"},
        {"batch " + p("m.csv") + " --summarize --count", "give at most one of --summarize, --only-row and --count"},
        {"batch " + p("m.csv") + " --resume --count", "--resume processes trials"},
        {"angle --calibration c --thigh a --shank b -o " + p("a.mot") + " --report " + p("r.html"),
         "--report needs an angles.csv output"},
    };
    expect_usage_errors(cases);
    EXPECT_FALSE(fs::exists(p("c.json")));
    EXPECT_FALSE(fs::exists(p("s_thigh.txt")));
}

// The same for the options the library checks (UsageError): the input options that do not go
// together or are missing, --columns, and (test_stream) stream's options. A problem of the data or
// a file they name stays exit 1.
TEST_F(Cli, InputAndColumnOptionErrorsExitWith2) {
    const std::string out = " -o " + p("c.json");
    std::ofstream(p("g.csv")) << "t,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n";
    std::ofstream(p("map.txt")) << "thigh=A\nshank=B\nrecording=r\n";
    const std::vector<UsageCase> cases = {
        {"calibrate" + out, "no input: give --thigh FILE --shank FILE"},
        {"calibrate --thigh a" + out, "--shank is missing"},
        {"calibrate --shank b" + out, "--thigh is missing"},
        {"calibrate --thigh a --shank b --recording r" + out, "not both"},
        {"calibrate --recording r --thigh-id A" + out, "--recording: --shank-id is missing"},
        {"calibrate --recording r --thigh-id A --shank-id a" + out, "--recording: thigh and shank are the same device"},
        {"calibrate --mapping " + p("map.txt") + " --thigh-id A" + out, "either in the mapping file or with --thigh-id"},
        {"info " + p("g.csv") + " --columns time=t,acc_x=ax", "--columns: no mapping for"},
        {"info " + p("g.csv") + " --columns time", "--columns: 'time' is not key=column"},
        {"info " + p("g.csv") + " --columns t=t,acc_x=ax", "--columns: unknown key 't'"},
    };
    expect_usage_errors(cases);
    // The same device named twice in a mapping file is the file's problem.
    std::ofstream(p("same.txt")) << "thigh=A\nshank=a\nrecording=r\n";
    const auto r = run("calibrate --mapping " + p("same.txt") + out);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("same.txt: thigh and shank are the same device"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(p("c.json")));
}

// --rate on the command line has the readers' range (kMinSampleRateHz..kMaxSampleRateHz), or 0
// for the file's rate: up to 100 kHz had passed the command line, to be refused by the reader as
// a data error (exit 1), and 0.5 Hz likewise.
TEST_F(Cli, RateOptionHasTheReadersRange) {
    std::ofstream(p("m.csv")) << "patient,visit,thigh,shank\n";
    const std::string in = " --thigh a --shank b -o " + p("c.json");
    for (const std::string& rate : {"50000", "10000.5", "0.5", "-1"}) {
        for (const std::string& cmd :
             std::vector<std::string>{"calibrate" + in, "angle --calibration c" + in, "info a.txt", "batch " + p("m.csv")}) {
            const auto r = run(cmd + " --rate " + rate);
            SCOPED_TRACE(cmd + " --rate " + rate);
            EXPECT_EQ(r.status, 2) << r.out;
            EXPECT_EQ(r.out, "kneeimu: error: --rate: " + rate + " is outside the plausible range 1..10000 Hz (0: the file's rate)\n");
        }
    }
    // The bounds and 0 pass the command line (then: no such file a, exit 1).
    for (const std::string& rate : {"0", "1", "10000"}) {
        const auto r = run("calibrate" + in + " --rate " + rate);
        EXPECT_EQ(r.status, 1) << rate << ": " << r.out;
        EXPECT_EQ(r.out.find("--rate"), std::string::npos) << rate << ": " << r.out;
    }
}

// Recordings that only partly overlap are trimmed to the common part, as before, but no longer
// silently: calibrate and angle say which file lost how much at which end (time 0 is the later
// start), and still succeed. Recordings with the same counters say nothing.
TEST_F(Cli, PartialOverlapIsANote) {
    ASSERT_EQ(run("simulate --motion calibration --duration 15 --mounting random --mounting-seed 4 -o " + p("w")).status, 0);
    auto r = kneeimu::test::run_cli_split("calibrate --thigh " + p("w_thigh.txt") + " --shank " + p("w_shank.txt") +
                                          " -o " + p("c.json"));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, "");
    auto cut = [&](const std::string& from, const std::string& to, std::size_t drop_first, std::size_t drop_last) {
        std::ifstream in(from);
        std::vector<std::string> lines;
        for (std::string l; std::getline(in, l);) lines.push_back(l);
        std::ofstream out(to);
        const std::size_t header = 5;  // 4 comment lines and the column line
        for (std::size_t i = 0; i < lines.size(); ++i)
            if (i < header || (i >= header + drop_first && i + drop_last < lines.size())) out << lines[i] << "\n";
    };
    cut(p("w_thigh.txt"), p("t.txt"), 50, 0);   // the thigh starts 0.5 s after the shank
    cut(p("w_shank.txt"), p("s.txt"), 0, 100);  // the shank ends 1 s before the thigh
    const std::string in = " --thigh " + p("t.txt") + " --shank " + p("s.txt");
    const std::string note = "kneeimu: note: the first 0.50 s (50 packets) of " + p("s.txt") + " (before " + p("t.txt") +
                             " starts) and the last 1.00 s (100 packets) of " + p("t.txt") + " (after " + p("s.txt") +
                             " ends) are not in both recordings and were left out; time 0 is the first sample of both\n";
    r = kneeimu::test::run_cli_split("calibrate --force" + in + " -o " + p("cut.json"));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, note);
    r = kneeimu::test::run_cli_split("angle --calibration " + p("c.json") + in + " -o " + p("a.csv"));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, note);
    const std::string a = slurp(p("a.csv"));
    EXPECT_EQ(a.substr(a.find('\n') + 1, 7), "0.0000,");  // time 0: the first sample of both
    // The whole recordings: no note.
    r = kneeimu::test::run_cli_split("angle --calibration " + p("c.json") + " --thigh " + p("w_thigh.txt") + " --shank " +
                                     p("w_shank.txt") + " -o " + p("b.csv"));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, "");
}

}  // namespace
