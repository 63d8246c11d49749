// The leg (issue 15.7): the side given at calibrate (or in a batch manifest) flows into
// calibration.json, the .mot column, gait.json and the strides CSV; --side overrides with a warning,
// says where it has no effect, and a .mot of unknown side names the column it chose. gait refuses
// --angles-right of another walk. Simulated left-leg trials; the truth is the side given.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/simulate.hpp"
#include "support/command.hpp"
#include "support/sim_cases.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace kneeimu;
using kneeimu::test::run_cli;
using kneeimu::test::run_cli_split;
using kneeimu::test::slurp;
using kneeimu::test::write_file;

namespace {

// Column `name` of every data row of a CSV without quoted fields.
std::vector<std::string> csv_column(const fs::path& p, const std::string& name) {
    std::ifstream f(p);
    std::string line;
    std::getline(f, line);
    auto split = [](const std::string& l) {
        std::vector<std::string> out;
        std::stringstream ss(l);
        for (std::string x; std::getline(ss, x, ',');) out.push_back(x);
        if (!l.empty() && l.back() == ',') out.emplace_back();
        return out;
    };
    const auto head = split(line);
    const auto it = std::find(head.begin(), head.end(), name);
    if (it == head.end()) return {};
    const auto c = static_cast<std::size_t>(it - head.begin());
    std::vector<std::string> col;
    while (std::getline(f, line)) {
        const auto v = split(line);
        col.push_back(c < v.size() ? v[c] : "");
    }
    return col;
}

// The column line of a .mot (the line after endheader).
std::string mot_columns(const fs::path& p) {
    std::ifstream f(p);
    std::string line;
    while (std::getline(f, line) && line != "endheader") {
    }
    std::getline(f, line);
    return line;
}

json read_json(const fs::path& p) {
    std::ifstream f(p);
    return json::parse(f);
}

std::size_t count_lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

// A simulated left leg: a calibration recording (cal_*) and walks of 20 s (walk_*) and 40 s (long_*).
class Side : public kneeimu::test::TempDirTest {
protected:
    static void SetUpTestSuite() {
        dir_ = fs::temp_directory_path() / ("kneeimu_side_" + std::to_string(::getpid()));
        fs::create_directories(dir_);
        write_simulation(simulate(test::sim_config(SimMotion::Calibration, 20.0, SimMounting::Upright, 3, 4)),
                         (dir_ / "cal").string());
        write_simulation(simulate(test::sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 3, 5)),
                         (dir_ / "walk").string());
        write_simulation(simulate(test::sim_config(SimMotion::Walking, 40.0, SimMounting::Upright, 3, 6)),
                         (dir_ / "long").string());
    }
    static void TearDownTestSuite() { fs::remove_all(dir_); }
    static std::string s(const std::string& name) { return (dir_ / name).string(); }
    static std::string pair(const std::string& prefix) {
        return fmt::format("--thigh {0}_thigh.txt --shank {0}_shank.txt", s(prefix));
    }
    // calibrate [--side SIDE] -o p(out)
    void calibrate_to(const std::string& out, const std::string& side) {
        const auto r = run_cli(fmt::format("calibrate {} {} -o {}", pair("cal"), side.empty() ? "" : "--side " + side, p(out)));
        ASSERT_EQ(r.status, 0) << r.out;
    }
    static fs::path dir_;
};
fs::path Side::dir_;

TEST(SideFile, CalibrationJsonKeepsTheSideAndOldFilesStillLoad) {
    test::TempDir t("side_file");
    Calibration c;
    c.side = KneeSide::left;
    save_calibration(t.p("left.json"), c);
    EXPECT_EQ(load_calibration(t.p("left.json")).side, KneeSide::left);
    EXPECT_EQ(read_json(t.p("left.json"))["side"], "left");
    // Unknown: no field written, and a file without it (older kneeimu) loads with no side.
    c.side.reset();
    save_calibration(t.p("none.json"), c);
    EXPECT_FALSE(read_json(t.p("none.json")).contains("side"));
    EXPECT_FALSE(load_calibration(t.p("none.json")).side.has_value());
    json j = read_json(t.p("none.json"));
    for (const auto& [value, ok] : {std::pair{json("Left"), false}, std::pair{json(1), false}, std::pair{json(nullptr), true}}) {
        j["side"] = value;
        write_file(t.p("edited.json"), j.dump());
        if (ok) {
            EXPECT_FALSE(load_calibration(t.p("edited.json")).side.has_value());
            continue;
        }
        try {
            load_calibration(t.p("edited.json"));
            ADD_FAILURE() << "side " << value.dump() << " accepted";
        } catch (const Error& e) {
            EXPECT_EQ(std::string(e.what()), t.p("edited.json") + ": field 'side' is " + value.dump() +
                                                 " (\"left\" or \"right\")");
        }
    }
}

