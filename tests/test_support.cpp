// The shared test support itself: the command runner reports what the program did (so the tests that
// use it can fail), and the temporary folder is fresh and removed.
#include <gtest/gtest.h>

#include "support/command.hpp"
#include "support/temp_dir.hpp"

using namespace kneeimu::test;

TEST(Support, RunnerSeparatesStreamsAndKeepsTheExitCode) {
    const auto r = run_shell("echo out; echo err >&2; exit 3");
    EXPECT_EQ(r.status, 3);
    EXPECT_EQ(r.out, "out\n");
    EXPECT_EQ(r.err, "err\n");
    const auto m = run_shell("echo a; echo b >&2; echo c", {.merge_stderr = true});
    EXPECT_EQ(m.out, "a\nb\nc\n");
    EXPECT_TRUE(m.err.empty());
}

TEST(Support, RunnerFeedsStdinAndReportsSignals) {
    std::string big(1 << 20, 'x');  // larger than a pipe's buffer: written while the output is read
    const auto r = run_shell("wc -c", {.stdin_data = big});
    EXPECT_EQ(std::stoul(r.out), big.size());
    EXPECT_EQ(run_shell("kill -TERM $$").status, 128 + SIGTERM);
}

TEST(Support, RunnerNeverDeadlocksOnAProgramThatEchoesItsStdin) {
    // cat fills its stdout pipe while we still write its stdin: the runner must read meanwhile.
    std::string big(8 << 20, 'y');
    const auto r = run_shell("cat", {.stdin_data = big, .timeout_s = 60.0});
    EXPECT_EQ(r.status, 0);
    EXPECT_EQ(r.out.size(), big.size());
}

TEST(Support, RunnerKillsAHungCommandAtItsTimeout) {
    const auto r = run_shell("sleep 30 & wait", {.timeout_s = 0.3});
    EXPECT_EQ(r.status, CommandResult::kTimedOut);
}

TEST(Support, RunnerRunsTheCliUnderTest) {
    const auto r = run_cli("--version");
    EXPECT_EQ(r.status, 0);
    EXPECT_NE(r.out.find("kneeimu"), std::string::npos) << r.out;
}

TEST(Support, TempDirIsFreshAndRemoved) {
    fs::path kept;
    {
        TempDir t("support");
        kept = t.dir;
        EXPECT_TRUE(fs::is_directory(kept));
        EXPECT_TRUE(fs::is_empty(kept));
        write_file(t.p("a.txt"), "hello");
        EXPECT_EQ(slurp(t.p("a.txt")), "hello");
    }
    EXPECT_FALSE(fs::exists(kept));
}
