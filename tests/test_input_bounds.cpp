// Hostile inputs to the reading stage and the command line (issue 18 items 6, 8, 13, 14): a huge
// --mapping, FIFOs with and without a writer, UTF-16 and physically impossible sensor values.
#include <gtest/gtest.h>

#include "support/command.hpp"
#include "support/temp_dir.hpp"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"
#include "sim_pipeline.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;

namespace {

using CliRun = test::CommandResult;
using test::slurp;

class Bounds : public test::TempDirTest {
protected:
    std::string file(const std::string& name, const std::string& content) const {
        std::ofstream(p(name), std::ios::binary) << content;
        return p(name);
    }
    // `kneeimu ARGS` with a 60 s timeout (a hang fails as CommandResult::kTimedOut, not as a stuck test).
    CliRun cli(const std::string& args, const std::string& /*tag*/ = "run") const {
        return test::run_cli_split(args, {.stdin_data = {}, .timeout_s = 60.0});
    }
    // A simulated calibration recording as an Xsens multi-sensor export PREFIX-000_<ID>.txt.
    std::string recording(const std::string& prefix) const {
        const SimResult sim = simulate(test::sim_config(SimMotion::Calibration, 15.0, SimMounting::Upright, 1, 2));
        write_xsens_text(p(prefix + "-000_00B421AF.txt"), sim.thigh);
        write_xsens_text(p(prefix + "-000_00B42263.txt"), sim.shank);
        return p(prefix);
    }
};

bool one_error_line(const CliRun& r, const std::string& where) {
    return r.status == 1 && std::count(r.err.begin(), r.err.end(), '\n') == 1 &&
           r.err.rfind("kneeimu: error: " + where, 0) == 0;
}

}  // namespace

// ---- 18.6: --mapping is parsed by nlohmann-json, any size ---------------------------------------

TEST_F(Bounds, MappingJsonOfTenMegabytesIsParsed) {
    const std::string prefix = recording("rec");
    // 10 MB of JSON: the ids after ~10 MB of whitespace inside the object.
    std::string json = "{" + std::string(10u << 20, ' ') +
                       fmt::format("\"thigh\": \"00B421AF\",\n \"shank\": \"00B42263\", \"recording\": \"{}\"}}\n", prefix);
    const std::string map = file("map.json", json);
    const CliRun r = cli("calibrate --mapping " + map + " -o " + p("c.json"));
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(p("c.json"))) << r.err;
}

TEST_F(Bounds, MappingJsonWithAHugeValueIsAnErrorNotACrash) {
    // The regex parser recursed per character and crashed on a 50 KB value: 10 MB here.
    const std::string map = file("big.json", "{\"thigh\": \"" + std::string(10u << 20, 'A') +
                                                 "\", \"shank\": \"00B42263\", \"recording\": \"rec\"}");
    const CliRun r = cli("calibrate --mapping " + map + " -o " + p("c.json"));
    EXPECT_TRUE(one_error_line(r, map)) << r.status << " " << r.err.substr(0, 300);
    EXPECT_NE(r.err.find("key 'thigh'"), std::string::npos) << r.err.substr(0, 300);
    EXPECT_LT(r.err.size(), 400u);
}

TEST_F(Bounds, MappingJsonErrorsNameTheKeyAndLine) {
    struct Case {
        std::string json, expect;
    };
    const std::vector<Case> cases = {
        {"{\"thigh\": 5, \"shank\": \"B\"}", "key 'thigh' must be a string"},
        {"{\"thigh\": \"A\", \"shank\": {\"x\": 1}}", "key 'shank' must be a string"},
        {"{\"thigh\": \"A\", \"thigh\": \"B\", \"shank\": \"C\"}", "key 'thigh' appears twice"},
        {"{\"thigh\": \"A\", \"knee\": \"B\"}", "unknown key 'knee'"},
        {"{\"thigh\": \"A\"}", "shank is missing"},
        {"[\"A\", \"B\"]", "must be an object"},
        {"{\"thigh\": \"A\",\n\"shank\": \"B\",\n}", ":3: invalid JSON"},
    };
    for (std::size_t i = 0; i < cases.size(); ++i) {
        const std::string map = file("m" + std::to_string(i) + ".json", cases[i].json);
        std::string msg;
        try {
            (void)read_device_mapping(map);
        } catch (const Error& e) {
            msg = e.what();
        }
        EXPECT_EQ(msg.rfind(map, 0), 0u) << cases[i].json << " -> " << msg;
        EXPECT_NE(msg.find(cases[i].expect), std::string::npos) << cases[i].json << " -> " << msg;
    }
    // The key=value form, docs/formats.md's example with its trailing comment, and a relative
    // recording (next to the mapping file).
    const DeviceMapping m = read_device_mapping(
        file("m.txt", "# ids\nthigh = 00B421AF\nshank=00B42263\nrecording=rec      # optional; relative to the mapping file\n"));
    EXPECT_EQ(m.thigh, "00B421AF");
    EXPECT_EQ(m.shank, "00B42263");
    EXPECT_EQ(m.recording, p("rec"));
}

