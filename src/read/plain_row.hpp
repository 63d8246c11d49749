// Internal to the read stage: the common data row (every needed field a plain number) read in one
// pass over the line, without splitting it. Anything else makes these return "not plain" and the
// reader's full parse (split, trim, NaN spellings, decimal comma, its error messages) reads it, so
// a row gives the same values and the same errors on either path.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <system_error>
#include <vector>

#include <fast_float/fast_float.h>

namespace kneeimu::detail {

/// True when the 8 bytes of `word` (little-endian, as loaded from text) are all '0'..'9'.
inline bool eight_digits(std::uint64_t word) {
    return ((word & 0xF0F0F0F0F0F0F0F0) | (((word + 0x0606060606060606) & 0xF0F0F0F0F0F0F0F0) >> 4)) ==
           0x3333333333333333;
}

/// The value of 8 ASCII digits (first digit most significant) in three multiplications.
inline std::uint32_t eight_digits_value(std::uint64_t word) {
    word -= 0x3030303030303030;
    word = word * 10 + (word >> 8);  // pairs of digits
    word = (((word & 0x000000FF000000FF) * 0x000F424000000064) +
            (((word >> 16) & 0x000000FF000000FF) * 0x0000271000000001)) >> 32;
    return static_cast<std::uint32_t>(word);
}

/// The digits at p (8 at a time where 8 follow) appended to m; returns past the last digit.
inline const char* scan_digits(const char* p, const char* end, std::uint64_t& m) {
    if constexpr (std::endian::native == std::endian::little) {
        std::uint64_t word;
        while (end - p >= 8 && (std::memcpy(&word, p, 8), eight_digits(word))) {
            m = m * 100000000 + eight_digits_value(word);  // wraps beyond 19 digits: then refused
            p += 8;
        }
    }
    for (; p != end && static_cast<unsigned>(*p - '0') < 10; ++p) m = m * 10 + static_cast<unsigned>(*p - '0');
    return p;
}

/// The longest plain decimal "[-]D+[.D+]" at p (no exponent, at most 19 digits, mantissa <= 2^53,
/// at most 22 decimals) as a double: exact digits, one correctly rounded division by an exact
/// power of ten (Clinger's fast path), so the same double fast_float gives (test_plain_row).
/// Returns where it stopped, or nullptr when the text is not such a decimal (then fast_float reads it).
inline const char* scan_plain_decimal(const char* p, const char* end, double& out) {
    static constexpr double kPow10d[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                         1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
    const bool negative = p != end && *p == '-';
    if (negative) ++p;
    std::uint64_t m = 0;
    const char* const first = p;
    p = scan_digits(p, end, m);
    int digits = static_cast<int>(p - first), decimals = 0;
    if (digits == 0) return nullptr;
    if (p != end && *p == '.') {
        const char* const fraction = ++p;
        p = scan_digits(p, end, m);
        decimals = static_cast<int>(p - fraction);
        digits += decimals;
        if (decimals == 0) return nullptr;
    }
    if (digits > 19 || decimals > 22 || m > (std::uint64_t{1} << 53)) return nullptr;
    if (p != end && (*p == 'e' || *p == 'E')) return nullptr;
    const double v = static_cast<double>(m) / kPow10d[decimals];
    out = negative ? -v : v;
    return p;
}

/// End of the field starting at p: the next `delim`, or `end`.
inline const char* field_end(const char* p, const char* end, char delim) {
    const auto* q = static_cast<const char*>(std::memchr(p, delim, static_cast<std::size_t>(end - p)));
    return q ? q : end;
}

/// A whole field at p as a finite number: the plain decimal, else fast_float over the field (an
/// exponent, a long mantissa). Returns the field's end (`delim` or `end`), or nullptr when the
/// field is anything else (blank, NaN, spaces, a decimal comma, text, an overflow).
inline const char* scan_number_field(const char* p, const char* end, char delim, double& x) {
    const char* q = scan_plain_decimal(p, end, x);
    if (q && (q == end || *q == delim)) return q;
    q = field_end(p, end, delim);
    const auto r = fast_float::from_chars(p, q, x);
    if (r.ec != std::errc() || r.ptr != q || p == q || !std::isfinite(x)) return nullptr;
    return q;
}

/// Which field of a row goes to which value, resolved once from the header: then a row's needed
/// fields are read in one pass, the others skipped.
class PlainRowScanner {
public:
    /// field_of[slot] = the field index read into values[slot] (or -1: no such column). Two slots
    /// on one field disable the scanner (every row then takes the full parse).
    PlainRowScanner(char delim, std::span<const std::ptrdiff_t> field_of) : delim_(delim) {
        for (std::size_t s = 0; s < field_of.size(); ++s) {
            if (field_of[s] < 0) continue;
            const auto f = static_cast<std::size_t>(field_of[s]);
            if (f >= slot_of_.size()) slot_of_.resize(f + 1, kSkip);
            if (slot_of_[f] != kSkip) usable_ = false;
            slot_of_[f] = static_cast<std::int32_t>(s);
        }
    }
    /// values[slot] for every slot with a column; false when the row is not plain (a needed field
    /// missing or not a plain finite number): the caller's full parse then reads it.
    bool scan(std::string_view line, double* values) const {
        if (!usable_) return false;
        const char* p = line.data();
        const char* const end = p + line.size();
        for (std::size_t i = 0; i < slot_of_.size(); ++i) {
            const char* q = slot_of_[i] == kSkip ? field_end(p, end, delim_)
                                                 : scan_number_field(p, end, delim_, values[slot_of_[i]]);
            if (!q || (q == end && i + 1 < slot_of_.size())) return false;
            p = q + 1;
        }
        return true;
    }

private:
    static constexpr std::int32_t kSkip = -1;
    char delim_;
    bool usable_ = true;
    std::vector<std::int32_t> slot_of_;  // per field up to the last needed one: its slot or kSkip
};

}  // namespace kneeimu::detail
