// Tests of the align stage on synthetic recordings with known signals, and on shared data.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "shared_data.hpp"

using kneeimu::align;
using kneeimu::AlignedSegment;
using kneeimu::AlignOptions;
using kneeimu::Error;
using kneeimu::ImuRecording;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Linear in the counter, different per component and sensor, nowhere zero in the tests' ranges.
Eigen::Vector3d acc_of(double c, double s) { return {1.0 + 0.01 * c * s, -2.0 - 0.02 * c, 9.0 + 0.005 * c}; }
Eigen::Vector3d gyr_of(double c, double s) { return {0.5 + 0.001 * c, -0.3 - 0.002 * c * s, 0.7 + 0.0001 * c}; }

/// A recording of counters [first, last] minus `lost`, with the linear signal of sensor `s`.
/// `signal_offset` is added to the counter before evaluating the signal (for wrapped counters).
ImuRecording make(const std::string& name, std::int64_t first, std::int64_t last, double s,
                  const std::vector<std::int64_t>& lost = {}, double rate = 100.0,
                  std::int64_t signal_offset = 0) {
    ImuRecording r;
    r.source = name;
    r.rate_hz = rate;
    std::size_t line = 6;
    for (std::int64_t c = first; c <= last; ++c, ++line) {
        if (std::find(lost.begin(), lost.end(), c) != lost.end()) continue;
        r.counter.push_back(c);
        r.acc_m_s2.push_back(acc_of(static_cast<double>(c + signal_offset), s));
        r.gyr_rad_s.push_back(gyr_of(static_cast<double>(c + signal_offset), s));
        r.line.push_back(line);
    }
    return r;
}

std::size_t row_of(const ImuRecording& r, std::int64_t counter) {
    const auto it = std::find(r.counter.begin(), r.counter.end(), counter);
    EXPECT_NE(it, r.counter.end()) << counter;
    return static_cast<std::size_t>(it - r.counter.begin());
}

std::vector<std::int64_t> range(std::int64_t a, std::int64_t b) {
    std::vector<std::int64_t> v;
    for (std::int64_t c = a; c <= b; ++c) v.push_back(c);
    return v;
}

template <class F>
Error expect_error(F&& f) {
    try { f(); } catch (const Error& e) { return e; }  // any other exception fails the test as it is
    ADD_FAILURE() << "expected kneeimu::Error, nothing was thrown";
    return Error("", "");
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// Every sample of `seg` equals the linear signals at its counter (thigh s=1, shank s=2).
void expect_signal(const AlignedSegment& seg, std::int64_t signal_offset = 0) {
    ASSERT_EQ(seg.thigh_acc_m_s2.size(), seg.size());
    ASSERT_EQ(seg.thigh_gyr_rad_s.size(), seg.size());
    ASSERT_EQ(seg.shank_acc_m_s2.size(), seg.size());
    ASSERT_EQ(seg.shank_gyr_rad_s.size(), seg.size());
    for (std::size_t k = 0; k < seg.size(); ++k) {
        const double c = static_cast<double>(seg.first_counter + static_cast<std::int64_t>(k) + signal_offset);
        ASSERT_TRUE(seg.thigh_acc_m_s2[k].isApprox(acc_of(c, 1), 1e-12)) << "k=" << k;
        ASSERT_TRUE(seg.thigh_gyr_rad_s[k].isApprox(gyr_of(c, 1), 1e-12)) << "k=" << k;
        ASSERT_TRUE(seg.shank_acc_m_s2[k].isApprox(acc_of(c, 2), 1e-12)) << "k=" << k;
        ASSERT_TRUE(seg.shank_gyr_rad_s[k].isApprox(gyr_of(c, 2), 1e-12)) << "k=" << k;
    }
}

}  // namespace

