// Stream stage, layer 1: one text line -> numbers (both input formats), and bytes -> lines.
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>

#include <fast_float/fast_float.h>

#include "kneeimu/recording.hpp"
#include "kneeimu/stream.hpp"
#include "read/text_util.hpp"

namespace kneeimu {
namespace {

using detail::iequals;
using detail::kNaN;

std::string_view trim(std::string_view s) {
    while (!s.empty() && s.back() == '\n') s.remove_suffix(1);
    return detail::trim(s);
}

// Splits on ',' into at most N fields (a fixed array: no allocation per line); returns the
// number of fields the line really has.
template <std::size_t N>
std::size_t split(std::string_view line, std::array<std::string_view, N>& f) {
    std::size_t n = 0;
    while (true) {
        const auto comma = line.find(',');
        const std::string_view field = comma == std::string_view::npos ? line : line.substr(0, comma);
        if (n < N) f[n] = detail::trim(field);
        ++n;
        if (comma == std::string_view::npos) break;
        line.remove_prefix(comma + 1);
    }
    return n;
}

// Ok, NotANumber or NonFinite (v then holds the NaN/Inf read).
LineStatus parse_number(std::string_view s, double& v) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return LineStatus::NotANumber;
    const auto r = fast_float::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ptr != s.data() + s.size() || (r.ec != std::errc() && r.ec != std::errc::result_out_of_range))
        return LineStatus::NotANumber;
    return std::isfinite(v) ? LineStatus::Ok : LineStatus::NonFinite;
}

// Sensor values of fields [from, from + 6 * n_sensors) into v, acc then gyr per sensor. The first
// NotANumber wins; else NonFinite, then OutOfRange, with each such component NaN in v (the
// others are measurements and kept: the align stage repairs per component).
template <std::size_t N>
LineStatus parse_sensor_values(const std::array<std::string_view, N>& f, std::size_t from, std::size_t n_sensors,
                               double* v) {
    LineStatus worst = LineStatus::Ok;
    for (std::size_t i = 0; i < 6 * n_sensors; ++i) {
        const LineStatus st = parse_number(f[from + i], v[i]);
        if (st == LineStatus::NotANumber) return st;
        if (st == LineStatus::NonFinite) {
            worst = st;
            v[i] = kNaN;
        } else if ((i % 6 < 3) ? impossible_acc(v[i]) : impossible_gyr(v[i])) {
            // Beyond any sensor's range (recording.hpp), as the file readers treat them.
            if (worst == LineStatus::Ok) worst = LineStatus::OutOfRange;
            v[i] = kNaN;
        }
    }
    return worst;
}

// A header line: its first (CSV) or second (interleaved) field names the column.
bool is_csv_header(std::string_view first) { return first.size() >= 4 && iequals(first.substr(0, 4), "time"); }
bool is_interleaved_header(std::string_view second) {
    return iequals(second, "packet_counter") || iequals(second, "packetcounter") || iequals(second, "counter");
}

}  // namespace

const char* to_string(LineStatus s) {
    switch (s) {
        case LineStatus::Ok: return "ok";
        case LineStatus::Skip: return "skipped";
        case LineStatus::FieldCount: return "wrong number of fields";
        case LineStatus::NotANumber: return "a field is not a number";
        case LineStatus::NonFinite: return "NaN or Inf value";
        case LineStatus::BadTime: return "time_s not increasing";
        case LineStatus::UnknownSensor: return "unknown sensor (neither thigh nor shank)";
        case LineStatus::BadCounter: return "packet counter not an integer in 0..65535";
        case LineStatus::Late: return "packet counter older than the reorder window (dropped)";
        case LineStatus::Duplicate: return "packet counter already delivered by this sensor (dropped)";
        case LineStatus::TooLong: return "line too long (cut)";
        case LineStatus::OutOfRange:
            return "value beyond any sensor's range (|acc| > 2000 m/s^2, |gyr| > 100 rad/s or |time_s| > 1e12 s)";
        case LineStatus::TimeJump: return "time_s jumps ahead and the next line does not follow it (a glitched time)";
        case LineStatus::ShortStep: return "time_s step shorter than half a sample period (is --rate right?)";
    }
    return "?";
}

bool usable_values(LineStatus s) { return s == LineStatus::Ok || s == LineStatus::NonFinite || s == LineStatus::OutOfRange; }

