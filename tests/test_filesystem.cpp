// What kneeimu does to the file system (issue 18 items 2, 4, 5, 11, 14; docs/security.md):
// outputs replace only regular files the user may write, keep their mode, are committed all
// together or not at all, never overwrite each other, leave no temporary behind (also on SIGINT),
// and a write error on standard output is an error. Run as an unprivileged user: where root would
// mask a check (a 0444 file is writable by root) the check is skipped with a message and the
// decision is tested through replace_refusal instead.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/output_files.hpp"
#include "support/command.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using kneeimu::detail::OutputFile;

namespace {

using kneeimu::test::slurp;

/// kneeimu ARGS, stdout and stderr apart; stdout to the file `stdout_to` when given.
kneeimu::test::CommandResult run(const std::string& args, const std::string& stdout_to = "") {
    return kneeimu::test::run_shell(std::string(KNEEIMU_CLI) + " " + args + (stdout_to.empty() ? "" : " >" + stdout_to) +
                                    " </dev/null");
}

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

/// Files kneeimu's writer leaves while it works (.kneeimu-XXXXXX) or its earlier versions did (*.tmp-*).
std::vector<std::string> temporaries(const fs::path& dir) {
    std::vector<std::string> v;
    for (const auto& e : fs::recursive_directory_iterator(dir)) {
        const std::string n = e.path().filename().string();
        if (n.rfind(".kneeimu-", 0) == 0 || n.find(".tmp-") != std::string::npos) v.push_back(e.path().string());
    }
    return v;
}

mode_t mode_of(const fs::path& p) {
    struct stat st {};
    EXPECT_EQ(::lstat(p.c_str(), &st), 0) << p;
    return st.st_mode;
}

mode_t process_umask() {
    const mode_t m = ::umask(022);
    ::umask(m);
    return m;
}

auto writer(const std::string& text) {
    return [text](std::ostream& o) { o << text; };
}

class Fs : public kneeimu::test::TempDirTest {
protected:
    void put(const std::string& name, const std::string& text) const { std::ofstream(p(name), std::ios::binary) << text; }
    /// A short simulated walk and its angles.csv (for gait): angles.csv in dir.
    void make_angles() {
        ASSERT_EQ(run("simulate --motion walking --duration 12 --mounting-seed 3 -o " + p("w")).status, 0);
        ASSERT_EQ(run("simulate --motion calibration --duration 12 --mounting-seed 3 -o " + p("c")).status, 0);
        auto r = run("calibrate --thigh " + p("c_thigh.txt") + " --shank " + p("c_shank.txt") + " -o " + p("cal.json"));
        ASSERT_EQ(r.status, 0) << r.err;
        r = run("angle --calibration " + p("cal.json") + " --thigh " + p("w_thigh.txt") + " --shank " + p("w_shank.txt") +
                    " -o " + p("angles.csv"));
        ASSERT_EQ(r.status, 0) << r.err;
    }
};

// ---- The decision, without the file system (testable as root) ----------------------------------

TEST(ReplaceRefusal, OnlyNothingOrAWritableRegularFile) {
    using kneeimu::detail::replace_refusal;
    EXPECT_EQ(replace_refusal(false, 0, false), "");
    EXPECT_EQ(replace_refusal(true, S_IFREG | 0644, true), "");
    EXPECT_NE(replace_refusal(true, S_IFREG | 0444, false).find("read-only"), std::string::npos);
    EXPECT_NE(replace_refusal(true, S_IFDIR | 0755, true).find("directory"), std::string::npos);
    EXPECT_NE(replace_refusal(true, S_IFLNK | 0777, true).find("symbolic link"), std::string::npos);
    EXPECT_NE(replace_refusal(true, S_IFCHR | 0666, true).find("character device"), std::string::npos);
    EXPECT_NE(replace_refusal(true, S_IFBLK | 0660, true).find("block device"), std::string::npos);
    EXPECT_NE(replace_refusal(true, S_IFIFO | 0644, true).find("FIFO"), std::string::npos);
    EXPECT_NE(replace_refusal(true, S_IFSOCK | 0755, true).find("socket"), std::string::npos);
    // /dev/null as lstat sees it: refused whoever runs the test (as root the rename would succeed).
    struct stat st {};
    ASSERT_EQ(::lstat("/dev/null", &st), 0);
    EXPECT_NE(replace_refusal(true, st.st_mode, true).find("character device"), std::string::npos);
}

// ---- The writer on the file system --------------------------------------------------------------

TEST_F(Fs, NonRegularOutputsAreRefusedAndKept) {
    using kneeimu::detail::write_atomically;
    ASSERT_EQ(::mkfifo(p("fifo").c_str(), 0644), 0);
    put("target.txt", "the user's file\n");
    fs::create_symlink(p("target.txt"), p("link"));
    fs::create_directory(p("folder"));
    const int sock = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    const std::string sp = p("sock");
    ASSERT_LT(sp.size(), sizeof addr.sun_path);
    std::copy(sp.begin(), sp.end(), addr.sun_path);
    ASSERT_EQ(::bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    const std::pair<const char*, const char*> cases[] = {
        {"fifo", "FIFO"}, {"link", "symbolic link"}, {"folder", "directory"}, {"sock", "socket"}};
    for (const auto& [name, word] : cases) {
        try {
            write_atomically(p(name), writer("x"));
            ADD_FAILURE() << name << " was replaced";
        } catch (const kneeimu::Error& e) {
            EXPECT_NE(std::string(e.what()).find(p(name)), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
        }
    }
    ::close(sock);
    EXPECT_TRUE(S_ISFIFO(mode_of(p("fifo"))));
    EXPECT_TRUE(S_ISLNK(mode_of(p("link"))));
    EXPECT_TRUE(S_ISSOCK(mode_of(p("sock"))));
    EXPECT_EQ(slurp(p("target.txt")), "the user's file\n");
    EXPECT_TRUE(temporaries(dir).empty());

    // The same through the command line: -o naming a FIFO or a device is one line, exit 1.
    const auto r = run("simulate --duration 2 -o " + p("s"));
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(run("calibrate --thigh " + p("s_thigh.txt") + " --shank " + p("s_shank.txt") + " -o " + p("fifo")).status,
              1);
    const auto d = run("calibrate --thigh " + p("s_thigh.txt") + " --shank " + p("s_shank.txt") + " -o /dev/null");
    EXPECT_EQ(d.status, 1) << d.err;
    EXPECT_NE(d.err.find("/dev/null: is a character device"), std::string::npos) << d.err;
    EXPECT_EQ(lines(d.err), 1u) << d.err;
    EXPECT_TRUE(S_ISCHR(mode_of("/dev/null")));
}

TEST_F(Fs, ReplacedFileKeepsItsModeNewFileGetsTheUmaskDefault) {
    using kneeimu::detail::write_atomically;
    put("private.json", "old");
    fs::permissions(p("private.json"), fs::perms::owner_read | fs::perms::owner_write);
    write_atomically(p("private.json"), writer("new"));
    EXPECT_EQ(slurp(p("private.json")), "new");
    EXPECT_EQ(mode_of(p("private.json")) & 07777, 0600u);
    write_atomically(p("fresh.json"), writer("x"));
    EXPECT_EQ(mode_of(p("fresh.json")) & 07777, 0666u & ~process_umask());
}

TEST_F(Fs, ReadOnlyFileIsNotReplaced) {
    put("ro.csv", "keep");
    fs::permissions(p("ro.csv"), fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
    if (::geteuid() == 0) {
        // Root may write a 0444 file: check as the unprivileged user nobody, in a child.
        const pid_t pid = ::fork();
        ASSERT_GE(pid, 0);
        if (pid == 0) {
            if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(77);
            try {
                kneeimu::detail::write_atomically(p("ro.csv"), writer("new"));
                ::_exit(1);
            } catch (const kneeimu::Error& e) {
                ::_exit(std::string(e.what()).find("is read-only") != std::string::npos ? 0 : 2);
            }
        }
        int st = 0;
        ASSERT_EQ(::waitpid(pid, &st, 0), pid);
        ASSERT_TRUE(WIFEXITED(st));
        if (WEXITSTATUS(st) == 77) GTEST_SKIP() << "running as root and cannot become nobody: decision tested in ReplaceRefusal";
        EXPECT_EQ(WEXITSTATUS(st), 0) << "1: replaced, 2: another error";
        EXPECT_EQ(slurp(p("ro.csv")), "keep");
        return;
    }
    try {
        kneeimu::detail::write_atomically(p("ro.csv"), writer("new"));
        ADD_FAILURE() << "a read-only file was replaced";
    } catch (const kneeimu::Error& e) {
        EXPECT_NE(std::string(e.what()).find("is read-only"), std::string::npos) << e.what();
    }
    EXPECT_EQ(slurp(p("ro.csv")), "keep");
    EXPECT_TRUE(temporaries(dir).empty());
}

TEST_F(Fs, LongValidFileNamesCanBeWritten) {
    // 250 and 255 (NAME_MAX) characters: the temporary's name must not be longer than the target's.
    for (std::size_t n : {250u, 255u}) {
        const std::string name = std::string(n - 4, 'a') + ".csv";
        ASSERT_NO_THROW(kneeimu::detail::write_atomically(p(name), writer("ok"))) << n;
        EXPECT_EQ(slurp(p(name)), "ok");
    }
    const auto r = run("simulate --duration 2 -o " + p("s"));
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string out = p(std::string(245, 'c') + ".json");
    const auto c = run("calibrate --force --thigh " + p("s_thigh.txt") + " --shank " + p("s_shank.txt") + " -o " + out);
    EXPECT_EQ(c.err.find("File name too long"), std::string::npos) << c.err;
}

TEST_F(Fs, AllOrNothing) {
    using kneeimu::detail::write_all_atomically;
    put("a.json", "old a");
    // The second output cannot be written (its folder does not exist): the first is unchanged.
    try {
        write_all_atomically({{p("a.json"), writer("new a")}, {p("nofolder/b.csv"), writer("b")}});
        ADD_FAILURE() << "no error";
    } catch (const kneeimu::Error& e) {
        EXPECT_NE(std::string(e.what()).find("nofolder"), std::string::npos) << e.what();
    }
    EXPECT_EQ(slurp(p("a.json")), "old a");
    // A writer failing halfway: nothing at either target changes.
    EXPECT_THROW(write_all_atomically({{p("a.json"), writer("new a")},
                                       {p("c.csv"), [](std::ostream& o) {
                                            o << "half";
                                            throw kneeimu::Error("c.csv", "input broke off");
                                        }}}),
                 kneeimu::Error);
    EXPECT_EQ(slurp(p("a.json")), "old a");
    EXPECT_FALSE(fs::exists(p("c.csv")));
    // Two outputs naming one file (also by another route): an error before anything is written.
    fs::create_directory(p("sub"));
    try {
        write_all_atomically({{p("d.json"), writer("1")}, {p("sub/../d.json"), writer("2")}});
        ADD_FAILURE() << "no error";
    } catch (const kneeimu::Error& e) {
        EXPECT_NE(std::string(e.what()).find("same file"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(p("d.json")));
    fs::create_hard_link(p("a.json"), p("hard.json"));
    EXPECT_THROW(write_all_atomically({{p("a.json"), writer("1")}, {p("hard.json"), writer("2")}}), kneeimu::Error);
    EXPECT_EQ(slurp(p("a.json")), "old a");
    // Success: both replaced.
    write_all_atomically({{p("a.json"), writer("new a")}, {p("e.csv"), writer("e")}});
    EXPECT_EQ(slurp(p("a.json")), "new a");
    EXPECT_EQ(slurp(p("e.csv")), "e");
    EXPECT_TRUE(temporaries(dir).empty());
    EXPECT_EQ(kneeimu::detail::live_temporary_count(), 0);
}

TEST_F(Fs, SignalRemovesTheLiveTemporaries) {
    // A child with a registered temporary gets SIGINT: it dies of SIGINT and the file is gone.
    const std::string tmp = p(".kneeimu-test");
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        std::ofstream(tmp) << "partial";
        kneeimu::detail::register_temporary(tmp);
        ::raise(SIGINT);
        ::_exit(0);  // not reached
    }
    int st = 0;
    ASSERT_EQ(::waitpid(pid, &st, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(st));
    EXPECT_EQ(WTERMSIG(st), SIGINT);
    EXPECT_FALSE(fs::exists(tmp));
}

TEST_F(Fs, AngleKilledWithSigintLeavesNoTemporary) {
    // A long trial: angle writes angles.csv as it goes; SIGINT while its temporary exists.
    ASSERT_EQ(run("simulate --motion walking --duration 600 --rate 200 -o " + p("long")).status, 0);
    ASSERT_EQ(run("simulate --motion calibration --duration 12 -o " + p("c")).status, 0);
    ASSERT_EQ(run("calibrate --thigh " + p("c_thigh.txt") + " --shank " + p("c_shank.txt") + " -o " + p("cal.json"))
                  .status,
              0);
    fs::create_directory(p("out"));
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        const int null = ::open("/dev/null", O_WRONLY);
        ::dup2(null, 1);
        ::dup2(null, 2);
        const std::string cal = p("cal.json"), th = p("long_thigh.txt"), sh = p("long_shank.txt"), out = p("out/kill_a.csv");
        ::execl(KNEEIMU_CLI, KNEEIMU_CLI, "angle", "--calibration", cal.c_str(), "--thigh", th.c_str(), "--shank",
                sh.c_str(), "-o", out.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    bool seen = false;
    for (int i = 0; i < 20000 && !seen; ++i) {
        seen = !temporaries(p("out")).empty();
        if (!seen) std::this_thread::sleep_for(std::chrono::microseconds(500));
        int st = 0;
        if (!seen && ::waitpid(pid, &st, WNOHANG) == pid) GTEST_SKIP() << "angle finished before its temporary was seen";
    }
    ASSERT_TRUE(seen);
    ::kill(pid, SIGINT);
    int st = 0;
    ASSERT_EQ(::waitpid(pid, &st, 0), pid);
    EXPECT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGINT) << "status " << st;
    EXPECT_TRUE(temporaries(p("out")).empty()) << temporaries(p("out")).front();
    EXPECT_FALSE(fs::exists(p("out/kill_a.csv")));
}

TEST_F(Fs, FileSizeLimitIsAWriteErrorNotADeathWithATemporaryLeft) {
    // `ulimit -f` (a quota-like limit): the write past it used to kill the process (SIGXFSZ), its
    // temporary left behind. Now: one error line naming the output and the reason, exit 1, no file.
    make_angles();  // angles.csv of 12 s is ~60 KB: over a 20-block (10 240-byte) limit
    fs::create_directory(p("out"));
    const auto r = kneeimu::test::run_shell("ulimit -f 20 && exec " + std::string(KNEEIMU_CLI) + " angle --calibration " +
                                            p("cal.json") + " --thigh " + p("w_thigh.txt") + " --shank " +
                                            p("w_shank.txt") + " -o " + p("out/a.csv") + " </dev/null");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find(p("out/a.csv") + ": write failed: File too large"), std::string::npos) << r.err;
    EXPECT_TRUE(temporaries(p("out")).empty()) << temporaries(p("out")).front();
    EXPECT_FALSE(fs::exists(p("out/a.csv")));
}

// ---- Commands: outputs against outputs, all-or-nothing, standard output ------------------------

TEST_F(Fs, OutputsOfOneCommandMayNotOverwriteEachOther) {
    make_angles();
    auto r = run("gait --angles " + p("angles.csv") + " -o " + p("g.json") + " --strides " + p("g.json"));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find("g.json"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(p("g.json")));
    // The report over the strides file (h.json -> h_strides.csv).
    r = run("gait --angles " + p("angles.csv") + " -o " + p("h.json") + " --report " + p("h_strides.csv"));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("h_strides.csv"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(p("h.json")));
    EXPECT_FALSE(fs::exists(p("h_strides.csv")));
    // angle: -o and --report the same, or -o over the report's figure.
    const std::string in = " --calibration " + p("cal.json") + " --thigh " + p("w_thigh.txt") + " --shank " + p("w_shank.txt");
    r = run("angle" + in + " -o " + p("x.csv") + " --report " + p("x.csv"));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_FALSE(fs::exists(p("x.csv")));
    r = run("angle" + in + " -o " + p("r_angle.svg") + " --report " + p("r.html"));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("r_angle.svg"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(p("r_angle.svg")));
    // Through a symbolic link to the folder: still the same file.
    fs::create_directory_symlink(dir, p("alias"));
    r = run("gait --angles " + p("angles.csv") + " -o " + p("k.json") + " --strides " + p("alias/k.json"));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_FALSE(fs::exists(p("k.json")));
}

TEST_F(Fs, GaitJsonIsNotWrittenWhenTheStridesFileCannotBe) {
    make_angles();
    auto r = run("gait --angles " + p("angles.csv") + " -o " + p("g.json") + " --strides " + p("nofolder/s.csv"));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("nofolder"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(p("g.json")));
    // A strides path that is a directory: refused before anything is computed.
    fs::create_directory(p("sdir"));
    r = run("gait --angles " + p("angles.csv") + " -o " + p("g.json") + " --strides " + p("sdir"));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("is a directory"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(p("g.json")));
    r = run("gait --angles " + p("angles.csv") + " -o " + p("g.json"));
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(p("g.json")) && fs::exists(p("g_strides.csv")));
    EXPECT_TRUE(temporaries(dir).empty());
}

TEST_F(Fs, SimulateWritesAllFourFilesOrNone) {
    fs::create_directory(p("s_truth.json"));  // the last of the four cannot be written
    auto r = run("simulate --duration 2 -o " + p("s"));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("s_truth.json: is a directory"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(p("s_thigh.txt")));
    EXPECT_FALSE(fs::exists(p("s_truth.csv")));
    fs::remove(p("s_truth.json"));
    r = run("simulate --duration 2 -o " + p("s"));
    EXPECT_EQ(r.status, 0) << r.err;
    for (const char* f : {"s_thigh.txt", "s_shank.txt", "s_truth.csv", "s_truth.json"}) EXPECT_TRUE(fs::exists(p(f))) << f;
    EXPECT_TRUE(temporaries(dir).empty());
}

TEST_F(Fs, WriteErrorOnStandardOutputIsAnError) {
    if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
    make_angles();
    auto r = run("info " + p("w_thigh.txt"), "/dev/full");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("standard output"), std::string::npos) << r.err;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    r = run("gait --angles " + p("angles.csv") + " -o " + p("g.json"), "/dev/full");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("standard output"), std::string::npos) << r.err;
    // A closed pipe ends quietly (what `| head` does).
    const std::string cmd = std::string(KNEEIMU_CLI) + " info " + p("w_thigh.txt") + " 2>" + p("err.txt") + " | true";
    std::system(cmd.c_str());
    EXPECT_EQ(slurp(p("err.txt")), "");
}

// ---- gait.json read back: types checked, the field named -----------------------------------------

TEST_F(Fs, GaitJsonFieldOfTheWrongTypeIsNamed) {
    make_angles();
    ASSERT_EQ(run("gait --angles " + p("angles.csv") + " -o " + p("g.json")).status, 0);
    ASSERT_NO_THROW(kneeimu::load_gait_json(p("g.json")));
    auto j = nlohmann::json::parse(slurp(p("g.json")));
    ASSERT_FALSE(j["walk_over_time"]["windows"].empty());
    auto expect_field = [&](nlohmann::json doc, const std::string& field, const std::string& what) {
        std::ofstream(p("bad.json")) << doc.dump();
        try {
            kneeimu::load_gait_json(p("bad.json"));
            ADD_FAILURE() << field << " accepted";
        } catch (const kneeimu::Error& e) {
            EXPECT_EQ(std::string(e.what()), p("bad.json") + ": " + field + ": expected " + what);
        }
    };
    auto a = j;
    a["excluded_stride_count"] = "<img src=x onerror=alert(1)>";
    expect_field(a, "excluded_stride_count", "a number");
    a = j;
    a["walk_over_time"]["windows"][0]["end_s"] = "<script>alert(1)</script>";
    expect_field(a, "walk_over_time.windows[0].end_s", "a number");
    a = j;
    a["strides"][0]["activity"] = 3;
    expect_field(a, "strides[0].activity", "a string");
    a = j;
    a["excluded_by_reason"] = "derived from excluded_strides: not read";
    a["strides"][0]["activity"] = "stair_ascent";
    put("ok.json", a.dump());
    EXPECT_NO_THROW(kneeimu::load_gait_json(p("ok.json")));
    a = j;
    a["mean_curve_deg"][50] = "x";
    expect_field(a, "mean_curve_deg[50]", "a number");
    a = j;
    a["right"] = j;
    a["right"]["stride_time_s"]["mean"] = true;
    expect_field(a, "right.stride_time_s.mean", "a number");
    // Undetermined numbers are written as null: accepted.
    a = j;
    a["cadence_steps_per_min"] = nullptr;
    std::ofstream(p("null.json")) << a.dump();
    EXPECT_NO_THROW(kneeimu::load_gait_json(p("null.json")));
}

}  // namespace
