// Two files whose counters come from time columns (generic CSV, APDM) are paired on their clocks:
// a shank file that starts 1.5 s after the thigh's used to be paired from its first row with the
// thigh's first row, 1.5 s apart, and `angle` printed a knee angle 33 deg RMS from the truth
// (-22..53 deg instead of 0..70) without a word, while its note said the thigh's *last* 1.5 s
// were left out.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angles_csv.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/command.hpp"
#include "support/sim_cases.hpp"
#include "support/temp_dir.hpp"

using namespace kneeimu;

namespace {

constexpr const char* kColumns = "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
constexpr double kRate_hz = 100.0;

class TimeColumns : public test::TempDirTest {
protected:
    /// Rows [from, rec.size()) of `rec` as a generic CSV whose time column reads clock_s at row 0.
    std::string csv(const std::string& name, const ImuRecording& rec, std::size_t from, double clock_s) const {
        std::string s = "t,ax,ay,az,gx,gy,gz\n";
        for (std::size_t i = from; i < rec.size(); ++i) {
            const auto& a = rec.acc_m_s2[i];
            const auto& g = rec.gyr_rad_s[i];
            s += fmt::format("{:.4f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n",
                             clock_s + static_cast<double>(i) / kRate_hz, a[0], a[1], a[2], g[0], g[1], g[2]);
        }
        std::ofstream(p(name), std::ios::binary) << s;
        return p(name);
    }
    static ReadOptions generic() {
        ReadOptions o;
        o.columns = kColumns;
        return o;
    }
    static test::CommandResult cli(const std::string& args) {
        return test::run_cli_split(args, {.stdin_data = {}, .timeout_s = 120.0});
    }
};

}  // namespace

TEST_F(TimeColumns, AShankThatStartsLaterIsPairedOnTheClock) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 2, 3));
    const std::size_t late = 150;  // the shank's file starts 1.5 s after the thigh's
    const ImuRecording thigh = read_imu(csv("thigh.csv", sim.thigh, 0, 100.0), generic());
    const ImuRecording shank = read_imu(csv("shank.csv", sim.shank, late, 100.0), generic());
    ASSERT_DOUBLE_EQ(thigh.clock_start_s, 100.0);
    ASSERT_DOUBLE_EQ(shank.clock_start_s, 101.5);

    AlignTrim trim;
    const auto segs = align(thigh, shank, {}, &trim);
    ASSERT_EQ(segs.size(), 1u);
    const AlignedSegment& s = segs.front();
    ASSERT_EQ(s.size(), sim.thigh.size() - late);
    for (std::size_t k : {std::size_t{0}, std::size_t{700}, s.size() - 1}) {
        EXPECT_LT((s.thigh_gyr_rad_s[k] - sim.thigh.gyr_rad_s[k + late]).norm(), 1e-6) << k;
        EXPECT_LT((s.shank_gyr_rad_s[k] - sim.shank.gyr_rad_s[k + late]).norm(), 1e-6) << k;
    }
    EXPECT_EQ(trim.thigh_start_packets, static_cast<std::int64_t>(late));
    EXPECT_EQ(trim.thigh_end_packets + trim.shank_start_packets + trim.shank_end_packets, 0);
}

// The same for APDM CSV (older layout, Time in seconds): its counters come from the time column too.
TEST_F(TimeColumns, ApdmFilesArePairedOnTheirClocks) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 10.0, SimMounting::Upright, 2, 3));
    auto apdm = [&](const std::string& name, const ImuRecording& rec, std::size_t from) {
        const std::string n = name.substr(0, 1);  // the sensor's label
        std::string s = fmt::format("Test Name:,t\nSample Rate:,100,Hz\nTime,{0}/Acceleration/X,{0}/Acceleration/Y,"
                                    "{0}/Acceleration/Z,{0}/Angular Velocity/X,{0}/Angular Velocity/Y,"
                                    "{0}/Angular Velocity/Z\n",
                                    n);
        for (std::size_t i = from; i < rec.size(); ++i) {
            const auto& a = rec.acc_m_s2[i];
            const auto& g = rec.gyr_rad_s[i];
            s += fmt::format("{:.4f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n", 1000.0 + static_cast<double>(i) / kRate_hz,
                             a[0], a[1], a[2], g[0], g[1], g[2]);
        }
        std::ofstream(p(name), std::ios::binary) << s;
        return p(name);
    };
    const ImuRecording thigh = read_imu(apdm("thigh.csv", sim.thigh, 0));
    const ImuRecording shank = read_imu(apdm("shank.csv", sim.shank, 150));
    EXPECT_NEAR(thigh.clock_start_s, 1000.0, 1e-9);
    EXPECT_NEAR(shank.clock_start_s, 1001.5, 1e-9);
    const auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    ASSERT_EQ(segs.front().size(), sim.thigh.size() - 150);
    EXPECT_LT((segs.front().thigh_gyr_rad_s[0] - sim.thigh.gyr_rad_s[150]).norm(), 1e-6);
    EXPECT_LT((segs.front().shank_gyr_rad_s[0] - sim.shank.gyr_rad_s[150]).norm(), 1e-6);
}