LineStatus parse_stream_csv(std::string_view line, StreamCsvSample& out, std::size_t* fields) {
    line = trim(line);
    out.time_s = kNaN;
    if (fields) *fields = 0;
    if (line.empty() || line.front() == '#') return LineStatus::Skip;
    std::array<std::string_view, kStreamCsvFields> f;
    const std::size_t n = split(line, f);
    if (fields) *fields = n;
    double t = kNaN;
    const LineStatus tst = parse_number(f[0], t);
    if (tst == LineStatus::NotANumber && is_csv_header(f[0])) return LineStatus::Skip;
    const bool t_in_range = tst == LineStatus::Ok && std::abs(t) <= kStreamMaxAbsTime_s;
    if (t_in_range) out.time_s = t;
    if (n != f.size()) return LineStatus::FieldCount;
    if (tst != LineStatus::Ok) return tst;
    double v[12];
    const LineStatus st = parse_sensor_values(f, 1, 2, v);
    if (st == LineStatus::NotANumber) return st;
    if (!t_in_range) return st == LineStatus::Ok ? LineStatus::OutOfRange : st;  // no instant for the values
    out.thigh_acc_m_s2 = {v[0], v[1], v[2]};
    out.thigh_gyr_rad_s = {v[3], v[4], v[5]};
    out.shank_acc_m_s2 = {v[6], v[7], v[8]};
    out.shank_gyr_rad_s = {v[9], v[10], v[11]};
    return st;
}

LineStatus parse_interleaved_line(std::string_view line, SensorPacket& out, std::size_t* fields) {
    line = trim(line);
    if (fields) *fields = 0;
    if (line.empty() || line.front() == '#') return LineStatus::Skip;
    std::array<std::string_view, kStreamInterleavedFields> f;
    const std::size_t n = split(line, f);
    if (fields) *fields = n;
    if (n >= 2 && is_interleaved_header(f[1])) return LineStatus::Skip;
    if (n != f.size()) return LineStatus::FieldCount;
    if (f[0].empty()) return LineStatus::UnknownSensor;
    out.sensor = f[0];
    std::int64_t c = -1;
    const auto r = std::from_chars(f[1].data(), f[1].data() + f[1].size(), c);
    if (r.ec != std::errc() || r.ptr != f[1].data() + f[1].size() || c < 0 || c >= kCounterWrap)
        return LineStatus::BadCounter;
    out.counter = static_cast<std::uint16_t>(c);
    double v[6];
    const LineStatus st = parse_sensor_values(f, 2, 1, v);
    if (st == LineStatus::NotANumber) return st;
    out.acc_m_s2 = {v[0], v[1], v[2]};
    out.gyr_rad_s = {v[3], v[4], v[5]};
    return st;
}

// ---------------------------------------------------------------------------------------------
// Line splitting

LineSplitter::LineSplitter(std::size_t capacity) : buf_(std::max<std::size_t>(capacity, 16)) {}

char* LineSplitter::write_ptr() {
    if (begin_ > 0) {
        std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
        end_ -= begin_;
        begin_ = 0;
    }
    return buf_.data() + end_;
}

bool LineSplitter::next(std::string_view& line, bool at_eof) {
    while (true) {
        const char* b = buf_.data() + begin_;
        std::size_t avail = end_ - begin_;
        // The LF of a CR LF whose CR ended the previous line.
        if (skip_lf_ && avail > 0) {
            skip_lf_ = false;
            if (*b == '\n') {
                ++begin_;
                continue;
            }
        }
        const auto* nl = static_cast<const char*>(std::memchr(b, '\n', avail));
        // A CR ends a line too (CR-only line ends, old Mac format), unless it is the CR of CR LF.
        const auto* cr = static_cast<const char*>(std::memchr(b, '\r', nl ? static_cast<std::size_t>(nl - b) : avail));
        if (cr && cr + 1 == nl) cr = nullptr;
        const char* eol = cr ? cr : nl;
        if (skip_) {
            if (!eol) {
                begin_ = end_;
                return false;
            }
            begin_ += static_cast<std::size_t>(eol - b) + 1;
            skip_ = false;
            skip_lf_ = eol == cr;
            continue;
        }
        if (eol) {
            line = std::string_view(b, static_cast<std::size_t>(eol - b));
            begin_ += line.size() + 1;
            skip_lf_ = eol == cr;
            return true;
        }
        if (avail > 0 && at_eof) {
            line = std::string_view(b, avail);
            begin_ = end_;
            return true;
        }
        if (begin_ == 0 && end_ == buf_.size()) {
            line = std::string_view(b, avail);
            begin_ = end_;
            truncated_ = true;
            skip_ = true;
            return true;
        }
        return false;
    }
}

}  // namespace kneeimu