// ---- 18.8: FIFOs -----------------------------------------------------------------------------------

TEST_F(Bounds, FifoWithoutWriterIsAnErrorNotAHang) {
    const std::string fifo = p("thigh.fifo");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const SimResult sim = simulate(test::sim_config(SimMotion::Calibration, 15.0, SimMounting::Upright, 1, 2));
    write_xsens_text(p("shank.txt"), sim.shank);
    save_calibration(p("cal.json"), calibrate(test::aligned(sim)));
    // The three commands at once: each waits the first-byte time (5 s), together 5 s, not 15.
    const std::string cmd = fmt::format(
        "cd '{0}' && (timeout 60 {1} info {2} > info.out 2> info.err; echo $? > info.rc) & "
        "(cd '{0}' && timeout 60 {1} angle --calibration cal.json --thigh {2} --shank shank.txt -o a.csv > angle.out "
        "2> angle.err; echo $? > angle.rc) & "
        "(cd '{0}' && timeout 60 {1} calibrate --thigh {2} --shank shank.txt -o c.json > cal.out 2> cal.err; "
        "echo $? > cal.rc) & wait",
        dir.string(), KNEEIMU_CLI, fifo);
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    for (const std::string tag : {"info", "angle", "cal"}) {
        const std::string err = slurp(dir / (tag + ".err"));
        EXPECT_EQ(std::stoi(slurp(dir / (tag + ".rc"))), 1) << tag << ": " << err;  // 124 = hung until timeout
        EXPECT_EQ(err.rfind("kneeimu: error: " + fifo, 0), 0u) << tag << ": " << err;
        EXPECT_NE(err.find("named pipe (FIFO)"), std::string::npos) << tag << ": " << err;
        EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << tag << ": " << err;
    }
    EXPECT_FALSE(fs::exists(p("a.csv")));
    EXPECT_FALSE(fs::exists(p("c.json")));
}

TEST_F(Bounds, FifoWithAWriterIsReadOnceLikeTheFile) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Calibration, 15.0, SimMounting::Upright, 1, 2));
    write_xsens_text(p("thigh.txt"), sim.thigh);
    write_xsens_text(p("shank.txt"), sim.shank);
    const CliRun want = cli("info --json " + p("thigh.txt"), "want");
    ASSERT_EQ(want.status, 0) << want.err;
    const std::string fifo = p("thigh.fifo");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    // The writer writes the file once; a second open of the FIFO would find no writer.
    const std::string cmd = fmt::format("(cat '{}' > '{}' &) ; timeout 60 {} info --json '{}' > '{}' 2> '{}'",
                                        p("thigh.txt"), fifo, KNEEIMU_CLI, fifo, p("got.out"), p("got.err"));
    const int st = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(st));
    EXPECT_EQ(WEXITSTATUS(st), 0) << slurp(p("got.err"));
    const std::string got = slurp(p("got.out"));
    auto field = [](const std::string& json, const std::string& key) {
        const auto a = json.find("\"" + key + "\"");
        return a == std::string::npos ? std::string("missing") : json.substr(a, json.find_first_of(",\n}", a) - a);
    };
    for (const std::string key : {"samples", "rate_hz", "format", "bad_values", "lost_packets"})
        EXPECT_EQ(field(got, key), field(want.out, key)) << got;
    // And calibrate through one: the same calibration as from the files.
    const std::string cmd2 = fmt::format("(cat '{}' > '{}' &) ; timeout 60 {} calibrate --thigh '{}' --shank '{}' -o '{}' "
                                         "> /dev/null 2> '{}'",
                                         p("thigh.txt"), fifo, KNEEIMU_CLI, fifo, p("shank.txt"), p("c_fifo.json"),
                                         p("c.err"));
    ASSERT_EQ(std::system(cmd2.c_str()), 0) << slurp(p("c.err"));
    ASSERT_EQ(cli("calibrate --thigh " + p("thigh.txt") + " --shank " + p("shank.txt") + " -o " + p("c_file.json")).status, 0);
    const Calibration a = load_calibration(p("c_fifo.json")), b = load_calibration(p("c_file.json"));
    EXPECT_EQ(a.j_thigh, b.j_thigh);
    EXPECT_EQ(a.j_shank, b.j_shank);
}