TEST(Align, CompleteRecordingsPassThrough) {
    const auto segs = align(make("thigh.txt", 100, 199, 1), make("shank.txt", 100, 199, 2));
    ASSERT_EQ(segs.size(), 1u);
    const auto& s = segs[0];
    EXPECT_EQ(s.size(), 100u);
    EXPECT_EQ(s.first_counter, 100);
    EXPECT_DOUBLE_EQ(s.t0_s, 0.0);
    EXPECT_DOUBLE_EQ(s.rate_hz, 100.0);
    EXPECT_DOUBLE_EQ(s.time_s(99), 0.99);
    for (auto f : s.flags) EXPECT_EQ(f, 0);
    expect_signal(s);
}

TEST(Align, LostPacketsInterpolatedAndFlagged) {
    const auto thigh = make("thigh.txt", 100, 199, 1, {150, 151, 152});
    const auto shank = make("shank.txt", 100, 199, 2, {120});
    const auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    const auto& s = segs[0];
    ASSERT_EQ(s.size(), 100u);
    expect_signal(s);  // exact for a linear signal
    for (std::size_t k = 0; k < s.size(); ++k) {
        const std::int64_t c = 100 + static_cast<std::int64_t>(k);
        const bool lost = c == 120 || (c >= 150 && c <= 152);
        EXPECT_EQ(s.flags[k], lost ? kneeimu::kFlagLostPacket : 0) << "counter " << c;
    }
}

TEST(Align, NonFiniteValuesInterpolatedFlaggedNeverZero) {
    auto thigh = make("thigh.txt", 100, 199, 1);
    auto shank = make("shank.txt", 100, 199, 2);
    shank.gyr_rad_s[row_of(shank, 160)].y() = kNaN;
    shank.acc_m_s2[row_of(shank, 161)].x() = kInf;
    thigh.acc_m_s2[row_of(thigh, 170)] = Eigen::Vector3d::Constant(kNaN);
    thigh.gyr_rad_s[row_of(thigh, 171)].z() = -kInf;
    thigh.gyr_rad_s[row_of(thigh, 172)].z() = kNaN;
    const auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    const auto& s = segs[0];
    ASSERT_EQ(s.size(), 100u);
    expect_signal(s);  // also proves nothing became 0: the signals are far from 0
    for (std::size_t k = 0; k < s.size(); ++k) {
        const std::int64_t c = 100 + static_cast<std::int64_t>(k);
        const bool bad = c == 160 || c == 161 || (c >= 170 && c <= 172);
        EXPECT_EQ(s.flags[k], bad ? kneeimu::kFlagBadValue : 0) << "counter " << c;
        EXPECT_TRUE(s.thigh_acc_m_s2[k].allFinite() && s.shank_gyr_rad_s[k].allFinite());
    }
    EXPECT_NE(s.shank_gyr_rad_s[60].y(), 0.0);
}

TEST(Align, GapAtTheLimitIsBridged) {
    // 25 lost packets at 100 Hz = 0.25 s = max_gap_s: bridged
    const auto segs = align(make("thigh.txt", 100, 199, 1, range(130, 154)), make("shank.txt", 100, 199, 2));
    ASSERT_EQ(segs.size(), 1u);
    EXPECT_EQ(segs[0].size(), 100u);
    expect_signal(segs[0]);
    // 26: too long
    EXPECT_THROW(align(make("thigh.txt", 100, 199, 1, range(130, 155)), make("shank.txt", 100, 199, 2)), Error);
}

TEST(Align, LongGapIsAnErrorNamingTheCounters) {
    const auto thigh = make("thigh.txt", 100, 199, 1);
    const auto shank = make("shank.txt", 100, 199, 2, range(130, 179));  // 50 lost = 0.5 s
    const Error e = expect_error([&] { align(thigh, shank); });
    // The row before the gap is counter 129, line 6 + 29
    EXPECT_EQ(e.where(), "shank.txt:35");
    EXPECT_TRUE(contains(e.reason(), "50 packets lost between PacketCounter 129 and 180 (0.50 s at 100 Hz)"))
        << e.what();
    EXPECT_TRUE(contains(e.reason(), "--split")) << e.what();

    AlignOptions opt;
    opt.max_gap_s = 0.6;
    EXPECT_EQ(align(thigh, shank, opt).size(), 1u);
}