TEST_F(TimeColumns, ClockOffsetsOfLessThanASampleAreRounded) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 5.0, SimMounting::Upright, 2, 3));
    // The shank's clock reads 4 ms more at the same instant: the nearest sample, not a shift.
    const ImuRecording thigh = read_imu(csv("thigh.csv", sim.thigh, 0, 7.0), generic());
    const ImuRecording shank = read_imu(csv("shank.csv", sim.shank, 0, 7.004), generic());
    const auto segs = align(thigh, shank);
    ASSERT_EQ(segs.size(), 1u);
    EXPECT_EQ(segs.front().size(), sim.thigh.size());
    EXPECT_LT((segs.front().shank_gyr_rad_s[300] - sim.shank.gyr_rad_s[300]).norm(), 1e-6);
}

TEST_F(TimeColumns, DisjointClocksAreRefusedNamingTheLaterFile) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 5.0, SimMounting::Upright, 2, 3));
    const ImuRecording thigh = read_imu(csv("thigh.csv", sim.thigh, 0, 5000.0), generic());
    const ImuRecording shank = read_imu(csv("shank.csv", sim.shank, 0, 12.0), generic());
    try {
        align(thigh, shank);
        FAIL() << "aligned files whose times do not overlap";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_EQ(m.rfind(p("thigh.csv") + ": no common time with " + p("shank.csv"), 0), 0u) << m;
        EXPECT_NE(m.find("5000.000..5004.990 s here, 12.000..16.990 s there"), std::string::npos) << m;
        EXPECT_NE(m.find("not on one clock"), std::string::npos) << m;
    }
}

// End to end: the knee angle from the offset files is the truth's, from the common start on.
TEST_F(TimeColumns, AngleOfOffsetFilesFollowsTheTruth) {
    const SimResult cal = simulate(test::sim_config(SimMotion::Calibration, 40.0, SimMounting::Upright, 2, 3));
    const SimResult walk = simulate(test::sim_config(SimMotion::Walking, 30.0, SimMounting::Upright, 2, 3));
    const std::size_t late = 150;
    const std::string c = fmt::format("--columns {} --gyr-unit rad/s --acc-unit m/s^2", kColumns);
    const auto calr = cli(fmt::format("calibrate --thigh {} --shank {} {} -o {}", csv("ct.csv", cal.thigh, 0, 0.0),
                                      csv("cs.csv", cal.shank, 0, 0.0), c, p("cal.json")));
    ASSERT_EQ(calr.status, 0) << calr.err;
    const auto r = cli(fmt::format("angle --thigh {} --shank {} {} --calibration {} -o {}",
                                   csv("wt.csv", walk.thigh, 0, 30.0), csv("ws.csv", walk.shank, late, 30.0), c,
                                   p("cal.json"), p("angles.csv")));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("the first 1.50 s (150 packets) of " + p("wt.csv")), std::string::npos) << r.err;
    const AnglesCsv angles = load_angles_csv(p("angles.csv"));
    ASSERT_EQ(angles.size(), walk.thigh.size() - late);
    double se = 0.0;
    for (std::size_t k = 0; k < angles.size(); ++k) {
        const double e = angles.knee_flexion_deg[k] - walk.truth.knee_flexion_rad[k + late] * kDegPerRad;
        se += e * e;
    }
    EXPECT_LT(std::sqrt(se / static_cast<double>(angles.size())), 3.0);  // paired by row: 33 deg
}

