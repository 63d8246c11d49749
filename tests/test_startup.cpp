// The kneeimu program's start (issue 16.4, docs/startup.md): what it loads before main, and a lone
// --version, the shortest command, written or failing as every command does.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <regex>
#include <string>

#include "support/command.hpp"

namespace fs = std::filesystem;
using kneeimu::test::run_shell;

// fmt is header-only: the program does not load libfmt.so, and of the C++ runtime only what g++
// links (a sanitizer's runtime brings its own libraries, checked the same way).
TEST(Startup, ProgramLoadsNoLibfmt) {
    const auto r = run_shell("LD_TRACE_LOADED_OBJECTS=1 '" KNEEIMU_CLI "'");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("libc.so"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("libstdc++"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("libfmt"), std::string::npos) << r.out;
}

TEST(Startup, VersionIsOneLine) {
    const auto r = run_shell("'" KNEEIMU_CLI "' --version");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(std::regex_match(r.out, std::regex("kneeimu [0-9]+\\.[0-9]+\\.[0-9]+\n"))) << r.out;
    EXPECT_TRUE(r.err.empty()) << r.err;
}

// A version that cannot be written is an error like any command's output: one line, status 1.
TEST(Startup, VersionToAFullDisk) {
    if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
    const auto r = run_shell("'" KNEEIMU_CLI "' --version > /dev/full");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.err.rfind("kneeimu: error: standard output: write failed: ", 0), 0u) << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
    // The reason is the system's (ENOSPC), not a generic "write error".
    EXPECT_NE(r.err.find(std::strerror(ENOSPC)), std::string::npos) << r.err;
}