// The limit is on the stretch without a sample where both sensors are valid (what a live path can
// hold): two short holes of the two sensors in turn, 31 samples together, are one gap too long.
TEST(Align, HolesOfTheTwoSensorsInTurnAreOneGap) {
    const auto thigh = make("thigh.txt", 100, 199, 1, range(130, 145));  // 16 lost
    const auto shank = make("shank.txt", 100, 199, 2, range(146, 160));  // 15 lost, right after
    EXPECT_EQ(align(thigh, make("shank.txt", 100, 199, 2)).size(), 1u);   // each alone is bridged
    EXPECT_EQ(align(make("thigh.txt", 100, 199, 1), shank).size(), 1u);
    const Error e = expect_error([&] { align(thigh, shank); });
    EXPECT_EQ(e.where(), "thigh.txt:35");  // the valid sample before it: counter 129
    EXPECT_TRUE(contains(e.reason(), "31 samples between PacketCounter 129 and 161 without a sample where both "
                                     "sensors are valid"))
        << e.what();
    AlignOptions opt;
    opt.split = true;
    const auto segs = align(thigh, shank, opt);
    ASSERT_EQ(segs.size(), 2u);
    EXPECT_EQ(segs[0].first_counter, 100);
    EXPECT_EQ(segs[0].size(), 30u);
    EXPECT_EQ(segs[1].first_counter, 161);
    EXPECT_EQ(segs[1].size(), 39u);
    for (const auto& seg : segs) expect_signal(seg);
}

TEST(Align, LongBadRunIsAnErrorNamingTheLines) {
    auto thigh = make("thigh.txt", 100, 199, 1);
    for (std::int64_t c = 140; c < 170; ++c) thigh.gyr_rad_s[row_of(thigh, c)].x() = kNaN;
    const Error e = expect_error([&] { align(thigh, make("shank.txt", 100, 199, 2)); });
    EXPECT_EQ(e.where(), "thigh.txt:46");
    EXPECT_TRUE(contains(e.reason(), "30 bad values (NaN/Inf) from line 46 to 75")) << e.what();
}

TEST(Align, SplitAtLongGaps) {
    const auto thigh = make("thigh.txt", 100, 199, 1, range(130, 179));
    const auto shank = make("shank.txt", 100, 199, 2, {185});
    AlignOptions opt;
    opt.split = true;
    const auto segs = align(thigh, shank, opt);
    ASSERT_EQ(segs.size(), 2u);
    EXPECT_EQ(segs[0].size(), 30u);  // 100..129
    EXPECT_EQ(segs[0].first_counter, 100);
    EXPECT_DOUBLE_EQ(segs[0].t0_s, 0.0);
    EXPECT_EQ(segs[1].size(), 20u);  // 180..199
    EXPECT_EQ(segs[1].first_counter, 180);
    EXPECT_NEAR(segs[1].t0_s, 0.8, 1e-12);
    EXPECT_EQ(segs[1].flags[5], kneeimu::kFlagLostPacket);  // shank 185 still bridged
    for (const auto& s : segs) expect_signal(s);
}

TEST(Align, SplitDropsPiecesShorterThanTwoSamples) {
    auto lost = range(130, 159);
    auto more = range(161, 190);
    lost.insert(lost.end(), more.begin(), more.end());  // only counter 160 survives between them
    AlignOptions opt;
    opt.split = true;
    const auto segs = align(make("thigh.txt", 100, 199, 1, lost), make("shank.txt", 100, 199, 2), opt);
    ASSERT_EQ(segs.size(), 2u);
    EXPECT_EQ(segs[0].first_counter, 100);
    EXPECT_EQ(segs[1].first_counter, 191);
    EXPECT_EQ(segs[1].size(), 9u);
}

