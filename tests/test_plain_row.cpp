// The readers' fast row path (src/read/plain_row.hpp): the plain-decimal parser gives bit for bit
// the double fast_float gives for every text it accepts (edge cases, random and rounding-critical
// decimals), refuses what it cannot read exactly, and a row read on the fast path holds the same
// values as the same row read by the full parse.
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fast_float/fast_float.h>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "kneeimu/read.hpp"
#include "read/plain_row.hpp"
#include "support/temp_dir.hpp"

namespace kneeimu::detail {
namespace {

/// Checks one text: if the plain parser accepts it, fast_float must stop at the same character
/// with the same bits. Returns whether the plain parser accepted it.
bool same_as_fast_float(const std::string& s) {
    const char* const end = s.data() + s.size();
    double plain = 0.0;
    const char* q = scan_plain_decimal(s.data(), end, plain);
    if (!q) return false;
    double ff = 0.0;
    const auto r = fast_float::from_chars(s.data(), end, ff);
    EXPECT_EQ(r.ec, std::errc()) << s;
    EXPECT_EQ(r.ptr, q) << s;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(plain), std::bit_cast<std::uint64_t>(ff))
        << s << ": plain " << fmt::format("{:.17g}", plain) << ", fast_float " << fmt::format("{:.17g}", ff);
    return true;
}

TEST(PlainDecimal, EdgeCasesAreFastFloatsOrRefused) {
    const std::vector<std::string> accepted{
        "0", "-0", "0.0", "-0.0", "1", "-1", "7.", "12345678", "123456789", "1234567812345678",
        "9007199254740992", "0.1", "0.2", "0.3", "-0.3", "2.675", "4.35", "9.80665", "0.00685759897",
        "-0.00685759897", "9.82727333", "-0.156956133", "65535", "1.00000000", "12345678.12345678",
        "0.0000000000000000000001", "1.7976931348623157", "4503599627370497.5", "0.000000000000000000001",
        "99999999.99999999", "1.2345678e-05", "12.34,5", "1.5\t2", "3.25;x", "8.00000001 "};
    for (const auto& s : accepted) same_as_fast_float(s);
    // These must be read (by the plain parser: the common export's numbers).
    for (const char* s : {"0", "-0.0", "12345678", "9.82727333", "-0.156956133", "-0.00685759897", "9007199254740992",
                          "12345678.12345678", "1.5\t2"})
        EXPECT_TRUE(same_as_fast_float(s)) << s;
    // Not exactly readable by one division (or not a plain decimal): refused, fast_float reads them.
    for (const char* s : {"9007199254740993", "12345678901234567890", "1234567890123456789", "0.12345678901234567891",
                          "1e5", "1.5E-3", "-", "", ".5", "5.", "-.5", "+1", "nan", "inf", " 1", "1.2345678e-05",
                          "0.00000000000000000000001"}) {
        double x = 0.0;
        EXPECT_EQ(scan_plain_decimal(s, s + std::strlen(s), x), nullptr) << s;
    }
}

TEST(PlainDecimal, RandomDecimalsAreFastFloats) {
    std::mt19937_64 rng(16);
    std::size_t accepted = 0, n = 0;
    for (int i = 0; i < 400000; ++i) {
        // Digits before and after the point, up to 20 in all, each count equally likely.
        const int int_digits = static_cast<int>(rng() % 12) + 1, frac_digits = static_cast<int>(rng() % 12);
        std::string s = rng() % 2 ? "-" : "";
        for (int k = 0; k < int_digits; ++k) s += static_cast<char>('0' + rng() % 10);
        if (frac_digits > 0) {
            s += '.';
            for (int k = 0; k < frac_digits; ++k) s += static_cast<char>('0' + rng() % 10);
        }
        accepted += same_as_fast_float(s);
        ++n;
    }
    EXPECT_GT(accepted, n / 2);  // most are plain enough to be read without fast_float
}

TEST(PlainDecimal, RoundingCriticalDecimalsAreFastFloats) {
    // Halfway between two neighbouring doubles, and just beside it, cut to 9..19 significant
    // digits; and every double printed as exports print it (%.Ng).
    std::mt19937_64 rng(1616);
    std::uniform_real_distribution<double> mag(-8.0, 12.0);
    std::size_t accepted = 0;
    for (int i = 0; i < 100000; ++i) {
        const double d = std::pow(10.0, mag(rng)) * (rng() % 2 ? 1 : -1);
        const double next = std::nextafter(d, std::numeric_limits<double>::infinity());
        const long double mid = (static_cast<long double>(d) + static_cast<long double>(next)) / 2;
        for (int digits = 9; digits <= 19; ++digits) {
            accepted += same_as_fast_float(fmt::format("{:.{}f}", mid, std::max(0, digits - 1 - static_cast<int>(
                                                                                         std::floor(std::log10(std::abs(d)))))));
            accepted += same_as_fast_float(fmt::format("{:.{}g}", d, digits));
        }
        accepted += same_as_fast_float(fmt::format("{:.9g}", d));
        accepted += same_as_fast_float(fmt::format("{:.6f}", d));
    }
    EXPECT_GT(accepted, 100000u);
}

TEST(PlainDecimal, EightDigitsAtATimeAgreesWithOneAtATime) {
    // Every byte value beside seven digits: only '0'..'9' count as a digit.
    for (int c = 0; c < 256; ++c)
        for (int at = 0; at < 8; ++at) {
            std::string s = "12345678";
            s[static_cast<std::size_t>(at)] = static_cast<char>(c);
            std::uint64_t word;
            std::memcpy(&word, s.data(), 8);
            const bool digits = c >= '0' && c <= '9';
            EXPECT_EQ(eight_digits(word), digits) << c << " at " << at;
            if (digits) EXPECT_EQ(eight_digits_value(word), std::stoul(s));
        }
}

TEST(PlainRow, ReadsTheNeededFieldsOrRefuses) {
    const std::vector<std::ptrdiff_t> field_of{3, 0, -1, 1};  // slots' fields, in any order
    const PlainRowScanner scan(',', field_of);
    double v[4] = {0, 0, 0, 0};
    ASSERT_TRUE(scan.scan("1.5,-2,skipped text,1e-3,extra", v));
    EXPECT_EQ(v[0], 1e-3);
    EXPECT_EQ(v[1], 1.5);
    EXPECT_EQ(v[3], -2.0);
    EXPECT_TRUE(scan.scan("1,2,,4", v));
    for (const char* row : {"1,2,3", "1, 2,3,4", "1,2,3,nan", "1,,3,4", "1,2,3,4 ", "1,2,3,1e999", "1;2;3;4", "1,2,3,4,5"})
        EXPECT_EQ(scan.scan(row, v), std::string(row) == "1,2,3,4,5") << row;
    const std::vector<std::ptrdiff_t> twice{0, 0};
    EXPECT_FALSE(PlainRowScanner(',', twice).scan("1", v));  // one column for two values: full parse
}

TEST(PlainRow, FastAndFullParseOfAFileGiveTheSameValues) {
    // The same numbers, plain on odd rows and spaced (so read by the full parse) on even ones.
    test::TempDir tmp("plain_row");
    std::string text = "t,ax,ay,az,gx,gy,gz\n";
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-20.0, 20.0);
    std::vector<double> written;
    for (int i = 0; i < 2000; ++i) {
        std::string row = fmt::format("{:.2f}", i / 100.0);
        for (int k = 0; k < 6; ++k) {
            const double x = u(rng) * (k == 5 ? 1e-6 : 1.0);  // some with an exponent
            written.push_back(std::stod(fmt::format("{:.9g}", x)));
            row += i % 2 ? fmt::format(",{:.9g}", x) : fmt::format(", {:.9g} ", x);
        }
        text += row + "\n";
    }
    test::write_file(tmp.p("g.csv"), text);
    ReadOptions o;
    o.columns = "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
    const ImuRecording rec = read_imu(tmp.p("g.csv"), o);
    ASSERT_EQ(rec.size(), 2000u);
    for (std::size_t i = 0; i < rec.size(); ++i)
        for (int k = 0; k < 3; ++k) {
            EXPECT_EQ(rec.acc_m_s2[i][k], written[6 * i + static_cast<std::size_t>(k)]) << i;
            EXPECT_EQ(rec.gyr_rad_s[i][k], written[6 * i + 3 + static_cast<std::size_t>(k)]) << i;
        }
}

}  // namespace
}  // namespace kneeimu::detail
