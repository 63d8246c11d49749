// angles.csv is written by a fixed-point formatter (issue 16); these tests pin that its bytes are
// exactly what fmt's "{:.4f}" / "{:.3f}" formatting (the writer before it) gives for the same values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/angles_csv.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/sim_cases.hpp"
#include "support/temp_dir.hpp"
#include "util/fixed_format.hpp"

using namespace kneeimu;

namespace {

std::string fixed(double v, int digits) {
    std::string s;
    detail::append_fixed(s, v, digits);
    return s;
}

void expect_as_fmt(double v, int digits) {
    ASSERT_EQ(fixed(v, digits), fmt::format("{:.{}f}", v, digits)) << fmt::format("v = {:.17g}", v);
}

TEST(FixedFormat, EdgeCasesAsFmt) {
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    const std::vector<double> values{0.0, -0.0, 1e-300, -1e-300, 4e-324, -4e-324, 0.00004, -0.00004, 0.00005,
                                     -0.00005, 0.00006, -0.00006, 0.0005, -0.0005, 0.5, -0.5, 1.5, 2.5, 0.12345,
                                     0.12355, -0.12345, 1.00005, 2.00005, 179.99995, -179.99995, 12.34565, 1e10, -1e10,
                                     1.125e11, 1e15, -1e15, 1e16, 1e20, -1e300, 1.7976931348623157e308, nan, -nan, inf,
                                     -inf, 9.99995, 99.9995, 0.9999499999999999, 0.99995, 0.99994999, 1234.56785};
    for (const double v : values)
        for (int d : {3, 4}) expect_as_fmt(v, d);
}

TEST(FixedFormat, HalfwayAndNearHalfwayAsFmt) {
    // (k + 1/2) / 10^d and its neighbours one and two ulps away: exact ties in decimal are rarely
    // exact in binary, so both roundings occur.
    std::mt19937_64 rng(16);
    std::uniform_int_distribution<std::int64_t> k_of(-100'000'000, 100'000'000);
    for (int d : {3, 4}) {
        const double scale = std::pow(10.0, d);
        for (int i = 0; i < 20000; ++i) {
            double v = (static_cast<double>(k_of(rng)) + 0.5) / scale;
            expect_as_fmt(v, d);
            for (int step = 0; step < 2; ++step) {
                v = std::nextafter(v, 1e300);
                expect_as_fmt(v, d);
            }
            v = (static_cast<double>(k_of(rng)) + 0.5) / scale;
            for (int step = 0; step < 2; ++step) {
                v = std::nextafter(v, -1e300);
                expect_as_fmt(v, d);
            }
        }
    }
}

TEST(FixedFormat, RandomValuesOfEveryMagnitudeAsFmt) {
    std::mt19937_64 rng(1616);
    std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
    std::uniform_int_distribution<int> exponent(-12, 18);
    std::uniform_int_distribution<std::uint64_t> bits;
    for (int i = 0; i < 200000; ++i) {
        const double v = mantissa(rng) * std::pow(10.0, exponent(rng));
        expect_as_fmt(v, 4);
        expect_as_fmt(v, 3);
    }
    for (int i = 0; i < 20000; ++i) {  // any bit pattern: subnormals, NaNs with payloads, huge values
        const std::uint64_t b = bits(rng);
        double v;
        std::memcpy(&v, &b, sizeof v);
        expect_as_fmt(v, 4);
    }
}

// The rows of a simulated trial: the writer's bytes equal the old fmt formatting of the same values.
TEST(AnglesCsvFormat, SimulatedTrialRowsAsFmt) {
    const SimResult r = simulate(test::sim_config(SimMotion::Walking, 20.0, SimMounting::Random, 3, 1));
    const std::vector<AlignedSegment> segs = align(r.thigh, r.shank);
    const SimResult c = simulate(test::sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 3, 1));
    const Calibration cal = calibrate(align(c.thigh, c.shank).front());
    const AlignedSegment& seg = segs.front();
    std::vector<KneeAngleSample> angles = estimate_angles(seg, cal);
    ASSERT_GT(angles.size(), 1000u);
    // Edge values in some rows: undefined acc angle (empty cell), negative zero, halfway cases.
    angles[0].acc_rad = std::numeric_limits<double>::quiet_NaN();
    angles[1].fused_rad = -0.0;
    angles[2].gyr_rad = -1e-9;
    angles[3].shank_rate_rad_s = 0.0005 * kRadPerDeg;
    angles[4].fused_rad = 1e12;
    std::string got;
    append_angles_csv_rows(got, seg, angles);
    std::string want;
    for (std::size_t k = 0; k < angles.size(); ++k) {
        const auto& a = angles[k];
        fmt::format_to(std::back_inserter(want), "{:.4f},{:.4f},{:.4f},", seg.time_s(k), a.fused_rad * kDegPerRad,
                       a.gyr_rad * kDegPerRad);
        if (std::isfinite(a.acc_rad)) fmt::format_to(std::back_inserter(want), "{:.4f}", a.acc_rad * kDegPerRad);
        fmt::format_to(std::back_inserter(want), ",{:.3f},{}\n", a.shank_rate_rad_s * kDegPerRad, a.flags);
    }
    EXPECT_EQ(got, want);
    EXPECT_NE(got.find(fmt::format("\n{:.4f},-0.0000,", seg.time_s(1))), std::string::npos) << "negative zero kept";
}