TEST(Align, HolesAtTheEndsAreTrimmed) {
    auto thigh = make("thigh.txt", 100, 199, 1);
    for (std::int64_t c = 100; c < 103; ++c) thigh.acc_m_s2[row_of(thigh, c)].z() = kNaN;
    // shank: a long NaN run at the start of the common range is trimmed, not an error
    auto shank = make("shank.txt", 90, 199, 2, {195});
    for (std::int64_t c = 90; c < 160; ++c) shank.gyr_rad_s[row_of(shank, c)].x() = kNaN;
    for (std::int64_t c = 198; c <= 199; ++c) shank.acc_m_s2[row_of(shank, c)].y() = kNaN;
    const auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    const auto& s = segs[0];
    EXPECT_EQ(s.first_counter, 160);
    EXPECT_NEAR(s.t0_s, 0.60, 1e-12);  // since counter 100, the first common one
    EXPECT_EQ(s.size(), 38u);           // 160..197: the NaN at 198, 199 trimmed away
    EXPECT_EQ(s.flags.front(), 0);
    EXPECT_EQ(s.flags.back(), 0);
    EXPECT_EQ(s.flags[195 - 160], kneeimu::kFlagLostPacket);
    expect_signal(s);
}

TEST(Align, OnlyTheOverlapIsKept) {
    const auto segs = align(make("thigh.txt", 100, 299, 1), make("shank.txt", 150, 400, 2));
    ASSERT_EQ(segs.size(), 1u);
    EXPECT_EQ(segs[0].first_counter, 150);
    EXPECT_EQ(segs[0].size(), 150u);
    EXPECT_DOUBLE_EQ(segs[0].t0_s, 0.0);
    expect_signal(segs[0]);
}

// What is left out of each recording when they only partly overlap, for a note: the packets before
// the first common counter and after the last one, per sensor (on the thigh's counter scale for
// wrapped shank counters); the same from AlignStream at the end of the rows.
TEST(Align, PartialOverlapSaysWhatWasLeftOut) {
    kneeimu::AlignTrim t;
    align(make("thigh.txt", 100, 299, 1), make("shank.txt", 150, 400, 2, {399}), {}, &t);
    EXPECT_EQ(t.thigh_start_packets, 50);
    EXPECT_EQ(t.thigh_end_packets, 0);
    EXPECT_EQ(t.shank_start_packets, 0);
    EXPECT_EQ(t.shank_end_packets, 101);  // 300..400, the lost 399 among them
    EXPECT_DOUBLE_EQ(t.rate_hz, 100.0);
    EXPECT_TRUE(t.any());
    align(make("thigh.txt", 100, 199, 1), make("shank.txt", 100, 199, 2), {}, &t);
    EXPECT_FALSE(t.any());
    // The shank's counters from after a 65535 -> 0 wrap, the thigh's from before it.
    align(make("thigh.txt", 65530, 65600, 1), make("shank.txt", 3, 100, 2, {}, 100.0, 65536), {}, &t);
    EXPECT_EQ(t.thigh_start_packets, 9);
    EXPECT_EQ(t.shank_end_packets, 65636 - 65600);
    EXPECT_EQ(t.thigh_end_packets + t.shank_start_packets, 0);
    // Streamed in small chunks: known once the rows are read.
    const ImuRecording a = make("thigh.txt", 0, 999, 1), b = make("shank.txt", 300, 1200, 2);
    kneeimu::RecordingView va(a), vb(b);
    kneeimu::AlignStream stream(va, vb, {}, 64);
    std::vector<kneeimu::AlignedChunk> chunks;
    while (stream.next(chunks)) {
    }
    EXPECT_EQ(stream.trimmed().thigh_start_packets, 300);
    EXPECT_EQ(stream.trimmed().shank_end_packets, 201);  // 1000..1200
    EXPECT_EQ(stream.trimmed().thigh_end_packets + stream.trimmed().shank_start_packets, 0);
}

