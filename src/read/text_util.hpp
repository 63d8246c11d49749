// Internal to the read stage: text parsing helpers shared by the text/CSV readers.
#pragma once

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fast_float/fast_float.h>
#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "read/input_file.hpp"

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

/// The whole file; `what` names what the file should be (for the directory message). Opened
/// through InputFile: a pipe or FIFO is read once, bounded, and never blocks without a writer.
inline std::string read_whole_file(const std::string& path, const char* what = "an Xsens text export") {
    InputFile in(path, what);
    std::string data;
    if (in.regular()) data.reserve(static_cast<std::size_t>(in.regular_size()));
    char block[1 << 16];
    while (const std::size_t n = in.read(block, sizeof block)) data.append(block, n);
    return data;
}

/// A text file line by line in bounded memory: a 1 MiB block buffer, never the whole file
/// (a streaming reader's memory does not grow with the file). CRLF accepted, a UTF-8 BOM at the
/// start removed. CR-only line ends (old Mac files) are accepted when the first block has a CR
/// but no LF. A line longer than max_line_bytes is an error (binary garbage, one huge line).
class LineReader {
public:
    static constexpr std::size_t kBlockBytes = std::size_t{1} << 20;
    LineReader(const std::string& path, const char* what, std::size_t max_line_bytes = kBlockBytes)
        : path_(path),
          max_line_(max_line_bytes),
          in_(path, what),
          buf_(take_buffer(kBlockBytes + max_line_ + 1)) {}
    ~LineReader() { give_back_buffer(std::move(buf_), kBlockBytes + max_line_ + 1); }
    LineReader(const LineReader&) = delete;
    LineReader& operator=(const LineReader&) = delete;
    /// The next line (without its end of line) and its 1-based number; false at the end.
    /// The view is valid until the next call.
    bool next(std::string_view& line, std::size_t& line_no) {
        while (true) {
            const std::size_t eol = held().find(eol_, pos_);
            if (eol != std::string::npos || eof_) {
                if (eol == std::string::npos && pos_ >= size_) return false;
                const std::size_t end = eol == std::string::npos ? size_ : eol;
                line = held().substr(pos_, end - pos_);
                if (line.size() > max_line_) too_long(line);
                pos_ = end + 1;
                if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
                if (line_no_ == 0 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);
                line_no = ++line_no_;
                return true;
            }
            if (size_ - pos_ > max_line_) too_long(held().substr(pos_));
            fill();
        }
    }
    /// Offset of the next line from the start of the file [bytes]: where to seek() back to.
    std::uint64_t offset() const { return consumed_ + std::min(pos_, size_); }
    std::size_t lines_read() const { return line_no_; }
    /// Lines still to come, estimated from the bytes left in the file and the mean length of the
    /// lines held in the buffer, taken as at least `min_line_bytes` (blank lines at the start must
    /// not make it reserve many times the file). Over-estimated a little: for reserving memory,
    /// which untouched costs no page. 0 when unknown (a pipe, no whole line held).
    std::size_t lines_left_estimate(std::size_t min_line_bytes) const {
        if (!in_.regular() || pos_ >= size_) return 0;
        std::string_view sample = held().substr(pos_, std::size_t{1} << 16);
        sample = sample.substr(0, sample.rfind(eol_) + 1);  // whole lines only (npos + 1 == 0)
        const auto lines = static_cast<std::size_t>(std::count(sample.begin(), sample.end(), eol_));
        const std::uint64_t size = in_.regular_size(), at = offset();
        if (lines == 0 || at >= size) return 0;
        const double per_line = std::max(static_cast<double>(sample.size()) / static_cast<double>(lines),
                                         static_cast<double>(std::max<std::size_t>(min_line_bytes, 1)));
        return static_cast<std::size_t>(1.05 * static_cast<double>(size - at) / per_line) + 16;
    }
    /// Continues reading at byte `offset`, the start of line `lines_before` + 1. (A pipe's
    /// bytes are held by InputFile, so this works for pipes too.)
    void seek(std::uint64_t offset, std::size_t lines_before) {
        line_no_ = lines_before;
        if (offset >= consumed_ && offset <= consumed_ + size_) {  // still held: not read again
            pos_ = static_cast<std::size_t>(offset - consumed_);
            return;
        }
        in_.seek(offset);
        size_ = 0;
        pos_ = 0;
        eof_ = false;
        consumed_ = offset;
    }

private:
    // The block buffer of the last reader of this thread, kept for the next one: a fresh buffer
    // page-faults on every page the file is read into, and on this machine's VM a page fault
    // costs ~14 us (a 5 MB export read into memory: 1170 faults, two thirds of its time).
    // Once, not zeroed: zeroing it was a seventh of a whole `kneeimu calibrate`.
    static std::unique_ptr<char[]>& spare_buffer(std::size_t bytes) {
        thread_local std::unique_ptr<char[]> spare;
        thread_local std::size_t spare_bytes = 0;
        if (spare && spare_bytes != bytes) spare.reset();
        spare_bytes = bytes;
        return spare;
    }
    static std::unique_ptr<char[]> take_buffer(std::size_t bytes) {
        auto& spare = spare_buffer(bytes);
        return spare ? std::move(spare) : std::make_unique_for_overwrite<char[]>(bytes);
    }
    static void give_back_buffer(std::unique_ptr<char[]> buf, std::size_t bytes) {
        auto& spare = spare_buffer(bytes);
        if (!spare) spare = std::move(buf);
    }

