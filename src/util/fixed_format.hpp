// Internal: a fixed-point number formatter that writes exactly what fmt's "{:.Nf}" writes (the
// exact binary value correctly rounded, ties to even, a '-' on every negative value and on -0.0),
// at a fraction of its cost: the hot loop of angles.csv (issue 16).
#pragma once

#include <cmath>
#include <cstdint>
#include <iterator>
#include <string>

#include <fmt/format.h>

namespace kneeimu::detail {

inline constexpr std::uint64_t kPow10[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};

/// Writes the decimal digits of n (no padding) at p; returns the end.
inline char* put_uint(char* p, std::uint64_t n) {
    char tmp[20];
    int k = 0;
    do {
        tmp[k++] = static_cast<char>('0' + n % 10);
        n /= 10;
    } while (n != 0);
    while (k > 0) *p++ = tmp[--k];
    return p;
}

/// Appends v with `digits` (1..8) decimals, byte for byte as fmt::format("{:.{}f}", v, digits).
/// The scaled integer round(v * 10^digits) serves wherever the product's rounding cannot change
/// the result (far from a halfway point, |v * 10^digits| < 2^50); anything else (ties, huge
/// values, NaN, Inf) goes to fmt itself.
inline void append_fixed(std::string& out, double v, int digits) {
    const double x = v * static_cast<double>(kPow10[digits]);
    const double ax = std::fabs(x);
    if (!(ax < 1125899906842624.0)) {  // 2^50; also NaN and Inf
        fmt::format_to(std::back_inserter(out), "{:.{}f}", v, digits);
        return;
    }
    const double fl = std::floor(ax);
    const double frac = ax - fl;  // exact below 2^52
    // The product is within 2^-53 |x| of the exact v * 10^digits: keep well clear of the tie.
    if (std::fabs(frac - 0.5) <= ax * 0x1p-48 + 0x1p-60) {
        fmt::format_to(std::back_inserter(out), "{:.{}f}", v, digits);
        return;
    }
    const auto n = static_cast<std::uint64_t>(fl) + (frac > 0.5 ? 1u : 0u);
    const std::uint64_t scale = kPow10[digits];
    char buf[48];
    char* p = buf;
    if (std::signbit(v)) *p++ = '-';
    p = put_uint(p, n / scale);
    *p++ = '.';
    std::uint64_t f = n % scale;
    for (int k = digits - 1; k >= 0; --k) {
        p[k] = static_cast<char>('0' + f % 10);
        f /= 10;
    }
    p += digits;
    out.append(buf, static_cast<std::size_t>(p - buf));
}

}  // namespace kneeimu::detail
