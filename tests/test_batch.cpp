// kneeimu batch: a study of simulated trials (known mountings and gait) with one broken row,
// against the simulator's truth and against each trial's own gait.json.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <thread>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "support/command.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using kneeimu::test::slurp;

// kneeimu ARGS, stdout and stderr merged in order.
kneeimu::test::CommandResult run(const std::string& args) { return kneeimu::test::run_cli(args); }

json read_json(const fs::path& p) {
    std::ifstream f(p);
    return json::parse(f);
}

// summary.csv as rows of column -> text (no quoted fields expected except in "error").
std::vector<std::map<std::string, std::string>> read_summary(const fs::path& p) {
    std::ifstream f(p);
    std::string line;
    std::vector<std::string> head;
    std::vector<std::map<std::string, std::string>> rows;
    auto split = [](const std::string& l) {
        std::vector<std::string> out;
        std::string cur;
        bool q = false;
        for (std::size_t i = 0; i < l.size(); ++i) {
            const char c = l[i];
            if (q) {
                if (c == '"' && i + 1 < l.size() && l[i + 1] == '"') cur += '"', ++i;
                else if (c == '"') q = false;
                else cur += c;
            } else if (c == '"') {
                q = true;
            } else if (c == ',') {
                out.push_back(cur);
                cur.clear();
            } else {
                cur += c;
            }
        }
        out.push_back(cur);
        return out;
    };
    std::getline(f, line);
    head = split(line);
    while (std::getline(f, line)) {
        const auto v = split(line);
        EXPECT_EQ(v.size(), head.size()) << line;
        std::map<std::string, std::string> r;
        for (std::size_t i = 0; i < head.size() && i < v.size(); ++i) r[head[i]] = v[i];
        rows.push_back(r);
    }
    return rows;
}