// Counters of different kinds share no time: a PacketCounter that starts at 65000 and a shank file's
// counters from its time column (or its row order) were compared as one axis, which dropped the
// thigh's first 5.36 s and paired the rest 5.36 s apart (beyond TimingCheck's +-5 s) without a word.
// They are paired from their first rows, and the note says so.
TEST_F(TimeColumns, CountersOfDifferentKindsArePairedFromTheirFirstRowsWithANote) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 2, 3));
    ASSERT_GT(sim.thigh.counter.front(), 60000);  // the simulator starts near the 16-bit wrap
    write_xsens_text(p("thigh.txt"), sim.thigh);
    const ImuRecording thigh = read_imu(p("thigh.txt"));
    ASSERT_EQ(thigh.counter_origin, CounterOrigin::packet_counter);

    auto rows_csv = [&](const std::string& name, const ImuRecording& rec) {  // no counter, no time
        std::string rows = "ax,ay,az,gx,gy,gz\n";
        for (std::size_t i = 0; i < rec.size(); ++i) {
            const auto& a = rec.acc_m_s2[i];
            const auto& g = rec.gyr_rad_s[i];
            rows += fmt::format("{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n", a[0], a[1], a[2], g[0], g[1], g[2]);
        }
        std::ofstream(p(name), std::ios::binary) << rows;
        return p(name);
    };
    rows_csv("shank_rows.csv", sim.shank);
    ReadOptions by_row;
    by_row.columns = "acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
    by_row.rate_hz = kRate_hz;
    const ImuRecording shank_rows = read_imu(p("shank_rows.csv"), by_row);
    ASSERT_EQ(shank_rows.counter_origin, CounterOrigin::row_number);
    const ImuRecording shank_time = read_imu(csv("shank_time.csv", sim.shank, 0, 7.0), generic());
    ASSERT_EQ(shank_time.counter_origin, CounterOrigin::time_column);

    for (const ImuRecording* shank : {&shank_rows, &shank_time}) {
        SCOPED_TRACE(shank->source);
        AlignTrim trim;
        const auto segs = align(thigh, *shank, {}, &trim);
        ASSERT_EQ(segs.size(), 1u);
        const AlignedSegment& s = segs.front();
        ASSERT_EQ(s.size(), sim.thigh.size());
        for (std::size_t k : {std::size_t{0}, std::size_t{700}, s.size() - 1})
            EXPECT_LT((s.shank_gyr_rad_s[k] - sim.shank.gyr_rad_s[k]).norm(), 1e-6) << k;
        EXPECT_TRUE(trim.paired_from_first_rows);
        const auto n = pairing_notice(trim, "t.txt", "s.csv");
        ASSERT_TRUE(n);
        EXPECT_NE(n->text.find("t.txt has a packet counter and s.csv "), std::string::npos) << n->text;
        EXPECT_NE(n->text.find("first rows were taken as simultaneous"), std::string::npos) << n->text;
    }
    // Two files of row order alone are paired from their first rows as before, without the note.
    AlignTrim trim;
    align(read_imu(rows_csv("thigh_rows.csv", sim.thigh), by_row), shank_rows, {}, &trim);
    EXPECT_FALSE(trim.paired_from_first_rows);

}

// Times rounded to whole milliseconds or microseconds alternate between two steps (60 Hz: 16 and 17
// ms; 128 Hz: 7812 and 7813 us). The rate was 1 / the median step: 58.8 Hz at 60 Hz (an error 0.43 s
// in), 125 Hz at 120 Hz (a lost packet every 0.2 s interpolated), 127.992 Hz at 128 Hz (an error
// after 61 s). It is the mean period of the steps near the median.
TEST_F(TimeColumns, TimesRoundedToWholeUnitsGiveTheRateAndNoLostPackets) {
    for (const auto& [rate_hz, unit, scale] : {std::tuple{60.0, "ms", 1e3}, std::tuple{120.0, "ms", 1e3},
                                               std::tuple{128.0, "us", 1e6}}) {
        SCOPED_TRACE(fmt::format("{} Hz in {}", rate_hz, unit));
        const std::size_t n = static_cast<std::size_t>(150.0 * rate_hz);
        std::string s = "t,ax,ay,az,gx,gy,gz\n";
        for (std::size_t i = 0; i < n; ++i)
            s += fmt::format("{:.0f},0.1,0.2,9.8,0.01,0.02,0.03\n",
                             std::round(static_cast<double>(i) / rate_hz * scale));
        std::ofstream(p("rounded.csv"), std::ios::binary) << s;
        ReadOptions o = generic();
        o.time_unit = unit;
        const ImuRecording r = read_imu(p("rounded.csv"), o);
        EXPECT_NEAR(r.rate_hz, rate_hz, 1e-3 * rate_hz);
        ASSERT_EQ(r.size(), n);
        EXPECT_EQ(r.counter.back() - r.counter.front(), static_cast<std::int64_t>(n) - 1);  // no packet lost
    }
}
