// Internal to the read stage: text parsing helpers shared by the text/CSV readers.
#pragma once

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fast_float/fast_float.h>

#include "kneeimu/error.hpp"

namespace kneeimu::detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
    return s;
}

inline bool iequals(std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
        char x = a[i], y = b[i];
        if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
        if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
        if (x != y) return false;
    }
    return true;
}

inline bool istarts_with(std::string_view s, std::string_view prefix) {
    return s.size() >= prefix.size() && iequals(s.substr(0, prefix.size()), prefix);
}

/// Blank and the spellings of NaN/Inf that exports use: all stored as NaN.
inline bool is_missing_value(std::string_view f) {
    if (f.empty()) return true;
    if (f.front() == '+' || f.front() == '-') f.remove_prefix(1);
    return iequals(f, "nan") || iequals(f, "inf") || iequals(f, "infinity") || iequals(f, "1.#IND") ||
           iequals(f, "1.#INF") || iequals(f, "1.#QNAN");
}

/// Parses a whole (trimmed) field as a double. `decimal_comma` accepts "9,81" (semicolon- or
/// tab-delimited exports made with a comma decimal separator). Returns nullopt if unparsable.
inline std::optional<double> parse_double(std::string_view f, bool decimal_comma) {
    if (!f.empty() && f.front() == '+') f.remove_prefix(1);  // fast_float 3.x rejects a leading '+'
    if (f.empty()) return std::nullopt;
    double v = 0.0;
    const char* end = f.data() + f.size();
    fast_float::from_chars_result r;
    if (decimal_comma && f.find(',') != std::string_view::npos) {
        const fast_float::parse_options opt{fast_float::chars_format::general, ','};
        r = fast_float::from_chars_advanced(f.data(), end, v, opt);
    } else {
        r = fast_float::from_chars(f.data(), end, v);
    }
    if (r.ec != std::errc() || r.ptr != end) return std::nullopt;
    return v;
}

/// Splits on the single delimiter character; consecutive delimiters give empty fields.
inline void split(std::string_view line, char delim, std::vector<std::string_view>& out) {
    out.clear();
    std::size_t start = 0;
    while (true) {
        const std::size_t pos = line.find(delim, start);
        if (pos == std::string_view::npos) {
            out.push_back(line.substr(start));
            return;
        }
        out.push_back(line.substr(start, pos - start));
        start = pos + 1;
    }
}

/// The same, as a new vector (for callers outside a hot loop).
inline std::vector<std::string_view> split(std::string_view line, char delim) {
    std::vector<std::string_view> out;
    split(line, delim, out);
    return out;
}

/// The most frequent of tab, ';', ',' in `header`, else a single space.
inline char detect_delimiter(std::string_view header) {
    const std::array<char, 3> candidates{'\t', ';', ','};
    char best = ' ';
    std::size_t best_count = 0;
    for (char c : candidates) {
        const auto n = static_cast<std::size_t>(std::count(header.begin(), header.end(), c));
        if (n > best_count) {
            best = c;
            best_count = n;
        }
    }
    return best;
}

/// The whole file; `what` names what the file should be (for the directory message).
inline std::string read_whole_file(const std::string& path, const char* what = "an Xsens text export") {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::exists(path, ec)) throw Error(path, "no such file");
    if (fs::is_directory(path, ec)) throw Error(path, std::string("is a directory, not ") + what);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open for reading");
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw Error(path, "read error");
    return data;
}

/// Splits text into lines (CRLF accepted, UTF-8 BOM removed); keeps blank lines so that
/// index + 1 is the line number.
inline std::vector<std::string_view> split_lines(std::string_view text) {
    if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
    std::vector<std::string_view> lines;
    std::size_t pos = 0;
    while (pos < text.size()) {
        std::size_t eol = text.find('\n', pos);
        if (eol == std::string_view::npos) eol = text.size();
        std::string_view line = text.substr(pos, eol - pos);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        lines.push_back(line);
        pos = eol + 1;
    }
    return lines;
}

/// Median of the positive steps of `t` (nullopt when there is none).
inline std::optional<double> median_step(const std::vector<double>& t) {
    std::vector<double> d;
    for (std::size_t i = 1; i < t.size(); ++i)
        if (std::isfinite(t[i]) && std::isfinite(t[i - 1]) && t[i] > t[i - 1]) d.push_back(t[i] - t[i - 1]);
    if (d.empty()) return std::nullopt;
    auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
    std::nth_element(d.begin(), mid, d.end());
    return *mid;
}

}  // namespace kneeimu::detail