double angle_deg(const json& a, const json& b) {
    double dot = 0, na = 0, nb = 0;
    for (int i = 0; i < 3; ++i) {
        dot += a[i].get<double>() * b[i].get<double>();
        na += a[i].get<double>() * a[i].get<double>();
        nb += b[i].get<double>() * b[i].get<double>();
    }
    return std::acos(std::clamp(dot / std::sqrt(na * nb), -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

// Mean over the truth strides (heel strike to heel strike, after the start-up) of the largest
// true knee flexion [deg].
double truth_mean_peak_flexion_deg(const fs::path& truth_csv, const std::vector<double>& hs) {
    std::ifstream f(truth_csv);
    std::string line;
    std::getline(f, line);
    std::vector<double> t, fl;
    while (std::getline(f, line)) {
        double a, b;
        if (std::sscanf(line.c_str(), "%lf,%lf", &a, &b) == 2) t.push_back(a), fl.push_back(b);
    }
    double sum = 0;
    int n = 0;
    for (std::size_t i = 1; i + 1 < hs.size(); ++i) {  // skip the first (gait initiation)
        double peak = -1e9;
        for (std::size_t k = 0; k < t.size(); ++k)
            if (t[k] >= hs[i] && t[k] < hs[i + 1]) peak = std::max(peak, fl[k]);
        sum += peak;
        ++n;
    }
    return sum / n;
}

class Batch : public kneeimu::test::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        fs::create_directories(dir / "data");
        fs::create_directories(dir / "cal");
    }
    // data/w_{thigh,shank}.txt, a simulated 12 s walk, and study.csv: visits V1 and V2 of P1, both that walk.
    void two_visits_of_one_walk(int mounting_seed) {
        ASSERT_EQ(run(fmt::format("simulate --motion walking --duration 12 --mounting random --mounting-seed {} "
                                  "--noise-seed {} -o {}",
                                  mounting_seed, mounting_seed - 19, p("data/w")))
                      .status,
                  0);
        std::ofstream(p("study.csv")) << "patient,visit,thigh,shank\nP1,V1,data/w_thigh.txt,data/w_shank.txt\n"
                                         "P1,V2,data/w_thigh.txt,data/w_shank.txt\n";
    }
};

constexpr double kStride = 1.1;  // the simulator's default stride time [s]

TEST_F(Batch, StudyOfTrialsWithABrokenRow) {
    // Patient 1: one calibration recording (mounting seed 21), two walking visits with the same
    // mounting. Patient 2: one walking trial calibrated from itself (it starts with 2 s of still
    // standing). Patient 3: a thigh file that does not exist.
    ASSERT_EQ(run("simulate --motion calibration --duration 15 --mounting random --mounting-seed 21 -o " +
                  p("cal/p1"))
                  .status,
              0);
    ASSERT_EQ(run("simulate --motion walking --duration 12 --mounting random --mounting-seed 21 --noise-seed 1 -o " +
                  p("data/p1v1"))
                  .status,
              0);
    ASSERT_EQ(run("simulate --motion walking --duration 12 --mounting random --mounting-seed 21 --noise-seed 2 "
                  "--packet-loss 0.01 -o " + p("data/p1v2"))
                  .status,
              0);
    ASSERT_EQ(run("simulate --motion walking --duration 12 --mounting random --mounting-seed 22 --noise-seed 3 -o " +
                  p("data/p2v1"))
                  .status,
              0);
    auto r = run("calibrate --thigh " + p("cal/p1_thigh.txt") + " --shank " + p("cal/p1_shank.txt") + " -o " +
                 p("cal/p1.json"));
    ASSERT_EQ(r.status, 0) << r.out;

    // Paths relative to the manifest's folder; a comment and a blank line are skipped.
    std::ofstream(p("study.csv")) << "patient,visit,thigh,shank,calibration,calibration_thigh,calibration_shank\n"
                                     "# simulated study\n"
                                     "P1,V1,data/p1v1_thigh.txt,data/p1v1_shank.txt,cal/p1.json,,\n"
                                     "P1,V2,data/p1v2_thigh.txt,data/p1v2_shank.txt,,cal/p1_thigh.txt,cal/p1_shank.txt\n"
                                     "\n"
                                     "P2,V1,data/p2v1_thigh.txt,data/p2v1_shank.txt,,,\n"
                                     "P3,V1,data/missing_thigh.txt,data/p2v1_shank.txt,,,\n";

    r = run("batch " + p("study.csv") + " --count");
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_EQ(r.out, "4\n");

    // All trials, two at a time: the broken one is reported in one line, the others complete.
    r = run("batch " + p("study.csv") + " -o " + p("out2") + " --jobs 2");
    EXPECT_EQ(r.status, 1) << r.out;
    std::vector<std::string> fail_lines;
    {
        std::istringstream is(r.out);
        for (std::string l; std::getline(is, l);)
            if (l.find("failed:") != std::string::npos) fail_lines.push_back(l);
    }
    ASSERT_EQ(fail_lines.size(), 1u) << r.out;
    EXPECT_NE(fail_lines[0].find("P3_V1"), std::string::npos) << fail_lines[0];
    EXPECT_NE(fail_lines[0].find("missing_thigh.txt"), std::string::npos) << fail_lines[0];
    EXPECT_NE(r.out.find("3 of 4 trials ok, 1 failed"), std::string::npos) << r.out;

    const auto rows = read_summary(dir / "out2" / "summary.csv");
    ASSERT_EQ(rows.size(), 4u);
    const char* names[] = {"P1_V1", "P1_V2", "P2_V1", "P3_V1"};
    const char* truths[] = {"data/p1v1", "data/p1v2", "data/p2v1"};
    for (int i = 0; i < 4; ++i) {
        const auto& row = rows[static_cast<std::size_t>(i)];
        EXPECT_EQ(row.at("row"), std::to_string(i + 1));
        EXPECT_EQ(row.at("trial"), names[i]);
        const fs::path td = dir / "out2" / names[i];
        if (i == 3) {
            EXPECT_EQ(row.at("status"), "failed");
            EXPECT_NE(row.at("error").find("missing_thigh.txt"), std::string::npos) << row.at("error");
            EXPECT_EQ(row.at("stride_count"), "");
            // The failed trial's folder holds only its row.
            EXPECT_TRUE(fs::exists(td / "trial_summary.csv"));
            EXPECT_FALSE(fs::exists(td / "gait.json"));
            EXPECT_FALSE(fs::exists(td / "angles.csv"));
            continue;
        }
        ASSERT_EQ(row.at("status"), "ok") << names[i] << ": " << row.at("error");
        EXPECT_EQ(row.at("error"), "");
        ASSERT_TRUE(fs::exists(td / "calibration.json"));
        ASSERT_TRUE(fs::exists(td / "angles.csv"));
        ASSERT_TRUE(fs::exists(td / "gait.json"));
        EXPECT_EQ(row.at("calibration_from"), i == 0 ? "file" : i == 1 ? "recording" : "trial");

        // The summary holds each trial's gait.json and calibration.json numbers.
        const json g = read_json(td / "gait.json");
        const json c = read_json(td / "calibration.json");
        EXPECT_EQ(std::stoi(row.at("stride_count")), g["stride_count"].get<int>());
        EXPECT_EQ(std::stoi(row.at("bout_count")), g["bout_count"].get<int>());
        EXPECT_DOUBLE_EQ(std::stod(row.at("cadence_steps_per_min")), g["cadence_steps_per_min"].get<double>());
        EXPECT_DOUBLE_EQ(std::stod(row.at("peak_swing_flexion_deg_mean")), g["peak_swing_flexion_deg"]["mean"].get<double>());
        EXPECT_DOUBLE_EQ(std::stod(row.at("stance_percent_mean")), g["stance_percent"]["mean"].get<double>());
        EXPECT_DOUBLE_EQ(std::stod(row.at("range_of_motion_deg_mean")), g["range_of_motion_deg"]["mean"].get<double>());
        EXPECT_DOUBLE_EQ(std::stod(row.at("stride_time_s_mean")), g["stride_time_s"]["mean"].get<double>());
        EXPECT_EQ(row.at("calibration_verdict"), c["quality"]["verdict"].get<std::string>());
        EXPECT_DOUBLE_EQ(std::stod(row.at("j_thigh_sd_deg")), c["quality"]["j_thigh_sd_deg"].get<double>());
        EXPECT_DOUBLE_EQ(std::stod(row.at("j_shank_sd_deg")), c["quality"]["j_shank_sd_deg"].get<double>());

        // ... and the truth: cadence of the simulated stride, strides = truth heel strikes - 1
        // (give or take the start-up), peak swing flexion, joint axes of the known mounting.
        const json truth = read_json(dir / (std::string(truths[i]) + "_truth.json"));
        const auto hs = truth["heel_strike_s"].get<std::vector<double>>();
        EXPECT_NEAR(std::stod(row.at("cadence_steps_per_min")), 120.0 / kStride, 0.01 * 120.0 / kStride) << names[i];
        EXPECT_NEAR(std::stod(row.at("stride_count")), static_cast<double>(hs.size()) - 1, 2.0) << names[i];
        EXPECT_GE(std::stoi(row.at("stride_count")), 5) << names[i];
        const double truth_peak = truth_mean_peak_flexion_deg(dir / (std::string(truths[i]) + "_truth.csv"), hs);
        EXPECT_NEAR(std::stod(row.at("peak_swing_flexion_deg_mean")), truth_peak, 3.0) << names[i];
        EXPECT_LT(angle_deg(c["j_thigh"], truth["j_thigh"]), 5.0) << names[i];
        EXPECT_LT(angle_deg(c["j_shank"], truth["j_shank"]), 5.0) << names[i];
        // gait.json is what `kneeimu gait` makes of the trial's angles.csv.
        r = run("gait --angles " + (td / "angles.csv").string() + " -o " + p(std::string(names[i]) + "_gait.json"));
        ASSERT_EQ(r.status, 0) << r.out;
        const json g2 = read_json(p(std::string(names[i]) + "_gait.json"));
        EXPECT_TRUE(g2["strides"] == g["strides"]) << names[i];
    }
    // Both visits of patient 1 use the same calibration (a file made from the recording, and the
    // recording itself).
    const json c1 = read_json(dir / "out2" / "P1_V1" / "calibration.json");
    const json c2 = read_json(dir / "out2" / "P1_V2" / "calibration.json");
    EXPECT_EQ(c1["j_thigh"], c2["j_thigh"]);
    EXPECT_EQ(c1["j_shank"], c2["j_shank"]);
    // The lost packets of P1_V2 are counted.
    EXPECT_EQ(rows[0].at("lost_packets"), "0");
    EXPECT_NE(rows[1].at("lost_packets"), "0");

    // One job at a time gives the same summary, byte for byte.
    r = run("batch " + p("study.csv") + " -o " + p("out1") + " --jobs 1");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_TRUE(slurp(dir / "out1" / "summary.csv") == slurp(dir / "out2" / "summary.csv"));

    // One row at a time (a Slurm array task each), then --summarize: the same summary again.
    r = run("batch " + p("study.csv") + " -o " + p("outr") + " --only-row 3");
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(fs::exists(dir / "outr" / "P2_V1" / "gait.json"));
    EXPECT_FALSE(fs::exists(dir / "outr" / "P1_V1"));
    EXPECT_FALSE(fs::exists(dir / "outr" / "summary.csv"));
    EXPECT_TRUE(slurp(dir / "outr" / "P2_V1" / "gait.json") == slurp(dir / "out2" / "P2_V1" / "gait.json"));
    // Not every row processed yet: --summarize names the missing ones and fails.
    r = run("batch " + p("study.csv") + " -o " + p("outr") + " --summarize");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("not processed"), std::string::npos) << r.out;
    for (int row : {1, 2, 4}) {
        r = run("batch " + p("study.csv") + " -o " + p("outr") + " --only-row " + std::to_string(row));
        EXPECT_EQ(r.status, row == 4 ? 1 : 0) << r.out;
    }
    r = run("batch " + p("study.csv") + " -o " + p("outr") + " --summarize");
    EXPECT_EQ(r.status, 1) << r.out;  // row 4 failed
    EXPECT_TRUE(slurp(dir / "outr" / "summary.csv") == slurp(dir / "out2" / "summary.csv"));

    r = run("batch " + p("study.csv") + " -o " + p("outr") + " --only-row 5");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("4 trial row(s)"), std::string::npos) << r.out;
}