// No common counter: the error names the file that starts after the other ends (it was always
// the thigh's), and the other file in its reason.
TEST(Align, NoOverlapIsAnErrorNamingTheLateFile) {
    Error e = expect_error([&] { align(make("thigh.txt", 100, 199, 1), make("shank.txt", 300, 399, 2)); });
    EXPECT_EQ(e.where(), "shank.txt");
    EXPECT_TRUE(contains(e.reason(), "thigh.txt")) << e.what();
    EXPECT_TRUE(contains(e.reason(), "300..399") && contains(e.reason(), "100..199")) << e.what();
    EXPECT_TRUE(contains(e.reason(), "shank recording starts after the thigh recording ends")) << e.what();
    e = expect_error([&] { align(make("thigh.txt", 300, 399, 1), make("shank.txt", 100, 199, 2)); });
    EXPECT_EQ(e.where(), "thigh.txt");
    EXPECT_TRUE(contains(e.reason(), "shank.txt")) << e.what();
    EXPECT_TRUE(contains(e.reason(), "thigh recording starts after the shank recording ends")) << e.what();
}

// Common counters but no sample valid in both: the file without any finite sample there is
// named; both files when each has some but never at the same counter, or neither has any.
TEST(Align, NoFiniteCommonSampleNamesTheFileAtFault) {
    auto nan_rows = [](ImuRecording r, std::int64_t from, std::int64_t to) {
        for (std::size_t i = 0; i < r.counter.size(); ++i)
            if (r.counter[i] >= from && r.counter[i] <= to) r.gyr_rad_s[i].x() = kNaN;
        return r;
    };
    // The shank is NaN where the two overlap (100..149), finite after the thigh ended.
    Error e = expect_error([&] { align(make("thigh.txt", 0, 149, 1), nan_rows(make("shank.txt", 100, 299, 2), 100, 149)); });
    EXPECT_EQ(e.where(), "shank.txt");
    EXPECT_TRUE(contains(e.reason(), "100..149") && contains(e.reason(), "thigh.txt")) << e.what();
    e = expect_error([&] { align(nan_rows(make("thigh.txt", 0, 149, 1), 0, 149), make("shank.txt", 100, 299, 2)); });
    EXPECT_EQ(e.where(), "thigh.txt");
    EXPECT_TRUE(contains(e.reason(), "100..149") && contains(e.reason(), "shank.txt")) << e.what();
    // Each valid on every other counter, in turn: neither alone is at fault.
    ImuRecording t = make("thigh.txt", 0, 99, 1), s = make("shank.txt", 0, 99, 2);
    for (std::size_t i = 0; i < 100; ++i) (i % 2 ? t : s).acc_m_s2[i].z() = kNaN;
    e = expect_error([&] { align(t, s); });
    EXPECT_EQ(e.where(), "thigh.txt and shank.txt");
    EXPECT_TRUE(contains(e.reason(), "50 and 50 rows with finite values")) << e.what();
    e = expect_error([&] { align(nan_rows(make("thigh.txt", 0, 99, 1), 0, 99), nan_rows(make("shank.txt", 0, 99, 2), 0, 99)); });
    EXPECT_EQ(e.where(), "thigh.txt and shank.txt");
    EXPECT_TRUE(contains(e.reason(), "in either file")) << e.what();
}

TEST(Align, RatesMustAgree) {
    EXPECT_NO_THROW(align(make("thigh.txt", 0, 99, 1, {}, 100.0), make("shank.txt", 0, 99, 2, {}, 100.4)));
    const Error e =
        expect_error([&] { align(make("thigh.txt", 0, 99, 1, {}, 100.0), make("shank.txt", 0, 99, 2, {}, 60.0)); });
    EXPECT_EQ(e.where(), "thigh.txt");
    EXPECT_TRUE(contains(e.reason(), "100 Hz") && contains(e.reason(), "60 Hz") && contains(e.reason(), "shank.txt"))
        << e.what();
}

