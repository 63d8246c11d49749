#pragma once
// The one temporary-folder fixture and file helpers of the tests: a fresh folder per test (named by
// process and test, so parallel ctest runs never share one), removed afterwards.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

namespace kneeimu::test {

namespace fs = std::filesystem;

inline std::string slurp(const fs::path& path) {
    std::ifstream f(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

inline void write_file(const fs::path& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

/// A folder of its own for one test: dir, and p("name") for a path in it.
class TempDir {
public:
    explicit TempDir(const std::string& tag) {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir = fs::temp_directory_path() /
              ("kneeimu_" + tag + "_" + std::to_string(::getpid()) + "_" + (info ? std::string(info->name()) : "x"));
        fs::remove_all(dir);
        fs::create_directories(dir);
    }
    ~TempDir() {
        std::error_code ec;
        fs::permissions(dir, fs::perms::owner_all, fs::perm_options::add, ec);  // tests that made it read-only
        fs::remove_all(dir, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    std::string p(const std::string& name) const { return (dir / name).string(); }
    fs::path dir;
};

/// Fixture form: class MyTest : public kneeimu::test::TempDirTest {}; then TEST_F(MyTest, ...) uses p("x").
class TempDirTest : public ::testing::Test {
protected:
    void SetUp() override { tmp_ = std::make_unique<TempDir>("test"); dir = tmp_->dir; }
    void TearDown() override { tmp_.reset(); }
    std::string p(const std::string& name) const { return (dir / name).string(); }
    fs::path dir;

private:
    std::unique_ptr<TempDir> tmp_;
};

}  // namespace kneeimu::test
