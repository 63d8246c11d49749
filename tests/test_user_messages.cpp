// Issue 15.8: messages a user can act on. A file that cannot be opened says why (the system's
// reason); a calibration recording too short names its file; docs/formats.md's mapping example
// works when copied; the progress line of a long command appears on a terminal only.
#include <fcntl.h>
#include <pty.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "kneeimu/angles_csv.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/command.hpp"
#include "support/sim_cases.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;
using kneeimu::test::run_cli;
using kneeimu::test::run_cli_split;
using kneeimu::test::write_file;

namespace {

class Messages : public kneeimu::test::TempDirTest {};

std::size_t count_lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

// A message is one line whatever text it quotes: every control byte of the place or the reason is
// shown escaped (\t \n \r by name, the others as \xNN), so what() neither ends at a NUL nor
// breaks the line; other bytes (UTF-8) are kept.
TEST(ErrorText, ControlBytesAreShownEscaped) {
    using namespace std::string_literals;
    const Error e("a\nb.txt:3"s, "cannot read '1\0\x01\x1f\x7f\t\r' (\xC3\xA9)"s);
    EXPECT_EQ(std::string(e.what()), "a\\nb.txt:3: cannot read '1\\x00\\x01\\x1f\\x7f\\t\\r' (\xC3\xA9)");
    EXPECT_EQ(e.where(), "a\\nb.txt:3");
    EXPECT_EQ(e.reason(), "cannot read '1\\x00\\x01\\x1f\\x7f\\t\\r' (\xC3\xA9)");
    // Escaping twice changes nothing (an Error made from another's text).
    EXPECT_EQ(std::string(Error(e.where(), e.reason()).what()), e.what());
    // The parser's messages and the system's quote arguments and paths: escaped the same way.
    auto r = run_cli("angle --side \"$(printf 'le\\033ft')\" --calibration c --thigh a --shank b -o x.csv");
    EXPECT_EQ(r.status, 2);
    EXPECT_EQ(r.out, "kneeimu: error: --side: 'le\\x1bft' is not allowed: use one of left, right\n");
    r = run_cli("info \"$(printf '/no\\007such')\"");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.out, "kneeimu: error: /no\\x07such: no such file\n");
}

TEST_F(Messages, AFileThatCannotBeOpenedSaysWhy) {
    // No such file, and a reason only the system knows (a symbolic link to itself).
    fs::create_symlink(p("loop.json"), p("loop.json"));
    write_file(p("t.txt"), "x");
    for (const auto& [file, why] : {std::pair{p("missing.json"), std::string("no such file")},
                                    std::pair{p("loop.json"), std::string("cannot open for reading: Too many levels of "
                                                                          "symbolic links")},
                                    std::pair{p("t.txt") + "/c.json", std::string("no such file")}}) {
        const auto r = run_cli(fmt::format("angle --calibration {} --thigh {} --shank {} -o {}", file, p("t.txt"),
                                           p("t.txt"), p("a.csv")));
        EXPECT_EQ(r.status, 1) << r.out;
        EXPECT_EQ(r.out, "kneeimu: error: " + file + ": " + why + "\n");
    }
    // Permission denied: only where permissions bind (not for root).
    write_file(p("locked.json"), "{}");
    ::chmod(p("locked.json").c_str(), 0);
    if (::access(p("locked.json").c_str(), R_OK) != 0) {
        const auto r = run_cli(fmt::format("gait --angles {} -o {}", p("locked.json"), p("g.json")));
        EXPECT_EQ(r.out, "kneeimu: error: " + p("locked.json") + ": cannot open for reading: permission denied\n");
    }
    // Writing: a folder that is not there.
    const auto r = run_cli(fmt::format("simulate --duration 1 -o {}", p("nodir/sim")));
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("the folder " + p("nodir") + " does not exist"), std::string::npos) << r.out;
    EXPECT_EQ(count_lines(r.out), 1u) << r.out;
}

TEST_F(Messages, ACalibrationRecordingOfAFewSamplesNamesItsFiles) {
    SimConfig c = test::sim_config(SimMotion::Calibration, 0.03, SimMounting::Upright, 1, 2);
    write_simulation(simulate(c), p("tiny"));
    const auto r = run_cli(fmt::format("calibrate --thigh {0}_thigh.txt --shank {0}_shank.txt -o {1}", p("tiny"),
                                       p("cal.json")));
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_EQ(r.out.rfind("kneeimu: error: " + p("tiny") + "_thigh.txt: calibration recording has only ", 0), 0u) << r.out;
    EXPECT_EQ(count_lines(r.out), 1u) << r.out;
    // The same as an Xsens multi-sensor export (--recording and ids, no --thigh): the file resolved is named.
    fs::copy_file(p("tiny_thigh.txt"), p("rec-000_00B4AAAA.txt"));
    fs::copy_file(p("tiny_shank.txt"), p("rec-000_00B4BBBB.txt"));
    const auto x = run_cli(fmt::format("calibrate --recording {} --thigh-id 00B4AAAA --shank-id 00B4BBBB -o {}", p("rec"),
                                       p("cal.json")));
    EXPECT_EQ(x.status, 1) << x.out;
    EXPECT_EQ(x.out.rfind("kneeimu: error: " + p("rec-000_00B4AAAA.txt") + ": calibration recording has only ", 0), 0u)
        << x.out;
}