TEST_F(Side, CalibrateSideNamesTheMotColumnAndGaitSideTheStrides) {
    calibrate_to("cal.json", "left");
    EXPECT_EQ(read_json(p("cal.json"))["side"], "left");
    // .mot from the calibration's side, no word about it.
    auto r = run_cli_split(fmt::format("angle --calibration {} {} -o {}", p("cal.json"), pair("walk"), p("a.mot")));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(mot_columns(p("a.mot")), "time\tknee_angle_l");
    EXPECT_EQ(r.err, "");
    // --side contradicting the calibration: it wins, with a warning on stderr.
    r = run_cli_split(fmt::format("angle --calibration {} {} --side right -o {}", p("cal.json"), pair("walk"), p("b.mot")));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(mot_columns(p("b.mot")), "time\tknee_angle_r");
    EXPECT_EQ(r.err, "kneeimu: warning: --side right overrides the side of " + p("cal.json") +
                         " (left): is it the other leg's calibration?\n");
    // --side with angles.csv: a note, not silence.
    r = run_cli_split(fmt::format("angle --calibration {} {} --side left -o {}", p("cal.json"), pair("walk"), p("a.csv")));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("kneeimu: note: --side left: angles.csv has no side column"), std::string::npos) << r.err;
    EXPECT_EQ(count_lines(r.err), 1u) << r.err;
    // gait --side: the strides CSV's side column and gait.json's side.
    r = run_cli_split(fmt::format("gait --angles {} --side left -o {}", p("a.csv"), p("gait.json")));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto sides = csv_column(p("gait_strides.csv"), "side");
    ASSERT_GT(sides.size(), 10u);
    for (const auto& x : sides) EXPECT_EQ(x, "left");
    EXPECT_EQ(read_json(p("gait.json"))["side"], "left");
    EXPECT_EQ(load_gait_json(p("gait.json")).side.side, KneeSide::left);
    EXPECT_EQ(r.out.rfind("left: ", 0), 0u) << r.out;
    // No --side: unknown, said as such (empty column, null), not a made-up word.
    r = run_cli_split(fmt::format("gait --angles {} -o {}", p("a.csv"), p("g2.json")));
    ASSERT_EQ(r.status, 0) << r.err;
    for (const auto& x : csv_column(p("g2_strides.csv"), "side")) EXPECT_EQ(x, "");
    EXPECT_TRUE(read_json(p("g2.json"))["side"].is_null());
    EXPECT_FALSE(load_gait_json(p("g2.json")).side.side.has_value());
}

TEST_F(Side, MotOfUnknownSideWarnsWithTheColumnChosen) {
    calibrate_to("cal.json", "");
    EXPECT_FALSE(read_json(p("cal.json")).contains("side"));
    auto r = run_cli_split(fmt::format("angle --calibration {} {} -o {}", p("cal.json"), pair("walk"), p("a.mot")));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(mot_columns(p("a.mot")), "time\tknee_angle_r");
    EXPECT_EQ(r.err, fmt::format("kneeimu: warning: {}: the side is unknown (no --side, none in {}): the column is "
                                 "knee_angle_r; give --side left for knee_angle_l\n",
                                 p("a.mot"), p("cal.json")));
    r = run_cli_split(fmt::format("angle --calibration {} {} --side left -o {}", p("cal.json"), pair("walk"), p("b.mot")));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(mot_columns(p("b.mot")), "time\tknee_angle_l");
    EXPECT_EQ(r.err, "");
}