// The angle command's writer (rows formatted and written on a thread of its own): the bytes of
// write_angles_csv over more chunks than its queue holds; an error of the producer leaves no file
// and no temporary, the thread stopped (no hang).
TEST(AnglesCsvFormat, OverlappedWriterWritesTheSameBytes) {
    const SimResult r = simulate(test::sim_config(SimMotion::Walking, 30.0, SimMounting::Random, 3, 1));
    const std::vector<AlignedSegment> segs = align(r.thigh, r.shank);
    const SimResult c = simulate(test::sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 3, 1));
    const Calibration cal = calibrate(align(c.thigh, c.shank).front());
    const AlignedSegment& whole = segs.front();
    const std::vector<KneeAngleSample> angles = estimate_angles(whole, cal);
    const test::TempDir d("overlapped");
    // Chunks of 97 samples (many more than the 4 the queue holds), each its own t0_s: the bytes of
    // the header and append_angles_csv_rows of each chunk, in order.
    constexpr std::size_t kChunk = 97;
    std::size_t next = 0;
    AlignedSegment part;
    part.rate_hz = whole.rate_hz;
    std::vector<KneeAngleSample> some;
    std::string want = kAnglesCsvHeader;
    write_angles_csv_overlapped(d.p("got.csv"), [&](AnglesCsvRows& rows) {
        if (next >= angles.size()) return false;
        const std::size_t end = std::min(next + kChunk, angles.size());
        part.t0_s = whole.time_s(next);
        some.assign(angles.begin() + static_cast<std::ptrdiff_t>(next), angles.begin() + static_cast<std::ptrdiff_t>(end));
        part.flags.assign(some.size(), 0);
        append_angles_csv_rows(want, part, some);
        rows.add(part, some);
        some.assign(some.size(), KneeAngleSample{});  // reused at once: add() copied them
        part.t0_s = -1.0;
        next = end;
        return true;
    });
    ASSERT_GT(angles.size(), 20 * kChunk);
    EXPECT_EQ(test::slurp(d.p("got.csv")), want);
    // One chunk: write_angles_csv's bytes.
    write_angles_csv(d.p("want1.csv"), {{&whole, angles}});
    bool once = false;
    write_angles_csv_overlapped(d.p("got1.csv"), [&](AnglesCsvRows& rows) {
        if (once) return false;
        rows.add(whole, angles);
        return once = true;
    });
    EXPECT_EQ(test::slurp(d.p("got1.csv")), test::slurp(d.p("want1.csv")));

    std::size_t calls = 0;
    EXPECT_THROW(write_angles_csv_overlapped(d.p("failed.csv"),
                                             [&](AnglesCsvRows& rows) {
                                                 if (++calls == 9) throw Error("x.txt:9", "bad row");
                                                 rows.add(whole, angles);  // the queue full: the thread writing
                                                 return true;
                                             }),
                 Error);
    EXPECT_FALSE(std::filesystem::exists(d.p("failed.csv")));
    for (const auto& e : std::filesystem::directory_iterator(d.dir))
        EXPECT_EQ(e.path().filename().string().rfind(".kneeimu-", 0), std::string::npos) << e.path();
}

}  // namespace