// docs/formats.md's mapping example, copied literally from the documentation: its comments are comments.
TEST_F(Messages, TheDocsMappingExampleWorksWhenCopied) {
    const fs::path docs = fs::path(__FILE__).parent_path().parent_path() / "docs" / "formats.md";
    std::ifstream f(docs);
    ASSERT_TRUE(f) << docs;
    std::string line, example;
    bool in = false;
    while (std::getline(f, line)) {
        if (line.find("`--mapping FILE`") != std::string::npos) {
            in = true;
            continue;
        }
        if (!in) continue;
        if (line.rfind("      ", 0) == 0) example += line.substr(6) + "\n";
        else if (!example.empty()) break;
    }
    ASSERT_NE(example.find("recording="), std::string::npos) << example;
    ASSERT_NE(example.find('#'), std::string::npos) << "the example should show its comments: " << example;
    write_file(p("mapping.txt"), example);
    const DeviceMapping m = read_device_mapping(p("mapping.txt"));
    EXPECT_EQ(m.thigh, "00B4227B");
    EXPECT_EQ(m.shank, "00B421AF");
    EXPECT_EQ(m.recording, p("MT_012005D6_031"));
}

// A slow angles.csv: the header now, the rows after `delay` (a FIFO: gait waits for them).
void feed_slowly(const std::string& fifo, const std::string& text, std::chrono::milliseconds delay) {
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd < 0) return;
    const auto nl = text.find('\n') + 1;
    (void)!::write(fd, text.data(), nl);
    std::this_thread::sleep_for(delay);
    for (std::size_t at = nl; at < text.size();) {
        const ssize_t n = ::write(fd, text.data() + at, text.size() - at);
        if (n <= 0) break;
        at += static_cast<std::size_t>(n);
    }
    ::close(fd);
}

std::string walking_angles_csv() {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 1, 2));
    const auto& t = sim.truth.time_s;
    const auto& f = sim.truth.knee_flexion_rad;
    std::string text = kAnglesCsvHeader;
    // The shank rate as angles.csv holds it: g2 . j2 (a stand-in, the flexion's rate, peaks twice
    // a stride, which the gait stage now warns of).
    for (std::size_t k = 1; k + 1 < t.size(); ++k)
        text += fmt::format("{:.4f},{:.3f},,,{:.3f},0\n", t[k], f[k] * kDegPerRad,
                            sim.shank.gyr_rad_s[k].dot(sim.truth.j_shank) * kDegPerRad);
    return text;
}

TEST_F(Messages, ProgressOnATerminalOnly) {
    const std::string csv = walking_angles_csv();
    const std::string fifo = p("angles.fifo");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const auto delay = std::chrono::milliseconds(2500);
    // Not a terminal (a pipe, as in every other test): no progress, not a byte of it.
    {
        std::thread writer(feed_slowly, fifo, csv, delay);
        const auto r = run_cli_split(fmt::format("gait --angles {} -o {}", fifo, p("g1.json")));
        writer.join();
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(r.err, "");
        EXPECT_EQ(r.out.find('\r'), std::string::npos) << r.out;
    }
    // A terminal (a pseudo-terminal): the line "kneeimu gait: reading ..., N s", rewritten with \r,
    // erased before the results.
    int master = -1;
    const std::string out = p("g2.json");
    const pid_t pid = ::forkpty(&master, nullptr, nullptr, nullptr);
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::execl(KNEEIMU_CLI, KNEEIMU_CLI, "gait", "--angles", fifo.c_str(), "-o", out.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    std::thread writer(feed_slowly, fifo, csv, delay);
    std::string seen;
    char buf[4096];
    for (ssize_t n; (n = ::read(master, buf, sizeof buf)) > 0;) seen.append(buf, static_cast<std::size_t>(n));
    writer.join();
    int status = 0;
    ::waitpid(pid, &status, 0);
    ::close(master);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << seen;
    const std::string line = "\rkneeimu gait: reading " + fifo + ", 1 s\033[K";
    EXPECT_NE(seen.find(line), std::string::npos) << seen;
    // Erased before the results are printed, and nothing of it after.
    const auto erase = seen.find("\r\033[K");
    ASSERT_NE(erase, std::string::npos) << seen;
    EXPECT_GT(erase, seen.find(line));
    EXPECT_EQ(seen.find("kneeimu gait:", erase), std::string::npos) << seen;
    EXPECT_NE(seen.find("gait written to", erase), std::string::npos) << seen;
}

}  // namespace