TEST_F(Side, GaitOfTwoLegsRefusesTwoWalksAndSideWithAnglesRight) {
    calibrate_to("cal.json", "left");
    for (const std::string w : {"walk", "long"}) {
        const auto r = run_cli(fmt::format("angle --calibration {} {} -o {}", p("cal.json"), pair(w), p(w + ".csv")));
        ASSERT_EQ(r.status, 0) << r.out;
    }
    // One walk on both legs (here the same file twice): accepted, sides left and right.
    auto r = run_cli(fmt::format("gait --angles {0} --angles-right {0} -o {1}", p("walk.csv"), p("two.json")));
    ASSERT_EQ(r.status, 0) << r.out;
    const auto sides = csv_column(p("two_strides.csv"), "side");
    EXPECT_EQ(std::count(sides.begin(), sides.end(), "left"), std::count(sides.begin(), sides.end(), "right"));
    EXPECT_GT(std::count(sides.begin(), sides.end(), "left"), 5);
    EXPECT_EQ(read_json(p("two.json"))["side"], "left");
    EXPECT_EQ(read_json(p("two.json"))["right"]["side"], "right");
    // A 40 s walk against a 20 s one: refused, one line, nothing written.
    r = run_cli(fmt::format("gait --angles {} --angles-right {} -o {}", p("walk.csv"), p("long.csv"), p("bad.json")));
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_EQ(r.out.rfind("kneeimu: error: " + p("long.csv") + ": covers 0.0-", 0), 0u) << r.out;
    EXPECT_NE(r.out.find("not one walk recorded on both legs"), std::string::npos) << r.out;
    EXPECT_EQ(count_lines(r.out), 1u) << r.out;
    EXPECT_FALSE(fs::exists(p("bad.json")));
    EXPECT_FALSE(fs::exists(p("bad_strides.csv")));
    // --side with --angles-right: a usage error (the options name the legs).
    r = run_cli(fmt::format("gait --angles {0} --angles-right {0} --side left -o {1}", p("walk.csv"), p("s.json")));
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_EQ(r.out.rfind("kneeimu: error: ", 0), 0u) << r.out;
    EXPECT_NE(r.out.find("--side"), std::string::npos) << r.out;
    EXPECT_EQ(count_lines(r.out), 1u) << r.out;
}

TEST_F(Side, BatchTakesTheSideFromTheManifest) {
    calibrate_to("right.json", "right");
    write_file(p("study.csv"),
               fmt::format("patient,visit,side,thigh,shank,calibration_thigh,calibration_shank,calibration\n"
                           "P1,V1,Left,{0}_thigh.txt,{0}_shank.txt,{1}_thigh.txt,{1}_shank.txt,\n"
                           "P2,V1,,{0}_thigh.txt,{0}_shank.txt,{1}_thigh.txt,{1}_shank.txt,\n"
                           "P3,V1,up,{0}_thigh.txt,{0}_shank.txt,{1}_thigh.txt,{1}_shank.txt,\n"
                           "P4,V1,left,{0}_thigh.txt,{0}_shank.txt,,,{2}\n"
                           "P5,V1,,{0}_thigh.txt,{0}_shank.txt,,,{2}\n",
                           s("walk"), s("cal"), p("right.json")));
    const auto r = run_cli(fmt::format("batch {} -o {} --jobs 2", p("study.csv"), p("out")));
    EXPECT_EQ(r.status, 1) << r.out;  // rows 3 and 4 fail
    const fs::path out = p("out");
    EXPECT_EQ(read_json(out / "P1_V1" / "calibration.json")["side"], "left");
    EXPECT_EQ(read_json(out / "P1_V1" / "gait.json")["side"], "left");
    for (const auto& x : csv_column(out / "P1_V1" / "gait_strides.csv", "side")) EXPECT_EQ(x, "left");
    EXPECT_FALSE(read_json(out / "P2_V1" / "calibration.json").contains("side"));
    EXPECT_TRUE(read_json(out / "P2_V1" / "gait.json")["side"].is_null());
    // A calibration file's side serves a row without one.
    EXPECT_EQ(read_json(out / "P5_V1" / "gait.json")["side"], "right");
    const auto side = csv_column(out / "summary.csv", "side");
    const auto status = csv_column(out / "summary.csv", "status");
    ASSERT_EQ(side.size(), 5u);
    EXPECT_EQ(side, (std::vector<std::string>{"left", "", "", "left", "right"}));
    EXPECT_EQ(status, (std::vector<std::string>{"ok", "ok", "failed", "failed", "ok"}));
    const std::string summary = slurp(out / "summary.csv");  // the errors are quoted fields
    EXPECT_NE(summary.find("study.csv:4: side 'up' is not left or right"), std::string::npos) << summary;
    EXPECT_NE(summary.find("study.csv:5: side left, but " + p("right.json") + " is the right leg's calibration"),
              std::string::npos)
        << summary;
}

}  // namespace