TEST_F(Batch, ManifestProblems) {
    // A header without a required column: one line, exit 1, nothing processed.
    std::ofstream(p("bad.csv")) << "patient,visit,thigh\nP1,V1,a.txt\n";
    auto r = run("batch " + p("bad.csv") + " -o " + p("out"));
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("shank"), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_FALSE(fs::exists(dir / "out" / "summary.csv"));

    // Problems of single rows fail those rows only (with the manifest line), each in one line.
    std::ofstream(p("rows.csv")) << "patient;visit;thigh;shank;calibration;calibration_thigh;calibration_shank;notes\n"
                                    "P1;V1;a.txt;b.txt;c.json;ct.txt;cs.txt;both calibrations\n"
                                    "P1;V2;a.txt;b.txt;;ct.txt;;half a recording\n"
                                    "P1;V1;a.txt;b.txt;;;;duplicate of row 1\n"
                                    "\"P 2\";V1;;b.txt;;;;no thigh\n";
    r = run("batch " + p("rows.csv") + " -o " + p("out"));
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("notes"), std::string::npos) << r.out;  // the ignored column is named
    const auto rows = read_summary(dir / "out" / "summary.csv");
    ASSERT_EQ(rows.size(), 4u);
    for (const auto& row : rows) EXPECT_EQ(row.at("status"), "failed");
    EXPECT_NE(rows[0].at("error").find("rows.csv:2"), std::string::npos) << rows[0].at("error");
    EXPECT_NE(rows[0].at("error").find("not both"), std::string::npos) << rows[0].at("error");
    EXPECT_NE(rows[1].at("error").find("calibration_shank"), std::string::npos) << rows[1].at("error");
    EXPECT_NE(rows[2].at("error").find("row 1"), std::string::npos) << rows[2].at("error");
    EXPECT_EQ(rows[3].at("trial"), "P_2_V1");
    EXPECT_NE(rows[3].at("error").find("no thigh"), std::string::npos) << rows[3].at("error");
}