    // The bytes read and not yet consumed start at buf_[pos_]; buf_ beyond size_ is free space.
    std::string_view held() const { return std::string_view(buf_.get(), size_); }
    void fill() {
        // What is left is less than a line (next() checked): it and a block fit in buf_.
        std::memmove(buf_.get(), buf_.get() + pos_, size_ - pos_);
        size_ -= pos_;
        consumed_ += pos_;
        pos_ = 0;
        const std::size_t got = in_.read(buf_.get() + size_, kBlockBytes);
        size_ += got;
        if (got == 0) eof_ = true;
        if (first_fill_) {
            first_fill_ = false;
            if (held().find('\n') == std::string::npos && held().find('\r') != std::string::npos) eol_ = '\r';
        }
    }
    [[noreturn]] void too_long(std::string_view text) const {
        const std::string where = path_ + ":" + std::to_string(line_no_ + 1);
        if (text.find('\r') != std::string_view::npos)
            throw Error(where, "lines end with CR only (old Mac format): convert the line ends, e.g. "
                               "`tr '\\r' '\\n' < FILE > FILE.txt`");
        throw Error(where, fmt::format("line longer than {} bytes: not a text export (binary data?)", max_line_));
    }

    std::string path_;
    std::size_t max_line_;
    InputFile in_;
    std::unique_ptr<char[]> buf_;
    std::size_t size_ = 0;       // bytes held in buf_
    std::size_t pos_ = 0;        // start of the next line in buf_
    bool eof_ = false, first_fill_ = true;
    char eol_ = '\n';
    std::uint64_t consumed_ = 0; // file offset of buf_[0]
    std::size_t line_no_ = 0;
};

/// Splits text into lines (CRLF accepted, CR-only when the text has no LF, UTF-8 BOM removed);
/// keeps blank lines so that index + 1 is the line number.
inline std::vector<std::string_view> split_lines(std::string_view text) {
    if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
    const char eol_char = text.find('\n') == std::string_view::npos && text.find('\r') != std::string_view::npos
                              ? '\r' : '\n';
    std::vector<std::string_view> lines;
    std::size_t pos = 0;
    while (pos < text.size()) {
        std::size_t eol = text.find(eol_char, pos);
        if (eol == std::string_view::npos) eol = text.size();
        std::string_view line = text.substr(pos, eol - pos);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        lines.push_back(line);
        pos = eol + 1;
    }
    return lines;
}

/// The rate a time column advances at [Hz] (a file's rate, or to check a stated rate): one sample period is
/// the lower median of the positive steps (a lost packet makes a longer step, and a short file may
/// have as many of those as of single steps), the rate the mean of the steps within half a period
/// of it (times rounded to a few digits alternate between two steps). nullopt without a step.
inline std::optional<double> time_column_rate(const std::vector<double>& t_s) {
    std::vector<double> d;
    for (std::size_t i = 1; i < t_s.size(); ++i)
        if (std::isfinite(t_s[i]) && std::isfinite(t_s[i - 1]) && t_s[i] > t_s[i - 1]) d.push_back(t_s[i] - t_s[i - 1]);
    if (d.empty()) return std::nullopt;
    auto mid = d.begin() + static_cast<std::ptrdiff_t>((d.size() - 1) / 2);
    std::nth_element(d.begin(), mid, d.end());
    const double period = *mid;
    double sum = 0.0;
    std::size_t n = 0;
    for (const double x : d)
        if (std::abs(x - period) < 0.5 * period) sum += x, ++n;
    return static_cast<double>(n) / sum;
}

}  // namespace kneeimu::detail
