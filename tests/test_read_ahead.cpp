// read_ahead (issue 16): a row source read on its own thread gives exactly the rows, and the
// error, of reading it directly: the error at the row where the file has it, after every row before.
#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/read_ahead.hpp"
#include "kneeimu/simulate.hpp"
#include "support/sim_cases.hpp"
#include "support/temp_dir.hpp"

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

// next_rows (AlignStream's way of reading): whole blocks in place, the same rows as next() gives
// one by one, mixed with next() in any order, and the error after every row before it.
TEST(ReadAhead, NextRowsGivesTheSameRowsAndError) {
    const std::size_t fail_at = kReadAheadRows * 3 + 7;
    auto rows = read_ahead(std::make_unique<CountingRows>(fail_at * 2, fail_at));
    ImuRow scratch, one;
    std::size_t k = 0, calls = 0;
    try {
        while (true) {
            if (++calls % 3 == 0) {  // every third step a single row by next()
                if (!rows->next(one)) break;
                ASSERT_EQ(one.counter, static_cast<std::int64_t>(k));
                ++k;
                continue;
            }
            const std::span<const ImuRow> got = rows->next_rows(scratch);
            if (got.empty()) break;
            ASSERT_LE(got.size(), kReadAheadRows);
            for (const ImuRow& r : got) {
                ASSERT_EQ(r.counter, static_cast<std::int64_t>(k));
                ASSERT_EQ(r.acc_m_s2.x(), static_cast<double>(k));
                ASSERT_EQ(r.gyr_rad_s.y(), static_cast<double>(k));
                ASSERT_EQ(r.line, k + 1);
                ++k;
            }
        }
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()), "rows.txt:" + std::to_string(fail_at + 1) + ": bad row");
    }
    EXPECT_EQ(k, fail_at);
    EXPECT_LT(calls, fail_at / 8) << "blocks, not rows, per call";
}

// A source without blocks: next_rows is next() into the scratch row, one row a call.
TEST(ReadAhead, NextRowsOfAPlainSourceIsOneRow) {
    CountingRows rows(3);
    ImuRow scratch;
    for (std::size_t k = 0; k < 3; ++k) {
        const std::span<const ImuRow> got = rows.next_rows(scratch);
        ASSERT_EQ(got.size(), 1u);
        EXPECT_EQ(got.data(), &scratch);
        EXPECT_EQ(got[0].counter, static_cast<std::int64_t>(k));
    }
    EXPECT_TRUE(rows.next_rows(scratch).empty());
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

// Files large enough for the pipeline to read them on two threads (> 4 MiB each: 10 min at 100 Hz),
// each with a bad value far in: the error is the one reading them one after the other gives.
class TwoThreadErrors : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        const SimResult r = simulate(test::sim_config(SimMotion::Walking, 660.0, SimMounting::Random, 3, 1));
        const test::TempDir d("two_threads_setup");
        write_xsens_text(d.p("thigh.txt"), r.thigh);
        write_xsens_text(d.p("shank.txt"), r.shank);
        thigh_ = new std::string(test::slurp(d.p("thigh.txt")));
        shank_ = new std::string(test::slurp(d.p("shank.txt")));
    }
    static void TearDownTestSuite() {
        delete thigh_;
        delete shank_;
    }
    // The text with line `line` (1-based) given an unreadable Acc_X.
    static std::string broken(const std::string& text, std::size_t line) {
        std::size_t pos = 0;
        for (std::size_t l = 1; l < line; ++l) pos = text.find('\n', pos) + 1;
        const std::size_t acc = text.find('\t', text.find('\t', pos) + 1) + 1;  // after PacketCounter, SampleTimeFine
        return text.substr(0, acc) + "abc" + text.substr(text.find('\t', acc));
    }
    TrialInput input(const std::string& thigh, const std::string& shank) {
        test::write_file(dir_.p("thigh.txt"), thigh);
        test::write_file(dir_.p("shank.txt"), shank);
        TrialInput in;
        in.thigh_path = dir_.p("thigh.txt");
        in.shank_path = dir_.p("shank.txt");
        return in;
    }
    static std::string error_of(const std::function<void()>& f) {
        try {
            f();
        } catch (const Error& e) {
            return e.what();
        }
        return "no error";
    }
    static std::string streamed(const TrialInput& in) {
        return error_of([&] {
            PairSources src = open_pair(in);
            AlignStream stream(*src.thigh, *src.shank, src.align);
            std::vector<AlignedChunk> chunks;
            while (stream.next(chunks)) {
            }
        });
    }
    test::TempDir dir_{"two_threads"};
    static inline std::string* thigh_ = nullptr;
    static inline std::string* shank_ = nullptr;
};

TEST_F(TwoThreadErrors, WholeReadsReportTheThighFirst) {
    ASSERT_GT(thigh_->size(), std::size_t{4} << 20);
    const TrialInput in = input(broken(*thigh_, 60000), broken(*shank_, 30000));
    EXPECT_EQ(error_of([&] { read_aligned(in); }), in.thigh_path + ":60000: column Acc_X: cannot read 'abc' as a number");
    const TrialInput shank_only = input(*thigh_, broken(*shank_, 30000));
    EXPECT_EQ(error_of([&] { read_aligned(shank_only); }),
              shank_only.shank_path + ":30000: column Acc_X: cannot read 'abc' as a number");
}

TEST_F(TwoThreadErrors, StreamedReadsReportTheRowMetFirst) {
    // Rows are taken in turn: the shank's bad row 30000 comes before the thigh's 60000, and the
    // thigh's 30000 before the shank's 30001.
    const TrialInput in = input(broken(*thigh_, 60000), broken(*shank_, 30000));
    EXPECT_EQ(streamed(in), in.shank_path + ":30000: column Acc_X: cannot read 'abc' as a number");
    const TrialInput both = input(broken(*thigh_, 30000), broken(*shank_, 30001));
    EXPECT_EQ(streamed(both), both.thigh_path + ":30000: column Acc_X: cannot read 'abc' as a number");
}

}  // namespace