// Issue 18.3: a trial's folder may hold the user's own files: only kneeimu's outputs in it are
// replaced (keeping their mode), the rest stays, also when the trial fails.
TEST_F(Batch, UsersFilesInATrialFolderStay) {
    ASSERT_EQ(run("simulate --motion walking --duration 12 --mounting random --mounting-seed 22 --noise-seed 3 -o " +
                  p("data/w"))
                  .status,
              0);
    std::ofstream(p("study.csv")) << "patient,visit,thigh,shank\n"
                                     "P1,V1,data/w_thigh.txt,data/w_shank.txt\n"
                                     "P2,V1,data/missing_thigh.txt,data/w_shank.txt\n";
    for (const char* t : {"P1_V1", "P2_V1"}) {
        fs::create_directories(dir / "out" / t / "notes");
        std::ofstream(dir / "out" / t / "clinician_notes.txt") << "knee swollen\n";
        std::ofstream(dir / "out" / t / "notes" / "photo.txt") << "x\n";
        std::ofstream(dir / "out" / t / "angles.csv") << "stale\n";
        fs::permissions(dir / "out" / t / "angles.csv", fs::perms::owner_read | fs::perms::owner_write);
    }
    const auto r = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1");
    EXPECT_EQ(r.status, 1) << r.out;
    for (const char* t : {"P1_V1", "P2_V1"}) {
        EXPECT_EQ(slurp(dir / "out" / t / "clinician_notes.txt"), "knee swollen\n") << t;
        EXPECT_EQ(slurp(dir / "out" / t / "notes" / "photo.txt"), "x\n") << t;
        EXPECT_TRUE(fs::exists(dir / "out" / t / "trial_summary.csv")) << t;
    }
    // The successful trial replaced its own outputs (angles.csv keeps its 0600 mode) ...
    const fs::path a = dir / "out" / "P1_V1" / "angles.csv";
    EXPECT_EQ(slurp(a).rfind("time_s,knee_flexion_deg", 0), 0u);
    EXPECT_EQ(fs::status(a).permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
    EXPECT_TRUE(fs::exists(dir / "out" / "P1_V1" / "gait.json"));
    // ... the failed one has no kneeimu output but its row.
    EXPECT_FALSE(fs::exists(dir / "out" / "P2_V1" / "angles.csv"));
    for (const auto& e : fs::recursive_directory_iterator(dir / "out"))
        EXPECT_EQ(e.path().filename().string().rfind(".", 0), std::string::npos) << "left behind: " << e.path();
    // A file where the trial's folder would be: the trial fails naming it, the file stays.
    fs::remove_all(dir / "out" / "P1_V1");
    std::ofstream(dir / "out" / "P1_V1") << "not a folder\n";
    const auto r2 = run("batch " + p("study.csv") + " -o " + p("out") + " --only-row 1");
    EXPECT_EQ(r2.status, 1) << r2.out;
    EXPECT_NE(r2.out.find("P1_V1: exists and is not a folder"), std::string::npos) << r2.out;
    EXPECT_EQ(slurp(dir / "out" / "P1_V1"), "not a folder\n");
}

// Issue 15.2: Ctrl-C (SIGINT) or SIGTERM during batch: no temporary left, a summary of the
// finished trials, a message, exit 128+signal; --resume finishes the rest and gives the summary an
// uninterrupted run gives.
void interrupt_and_resume(const fs::path& dir, int sig) {
    auto p = [&](const std::string& n) { return (dir / n).string(); };
    ASSERT_EQ(run("simulate --motion walking --duration 40 --mounting random --mounting-seed 22 --noise-seed 3 -o " +
                  p("data/w"))
                  .status,
              0);
    constexpr int kTrials = 8;
    {
        std::ofstream m(p("study.csv"));
        m << "patient,visit,thigh,shank\n";
        for (int i = 1; i <= kTrials; ++i) m << "P" << i << ",V1,data/w_thigh.txt,data/w_shank.txt\n";
    }
    // Uninterrupted, for comparison.
    auto r = run("batch " + p("study.csv") + " -o " + p("full") + " --jobs 1");
    ASSERT_EQ(r.status, 0) << r.out;

    const fs::path err = dir / "batch.err";
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int null = ::open("/dev/null", O_WRONLY);
        ::dup2(null, 1);
        ::dup2(e, 2);
        const std::string manifest = p("study.csv"), out = p("out");
        ::execl(KNEEIMU_CLI, KNEEIMU_CLI, "batch", manifest.c_str(), "-o", out.c_str(), "--jobs", "2",
                static_cast<char*>(nullptr));
        ::_exit(127);
    }
    // Wait for the first finished trial, then interrupt.
    bool started = false;
    for (int i = 0; i < 6000 && !started; ++i) {
        started = slurp(err).find("[1/") != std::string::npos;
        if (!started) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_TRUE(started) << slurp(err);
    ::kill(pid, sig);
    int st = 0;
    ASSERT_EQ(::waitpid(pid, &st, 0), pid);
    const std::string msg = slurp(err);
    ASSERT_TRUE(WIFEXITED(st)) << msg;
    if (WEXITSTATUS(st) == 0) GTEST_SKIP() << "the batch finished before the signal arrived";
    EXPECT_EQ(WEXITSTATUS(st), 128 + sig) << msg;
    EXPECT_NE(msg.find(sig == SIGINT ? "interrupted by SIGINT" : "interrupted by SIGTERM"), std::string::npos) << msg;
    EXPECT_NE(msg.find("--resume"), std::string::npos) << msg;
    // Nothing temporary left; summary.csv lists exactly the finished trials, all complete.
    for (const auto& e : fs::recursive_directory_iterator(dir / "out"))
        EXPECT_EQ(e.path().filename().string().rfind(".", 0), std::string::npos) << "left behind: " << e.path();
    const auto rows = read_summary(dir / "out" / "summary.csv");
    EXPECT_GE(rows.size(), 1u);
    EXPECT_LT(rows.size(), static_cast<std::size_t>(kTrials));
    EXPECT_NE(msg.find(std::to_string(rows.size()) + " of " + std::to_string(kTrials) + " trials finished"),
              std::string::npos)
        << msg;
    for (const auto& row : rows) {
        EXPECT_EQ(row.at("status"), "ok");
        EXPECT_TRUE(fs::exists(dir / "out" / row.at("trial") / "gait.json"));
    }
    // --resume: the finished trials are kept, the rest processed; the same summary as one run.
    r = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 2 --resume");
    EXPECT_EQ(r.status, 0) << r.out;
    std::size_t kept = 0;
    for (std::size_t at = 0; (at = r.out.find("kept from the earlier run", at)) != std::string::npos; ++at) ++kept;
    EXPECT_EQ(kept, rows.size()) << r.out;
    EXPECT_TRUE(slurp(dir / "out" / "summary.csv") == slurp(dir / "full" / "summary.csv"));
    // A changed input is not "complete": touching the thigh file makes --resume redo every trial.
    fs::last_write_time(p("data/w_thigh.txt"), fs::last_write_time(p("data/w_thigh.txt")) + std::chrono::seconds(5));
    r = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 2 --resume");
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_EQ(r.out.find("kept from the earlier run"), std::string::npos) << r.out;
}

TEST_F(Batch, SigintThenResume) { interrupt_and_resume(dir, SIGINT); }
TEST_F(Batch, SigtermThenResume) { interrupt_and_resume(dir, SIGTERM); }


// Issue 15.6: --report writes each trial's report beside its outputs, titled from the manifest,
// naming the trial's own files (not batch's temporaries); --resume wants it when asked for.
TEST_F(Batch, ReportPerTrial) {
    ASSERT_NO_FATAL_FAILURE(two_visits_of_one_walk(23));
    const auto plain = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1");
    ASSERT_EQ(plain.status, 0) << plain.out;
    EXPECT_FALSE(fs::exists(dir / "out" / "P1_V1" / "report.html"));
    const auto r = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1 --resume --report");
    ASSERT_EQ(r.status, 0) << r.out;
    for (const char* v : {"V1", "V2"}) {
        const fs::path t = dir / "out" / (std::string("P1_") + v);
        for (const char* f : {"report.html", "report_angle.svg", "report_cycle.svg"}) EXPECT_TRUE(fs::exists(t / f)) << t / f;
        const std::string html = slurp(t / "report.html");
        EXPECT_NE(html.find(std::string("<h1>Knee flexion report (side unknown): patient P1, visit ") + v + "</h1>"), std::string::npos);
        EXPECT_NE(html.find("Inputs: angles angles.csv; gait gait.json; calibration calibration.json."), std::string::npos);
        EXPECT_EQ(html.find(".kneeimu-"), std::string::npos);  // no temporary's name
        EXPECT_NE(slurp(t / "report_cycle.svg").find(std::string("patient P1, visit ") + v), std::string::npos);
    }
    for (const auto& e : fs::recursive_directory_iterator(dir / "out"))
        EXPECT_EQ(e.path().filename().string().rfind(".", 0), std::string::npos) << "left behind: " << e.path();
    // With the reports there, --resume --report keeps the trials.
    const auto again = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1 --resume --report");
    ASSERT_EQ(again.status, 0) << again.out;
    EXPECT_NE(again.out.find("P1_V1 ok"), std::string::npos) << again.out;
    EXPECT_NE(again.out.find("(kept from the earlier run: --resume)"), std::string::npos) << again.out;
}

// A trial folder holds one run's result: batch without --report removes the report an earlier
// --report run wrote there (it showed the earlier outputs), as a failed trial does; a file of that
// name kneeimu did not write stays, in either case.
TEST_F(Batch, ReportOfAnEarlierRunGoesWithItsOutputs) {
    ASSERT_NO_FATAL_FAILURE(two_visits_of_one_walk(24));
    const auto first = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1 --report");
    ASSERT_EQ(first.status, 0) << first.out;
    const char* report_files[] = {"report.html", "report_angle.svg", "report_cycle.svg"};
    const fs::path v1 = dir / "out" / "P1_V1", v2 = dir / "out" / "P1_V2";
    for (const char* f : report_files) ASSERT_TRUE(fs::exists(v1 / f)) << f;
    // P1_V2's report files are now the user's own (same names, not kneeimu's content).
    const std::string own_html = "<html><body>my own notes</body></html>\n";
    const std::string own_svg = "<svg xmlns=\"http://www.w3.org/2000/svg\"/>\n";
    std::ofstream(v2 / "report.html") << own_html;
    std::ofstream(v2 / "report_angle.svg") << own_svg;
    fs::remove(v2 / "report_cycle.svg");
    auto users_files_stay = [&] {
        EXPECT_EQ(slurp(v2 / "report.html"), own_html);
        EXPECT_EQ(slurp(v2 / "report_angle.svg"), own_svg);
    };
    const auto plain = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1");
    ASSERT_EQ(plain.status, 0) << plain.out;
    for (const char* f : report_files) EXPECT_FALSE(fs::exists(v1 / f)) << "stale: " << f;
    EXPECT_TRUE(fs::exists(v1 / "angles.csv"));
    users_files_stay();
    // --report does not replace them either: that trial fails with one line naming the file.
    const auto over = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1 --report --only-row 2");
    EXPECT_EQ(over.status, 1) << over.out;
    EXPECT_NE(over.out.find((v2 / "report.html").string() + ": exists and was not written by kneeimu"), std::string::npos)
        << over.out;
    users_files_stay();
    // A failing trial: kneeimu's report goes with its other outputs, the user's file stays.
    ASSERT_EQ(run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1 --report --only-row 1").status, 0);
    ASSERT_TRUE(fs::exists(v1 / "report.html"));
    fs::remove(p("data/w_thigh.txt"));
    const auto failed = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1");
    EXPECT_EQ(failed.status, 1) << failed.out;
    for (const char* f : report_files) EXPECT_FALSE(fs::exists(v1 / f)) << "left: " << f;
    EXPECT_FALSE(fs::exists(v1 / "angles.csv"));
    users_files_stay();
}

}  // namespace

// What `angle` notes on its terminal goes into the row: no one reads a study's terminal lines. A
// shank file that starts 1 s after the thigh's (its first 100 rows cut) leaves out the thigh's
// first second, on both paths (calibrated from the trial, and from a calibration file, streamed).
TEST_F(Batch, NotesOfATrialAreInItsRow) {
    ASSERT_NO_FATAL_FAILURE(two_visits_of_one_walk(25));
    {
        std::ifstream in(dir / "data" / "w_shank.txt");
        std::ofstream out(dir / "data" / "late_shank.txt");
        std::string line;
        int data_rows = 0;
        while (std::getline(in, line))
            if (line.rfind("//", 0) == 0 || line.rfind("PacketCounter", 0) == 0 || ++data_rows > 100) out << line << '\n';
    }
    ASSERT_EQ(run("calibrate --thigh " + p("data/w_thigh.txt") + " --shank " + p("data/w_shank.txt") + " -o " +
                  p("cal/c.json"))
                  .status,
              0);
    std::ofstream(p("study.csv")) << "patient,visit,thigh,shank,calibration\n"
                                     "P1,V1,data/w_thigh.txt,data/w_shank.txt,\n"
                                     "P1,V2,data/w_thigh.txt,data/late_shank.txt,\n"
                                     "P1,V3,data/w_thigh.txt,data/late_shank.txt,cal/c.json\n";
    const auto r = run("batch " + p("study.csv") + " -o " + p("out") + " --jobs 1");
    ASSERT_EQ(r.status, 0) << r.out;
    const auto rows = read_summary(dir / "out" / "summary.csv");
    ASSERT_EQ(rows.size(), 3u);
    EXPECT_EQ(rows[0].at("notes"), "");
    for (std::size_t i : {1u, 2u}) {
        EXPECT_EQ(rows[i].at("status"), "ok") << rows[i].at("error");
        EXPECT_NE(rows[i].at("notes").find("the first 1.00 s (100 packets) of data/w_thigh.txt (before "
                                           "data/late_shank.txt starts)"),
                  std::string::npos)
            << rows[i].at("notes");
    }
}
