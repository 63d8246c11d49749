// Internal: a fixed-point number formatter that writes exactly what fmt's "{:.Nf}" writes (the
// exact binary value correctly rounded, ties to even, a '-' on every negative value and on -0.0),
// at a fraction of its cost: the hot loop of angles.csv (issue 16).
#pragma once

#include <cmath>
#include <cstdint>
#include <bit>
#include <cstring>
#include <iterator>
#include <string>

#include <fmt/format.h>

namespace kneeimu::detail {

inline constexpr std::uint64_t kPow10[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};

// "00" "01" ... "99": two digits per division (the division by 100 is a multiplication).
inline constexpr char kDigitPairs[] =
    "0001020304050607080910111213141516171819202122232425262728293031323334353637383940414243444546474849"
    "5051525354555657585960616263646566676869707172737475767778798081828384858687888990919293949596979899";

/// The `len` low digits of n (zero-padded) ending at `end`, written backwards.
inline void put_digits_before(char* end, std::uint64_t n, int len) {
    for (; len >= 2; len -= 2) {
        end -= 2;
        std::memcpy(end, kDigitPairs + 2 * (n % 100), 2);
        n /= 100;
    }
    if (len == 1) end[-1] = static_cast<char>('0' + n % 10);
}

/// The four digits of n < 10000 (zero-padded) as text in a word: byte 0 the first digit
/// (little-endian; put_fixed needs no other order).
inline std::uint32_t digits4(std::uint32_t n) {
    static_assert(std::endian::native == std::endian::little, "put_fixed's word order");
    std::uint16_t hi, lo;
    std::memcpy(&hi, kDigitPairs + 2 * (n / 100), 2);
    std::memcpy(&lo, kDigitPairs + 2 * (n % 100), 2);
    return static_cast<std::uint32_t>(hi) | static_cast<std::uint32_t>(lo) << 16;
}

/// Writes the decimal digits of n (no padding) at p; returns the end.
inline char* put_uint(char* p, std::uint64_t n) {
    int len = 1;
    for (std::uint64_t t = n; t >= 10; t /= 10) ++len;
    put_digits_before(p + len, n, len);
    return p + len;
}

/// The bytes put_fixed may write at p (its text is at most 26: '-', 16 integer digits below
/// 2^50 / 10, '.', 8 decimals; it may store a few bytes past its text).
inline constexpr std::size_t kFixedRoom = 32;

/// Writes v with `Digits` (1..8) decimals at p (room for kFixedRoom bytes), byte for byte as
/// fmt::format("{:.Nf}", v) would, and returns the end of the text; nullptr (nothing written)
/// where only fmt itself can: the scaled integer round(v * 10^Digits) serves wherever the
/// product's rounding cannot change the result (far from a halfway point, |v * 10^Digits| <
/// 2^50), not for ties, huge values, NaN or Inf.
template <int Digits>
inline char* put_fixed(char* p, double v) {
    static_assert(Digits >= 1 && Digits <= 8);
    constexpr std::uint64_t scale = kPow10[Digits];
    const double x = v * static_cast<double>(scale);
    const double ax = std::fabs(x);
    if (!(ax < 1125899906842624.0)) return nullptr;  // 2^50; also NaN and Inf
    const auto fl = static_cast<std::int64_t>(ax);   // floor (ax >= 0); signed: one instruction
    const double frac = ax - static_cast<double>(fl);  // exact below 2^52
    // The product is within 2^-53 |x| of the exact v * 10^Digits: keep well clear of the tie.
    if (std::fabs(frac - 0.5) <= ax * 0x1p-48 + 0x1p-60) return nullptr;
    const auto n = static_cast<std::uint64_t>(fl + (frac > 0.5 ? 1 : 0));
    *p = '-';  // kept only for a negative value (and -0.0): no branch on the sign
    p += std::signbit(v) ? 1 : 0;
    const std::uint64_t whole = n / scale;
    if (whole >= 10000) {
        p = put_uint(p, whole);
        *p++ = '.';
        put_digits_before(p + Digits, n % scale, Digits);
        return p + Digits;
    }
    // Below 10000 (angles, rates, times within 2.7 h): the digits built in registers and stored
    // four bytes at a time (a store of text just built in memory and loaded back stalls), the
    // leading zeros shifted out; the bytes stored past the text are overwritten after.
    const int len = 1 + (whole >= 10) + (whole >= 100) + (whole >= 1000);
    const std::uint32_t w = digits4(static_cast<std::uint32_t>(whole)) >> (8 * (4 - len));
    std::memcpy(p, &w, 4);
    p += len;
    *p++ = '.';
    if constexpr (Digits == 4 || Digits == 3) {
        const std::uint32_t f = digits4(static_cast<std::uint32_t>(n % scale)) >> (Digits == 3 ? 8 : 0);
        std::memcpy(p, &f, 4);
    } else {
        put_digits_before(p + Digits, n % scale, Digits);
    }
    return p + Digits;
}

/// fmt's own "{:.Nf}" (what put_fixed declines), appended.
inline void append_fixed_by_fmt(std::string& out, double v, int digits) {
    fmt::format_to(std::back_inserter(out), "{:.{}f}", v, digits);
}

/// Appends v with `digits` (3 or 4) decimals, byte for byte as fmt::format("{:.{}f}", v, digits).
inline void append_fixed(std::string& out, double v, int digits) {
    char buf[kFixedRoom];
    char* end = digits == 4 ? put_fixed<4>(buf, v) : digits == 3 ? put_fixed<3>(buf, v) : nullptr;
    if (end)
        out.append(buf, static_cast<std::size_t>(end - buf));
    else
        append_fixed_by_fmt(out, v, digits);
}

}  // namespace kneeimu::detail