TEST(Align, WrappedCounters) {
    // Both unwrapped by the reader across 65535 -> 0, with a lost packet at the wrap.
    {
        const auto segs = align(make("thigh.txt", 65500, 65600, 1, {65536}), make("shank.txt", 65510, 65620, 2));
        ASSERT_EQ(segs.size(), 1u);
        EXPECT_EQ(segs[0].first_counter, 65510);
        EXPECT_EQ(segs[0].size(), 91u);
        EXPECT_EQ(segs[0].flags[65536 - 65510], kneeimu::kFlagLostPacket);
        expect_signal(segs[0]);
    }
    // The shank file started after the wrap (its first counter reads 3), the thigh before it.
    {
        const auto segs = align(make("thigh.txt", 65530, 65600, 1),
                                make("shank.txt", 3, 100, 2, {}, 100.0, /*signal_offset=*/65536));
        ASSERT_EQ(segs.size(), 1u);
        EXPECT_EQ(segs[0].first_counter, 65539);
        EXPECT_EQ(segs[0].size(), 65600u - 65539u + 1u);
        EXPECT_NEAR(segs[0].t0_s, 0.0, 1e-12);
        expect_signal(segs[0]);
    }
    // ...and the other way round.
    {
        const auto segs = align(make("thigh.txt", 3, 100, 1, {}, 100.0, 65536), make("shank.txt", 65530, 65600, 2));
        ASSERT_EQ(segs.size(), 1u);
        EXPECT_EQ(segs[0].first_counter, 3);
        EXPECT_EQ(segs[0].size(), 65600u - 65539u + 1u);
        expect_signal(segs[0], 65536);
    }
}

TEST(Align, MalformedRecordings) {
    auto bad = make("thigh.txt", 0, 9, 1);
    bad.counter[5] = bad.counter[4];
    EXPECT_EQ(expect_error([&] { align(bad, make("shank.txt", 0, 9, 2)); }).where(), "thigh.txt:11");
    ImuRecording empty;
    empty.source = "shank.txt";
    empty.rate_hz = 100;
    EXPECT_EQ(expect_error([&] { align(make("thigh.txt", 0, 9, 1), empty); }).where(), "shank.txt");
    // Nowhere valid together: error, not an empty result
    auto nan_shank = make("shank.txt", 0, 9, 2);
    for (auto& g : nan_shank.gyr_rad_s) g.x() = kNaN;
    EXPECT_THROW(align(make("thigh.txt", 0, 9, 1), nan_shank), Error);
}

// Reads a shared recording's thigh and shank files (relative to ../shared).
std::pair<ImuRecording, ImuRecording> read_shared(const std::string& thigh_file, const std::string& shank_file) {
    return {kneeimu::read_xsens_text(kneeimu::test::shared_path(thigh_file)),
            kneeimu::read_xsens_text(kneeimu::test::shared_path(shank_file))};
}

TEST(AlignShared, Trial031ThighShank) {
    const std::string dir = "data/xsens-formats/trial031/";
    KNEEIMU_REQUIRE_SHARED(dir + "MT_012005D6_031-000_00B4227B.txt");
    const auto [thigh, shank] = read_shared(dir + "MT_012005D6_031-000_00B4227B.txt", dir + "MT_012005D6_031-000_00B421AF.txt");
    const auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    EXPECT_EQ(segs[0].first_counter, 3583);
    EXPECT_EQ(segs[0].size(), 6951u - 3583u + 1u);
    for (auto f : segs[0].flags) ASSERT_EQ(f, 0);
    EXPECT_EQ(segs[0].thigh_acc_m_s2[0], thigh.acc_m_s2[0]);
    EXPECT_EQ(segs[0].shank_gyr_rad_s.back(), shank.gyr_rad_s.back());
}

TEST(AlignShared, NeuraWalkLeft) {
    const std::string dir = "data/neura-walk-left/";
    KNEEIMU_REQUIRE_SHARED(dir + "S02-Trial-Walk-1-000_00B40C45.txt");
    const auto [thigh, shank] = read_shared(dir + "S02-Trial-Walk-1-000_00B40C45.txt", dir + "S02-Trial-Walk-1-000_00B40C44.txt");
    const auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    EXPECT_EQ(segs[0].size(), 2503u);
    EXPECT_EQ(segs[0].first_counter, 27626);
    for (std::size_t k = 0; k < segs[0].size(); ++k) {
        ASSERT_EQ(segs[0].thigh_gyr_rad_s[k], thigh.gyr_rad_s[k]);
        ASSERT_EQ(segs[0].shank_acc_m_s2[k], shank.acc_m_s2[k]);
    }
}
