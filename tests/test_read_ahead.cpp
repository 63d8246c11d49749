// read_ahead (issue 16): a row source read on its own thread gives exactly the rows, and the
// error, of reading it directly: the error at the row where the file has it, after every row before.
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <string>

#include "kneeimu/error.hpp"
#include "kneeimu/read_ahead.hpp"

using namespace kneeimu;

namespace {

// Rows 0..n-1 (counter = row), then an error at row `fail_at` if given.
class CountingRows final : public ImuRowSource {
public:
    CountingRows(std::size_t n, std::size_t fail_at = SIZE_MAX) : n_(n), fail_at_(fail_at) {}
    bool next(ImuRow& row) override {
        if (i_ == fail_at_) throw Error(name_ + ":" + std::to_string(i_ + 1), "bad row");
        if (i_ >= n_) return false;
        row.counter = static_cast<std::int64_t>(i_);
        row.acc_m_s2 = Eigen::Vector3d(static_cast<double>(i_), 1.0, 2.0);
        row.gyr_rad_s = Eigen::Vector3d(0.5, static_cast<double>(i_), 3.0);
        row.line = ++i_;
        return true;
    }
    const std::string& source() const override { return name_; }
    const std::string& device_id() const override { return id_; }
    double rate_hz() const override { return 100.0; }

private:
    std::size_t n_, fail_at_, i_ = 0;
    std::string name_ = "rows.txt", id_ = "00B4ABCD";
};

TEST(ReadAhead, SameRowsAndSourceAsTheSource) {
    for (const std::size_t n : {std::size_t{0}, std::size_t{1}, kReadAheadRows, kReadAheadRows * 5 + 17}) {
        auto rows = read_ahead(std::make_unique<CountingRows>(n));
        EXPECT_EQ(rows->source(), "rows.txt");
        EXPECT_EQ(rows->device_id(), "00B4ABCD");
        EXPECT_EQ(rows->rate_hz(), 100.0);
        ImuRow r;
        std::size_t k = 0;
        while (rows->next(r)) {
            ASSERT_EQ(r.counter, static_cast<std::int64_t>(k));
            ASSERT_EQ(r.acc_m_s2.x(), static_cast<double>(k));
            ASSERT_EQ(r.gyr_rad_s.y(), static_cast<double>(k));
            ASSERT_EQ(r.line, k + 1);
            ++k;
        }
        EXPECT_EQ(k, n);
        EXPECT_FALSE(rows->next(r)) << "stays at the end";
    }
}

TEST(ReadAhead, ErrorAfterTheRowsBeforeIt) {
    const std::size_t fail_at = kReadAheadRows * 2 + 5;
    auto rows = read_ahead(std::make_unique<CountingRows>(fail_at * 2, fail_at));
    ImuRow r;
    std::size_t k = 0;
    try {
        while (rows->next(r)) ++k;
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()), "rows.txt:" + std::to_string(fail_at + 1) + ": bad row");
    }
    EXPECT_EQ(k, fail_at);
}

TEST(ReadAhead, LeftUnreadItStopsItsThread) {
    // Destroyed with the thread waiting for a free block, and with none of its rows taken.
    auto a = read_ahead(std::make_unique<CountingRows>(kReadAheadRows * 50));
    ImuRow r;
    ASSERT_TRUE(a->next(r));
    a.reset();
    auto b = read_ahead(std::make_unique<CountingRows>(kReadAheadRows * 50));
    b.reset();
    SUCCEED();
}

}  // namespace