// read_input_file: what the other stages can read their files with (bounded, FIFO-safe).
TEST_F(Bounds, ReadInputFileIsBoundedAndFifoSafe) {
    EXPECT_EQ(read_input_file(file("a.json", "{\"x\": 1}"), "a calibration file", 100), "{\"x\": 1}");
    std::string msg;
    try {
        (void)read_input_file(file("big.json", std::string(2u << 20, ' ')), "a calibration file", 1u << 20);
    } catch (const Error& e) {
        msg = e.what();
    }
    EXPECT_NE(msg.find("big.json: larger than 1 MiB: not a calibration file"), std::string::npos) << msg;
    msg.clear();
    try {
        (void)read_input_file(dir.string(), "a calibration file", 100);
    } catch (const Error& e) {
        msg = e.what();
    }
    EXPECT_NE(msg.find("is a directory, not a calibration file"), std::string::npos) << msg;
}

// ---- 18.14: UTF-16 ----------------------------------------------------------------------------------

TEST_F(Bounds, Utf16IsNamedWithTheConversion) {
    const std::string text = "// Update Rate: 100.0Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n"
                             "00000\t0\t0\t9.81\t0\t0\t0\n";
    std::string le = "\xFF\xFE", be_nobom;
    for (char c : text) {
        le += c;
        le += '\0';
        be_nobom += '\0';
        be_nobom += c;
    }
    for (const auto& [name, bytes] : {std::pair<std::string, std::string>{"le.txt", le}, {"be.txt", be_nobom}}) {
        const std::string f = file(name, bytes);
        const CliRun r = cli("info " + f);
        EXPECT_TRUE(one_error_line(r, f)) << r.err;
        EXPECT_NE(r.err.find("UTF-16"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("iconv -f UTF-16 -t UTF-8"), std::string::npos) << r.err;
        EXPECT_EQ(r.err.find("binary"), std::string::npos) << r.err;
    }
}

// ---- 18.13: impossible sensor values never reach angles.csv as inf ----------------------------------

TEST_F(Bounds, SensorValuesOf1e308AreRepairedNotInf) {
    SimResult sim = simulate(test::sim_config(SimMotion::Calibration, 15.0, SimMounting::Upright, 1, 2));
    save_calibration(p("cal.json"), calibrate(test::aligned(sim)));
    sim.thigh.acc_m_s2[500] = Eigen::Vector3d(1e308, -1e308, 1e308);
    sim.shank.gyr_rad_s[700] = Eigen::Vector3d(1e308, 5e4, 0);
    write_xsens_text(p("thigh.txt"), sim.thigh);
    write_xsens_text(p("shank.txt"), sim.shank);
    const CliRun r = cli("angle --calibration " + p("cal.json") + " --thigh " + p("thigh.txt") + " --shank " +
                         p("shank.txt") + " -o " + p("angles.csv"));
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string csv = slurp(p("angles.csv"));
    EXPECT_EQ(csv.find("inf"), std::string::npos);
    EXPECT_EQ(csv.find("nan"), std::string::npos);
    // The two rows are flagged as repaired bad values (flag 2).
    std::vector<std::string> rows;
    std::stringstream ss(csv);
    for (std::string l; std::getline(ss, l);) rows.push_back(l);
    for (std::size_t k : {500u, 700u}) {
        const std::string& row = rows.at(k + 1);
        EXPECT_EQ(std::stoi(row.substr(row.rfind(',') + 1)) & 2, 2) << row;
    }
    // gait reads it (it refused the inf).
    const CliRun g = cli("gait --angles " + p("angles.csv") + " -o " + p("g.json"), "gait");
    EXPECT_EQ(g.err.find("not finite"), std::string::npos) << g.err;
}
