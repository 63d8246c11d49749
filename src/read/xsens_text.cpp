// Reading stage: Xsens MT Manager text exports (old 4.x and new 2019+ headers, any delimiter).
#include "kneeimu/read.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <sstream>
#include <string_view>
#include <system_error>
#include <vector>

#include <fast_float/fast_float.h>
#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "read/plain_row.hpp"
#include "read/readers.hpp"
#include "read/text_util.hpp"
#include "util/atomic_write.hpp"

namespace kneeimu {
namespace {

using detail::detect_delimiter;
using detail::iequals;
using detail::is_missing_value;
using detail::kNaN;
using detail::parse_double;
using detail::split;
using detail::trim;

constexpr double kTicksPerSecond = 10000.0;  // SampleTimeFine unit: 100 us
// A step of the 16-bit PacketCounter by more than half its range is a step back (serial-number
// arithmetic, RFC 1982): two swapped rows step by 65535, which is not 655 s of lost packets.
constexpr std::int64_t kCounterForwardMax = 32768;

}  // namespace

std::string device_id_from_file_name(const std::string& path) {
    const std::string name = std::filesystem::path(path).filename().string();
    // ..._XXXXXXXX.txt with 8 hex digits
    if (name.size() < 13) return {};
    const std::string_view ext(name.data() + name.size() - 4, 4);
    if (!iequals(ext, ".txt")) return {};
    const std::size_t us = name.size() - 13;
    if (name[us] != '_') return {};
    std::string id = name.substr(us + 1, 8);
    for (char c : id)
        if (!std::isxdigit(static_cast<unsigned char>(c))) return {};
    return id;
}

namespace {

struct Column {
    const char* name;
    std::ptrdiff_t index = -1;
};

std::string format_rate(double hz) { return fmt::format("{:g} Hz", hz); }

}  // namespace

// Prescan for the rate from SampleTimeFine: this many data rows at most (bounded memory; for
// longer files the rate comes from their first 65536 rows, ~11 min at 100 Hz).
constexpr std::size_t kRatePrescanRows = 65536;
// Rows read to check a stated rate against SampleTimeFine (20 s at 100 Hz: 0.6 % of an hour's rows
// read twice; the difference refused: detail::kStatedRateMismatch).
constexpr std::size_t kRateCheckRows = 2048;

struct XsensTextReader::Impl {
    std::string path;
    XsensReadOptions options;
    detail::LineReader lines;

    std::optional<double> header_rate;
    std::size_t header_rate_line = 0;
    std::string header_device_id;
    std::size_t header_line_no = 0;
    char delim = '\t';
    std::size_t n_header_fields = 0;
    Column counter_col{"PacketCounter"}, stf_col{"SampleTimeFine"};
    std::array<Column, 3> acc_cols{Column{"Acc_X"}, Column{"Acc_Y"}, Column{"Acc_Z"}};
    std::array<Column, 3> gyr_cols{Column{"Gyr_X"}, Column{"Gyr_Y"}, Column{"Gyr_Z"}};
    std::size_t needed_fields = 0;  // 1 + largest index of a needed column
    // What each of the first needed_fields fields holds (resolved once from the header).
    enum Slot : std::uint8_t { kSkip, kCounter, kStf, kAcc, kGyr = kAcc + 3 };
    std::vector<std::uint8_t> slot_of;

    struct RowState {
        std::size_t rows = 0;
        std::int64_t counter = 0;
        std::uint32_t prev_raw_counter = 0;
        std::size_t prev_counter_line = 0;
        // Counting by SampleTimeFine (counts_by_stf): the last stamped row's ticks and counter.
        bool have_stf = false;
        std::uint32_t prev_stf = 0;
        std::int64_t stf_counter = 0;
        std::size_t prev_stf_line = 0;
    } state;
    // No PacketCounter but SampleTimeFine on the first rows: the counters come from the time stamps,
    // so a lost packet is a gap (with row numbers it had shortened the time axis without a word)
    // and two such files are paired on that clock (Awinda stamps every MTw on the master's).
    bool counts_by_stf = false;
    double packets_per_tick = 0.0;
    double clock_start_s = std::numeric_limits<double>::quiet_NaN();
    std::vector<std::string_view> fields;
    double rate_hz = 0.0;
    std::string rate_source;  // where rate_hz came from, for `kneeimu info`
    std::vector<std::string> header_columns;  // every column of the header, as written
    std::string device_id;

    Impl(const std::string& p, const XsensReadOptions& o) : path(p), options(o), lines(p, "an Xsens text export") {}

    // The `//` lines and the column header; false at the end of the file before a header.
    void read_header();
    // One data line into `row` (and its SampleTimeFine); false for a blank line.
    bool parse_row(std::string_view line, std::size_t line_no, RowState& st, ImuRow& row,
                   std::optional<std::uint32_t>& stf);
    // The common row (every needed field a plain number) straight from the line; false for
    // anything else, which parse_row then reads (or reports) with every check.
    bool parse_plain_row(std::string_view line, std::size_t line_no, RowState& st, ImuRow& row,
                         std::optional<std::uint32_t>& stf);
    bool row(std::string_view line, std::size_t line_no, RowState& st, ImuRow& r, std::optional<std::uint32_t>& stf) {
        return parse_plain_row(line, line_no, st, r, stf) || parse_row(line, line_no, st, r, stf);
    }
    void determine_rate();
    // The counter of a row from its time stamp (counts_by_stf): the packets since the last stamped
    // row (uint32 ticks wrap); a row without a stamp is the next packet. nullopt when the stamp
    // does not advance by a packet (parse_row says so).
    std::optional<std::int64_t> counter_from_stf(const RowState& st, std::optional<std::uint32_t> stf) const {
        const std::int64_t next = st.rows == 0 ? 0 : st.counter + 1;
        if (!stf || !st.have_stf) return next;
        const std::uint32_t dt = *stf - st.prev_stf;
        if (dt >= 0x80000000u) return std::nullopt;  // a step back (or a jump of 59 h)
        const auto c = st.stf_counter + static_cast<std::int64_t>(std::llround(static_cast<double>(dt) * packets_per_tick));
        if (c < next) return std::nullopt;
        return c;
    }
    static void take_stf_counter(RowState& st, std::int64_t c, std::optional<std::uint32_t> stf, std::size_t line_no) {
        st.counter = c;
        if (!stf) return;
        st.have_stf = true;
        st.prev_stf = *stf;
        st.stf_counter = c;
        st.prev_stf_line = line_no;
    }
};

void XsensTextReader::Impl::read_header() {
    std::string_view line;
    std::size_t line_no = 0;
    while (lines.next(line, line_no)) {
        const auto where = [&] { return path + ":" + std::to_string(line_no); };
        if (trim(line).empty()) continue;  // blank lines anywhere are ignored
        if (line.substr(0, 2) == "//") {
            std::string_view body = trim(line.substr(2));
            if (body.substr(0, 12) == "Update Rate:") {
                std::string_view v = trim(body.substr(12));
                if (v.size() >= 2 && iequals(v.substr(v.size() - 2), "hz")) v = trim(v.substr(0, v.size() - 2));
                const auto r = parse_double(v, true);
                if (!r) throw Error(where(), fmt::format("cannot read the update rate '{}'", trim(body.substr(12))));
                header_rate = *r;
                header_rate_line = line_no;
            } else if (body.substr(0, 9) == "DeviceId:") {
                header_device_id = std::string(trim(body.substr(9)));
            }
            continue;
        }
        header_line_no = line_no;
        delim = detect_delimiter(line);
        split(line, delim, fields);
        n_header_fields = fields.size();
        for (const auto f : fields) header_columns.emplace_back(trim(f));
        auto find = [&](Column& c) {
            for (std::size_t i = 0; i < fields.size(); ++i) {
                if (trim(fields[i]) == c.name) {
                    if (c.index >= 0) throw Error(where(), fmt::format("column {} appears twice in the header", c.name));
                    c.index = static_cast<std::ptrdiff_t>(i);
                }
            }
        };
        find(counter_col);
        find(stf_col);
        for (auto& c : acc_cols) find(c);
        for (auto& c : gyr_cols) find(c);
        if (counter_col.index < 0 && stf_col.index < 0 &&
            std::all_of(acc_cols.begin(), acc_cols.end(), [](const Column& c) { return c.index < 0; }) &&
            std::all_of(gyr_cols.begin(), gyr_cols.end(), [](const Column& c) { return c.index < 0; }))
            throw Error(where(), fmt::format("'{}' is not an Xsens column header (no PacketCounter, Acc_X, "
                                             "Gyr_X, ... column): not an MT Manager text export",
                                             line.substr(0, 60)));
        auto check_group = [&](std::array<Column, 3>& cols, const char* what, const char* option) {
            const bool none = std::all_of(cols.begin(), cols.end(), [](const Column& c) { return c.index < 0; });
            if (none)
                throw Error(path, fmt::format("no {} columns ({}, {}, {}): kneeimu needs acceleration and "
                                              "angular rate; re-export from MT Manager with '{}' enabled",
                                              what, cols[0].name, cols[1].name, cols[2].name, option));
            for (const auto& c : cols)
                if (c.index < 0) throw Error(where(), fmt::format("header has no column {}", c.name));
        };
        check_group(gyr_cols, "gyroscope", "Rate of Turn");
        check_group(acc_cols, "accelerometer", "Acceleration");
        for (const Column* c : {&counter_col, &stf_col, &acc_cols[0], &acc_cols[1], &acc_cols[2], &gyr_cols[0],
                                &gyr_cols[1], &gyr_cols[2]})
            if (c->index >= 0) needed_fields = std::max(needed_fields, static_cast<std::size_t>(c->index) + 1);
        slot_of.assign(needed_fields, kSkip);
        auto set = [&](const Column& c, int slot) {
            if (c.index >= 0) slot_of[static_cast<std::size_t>(c.index)] = static_cast<std::uint8_t>(slot);
        };
        set(counter_col, kCounter);
        set(stf_col, kStf);
        for (int k = 0; k < 3; ++k) {
            set(acc_cols[static_cast<std::size_t>(k)], kAcc + k);
            set(gyr_cols[static_cast<std::size_t>(k)], kGyr + k);
        }
        return;
    }
    throw Error(path, lines.lines_read() == 0
                          ? std::string("empty file")
                          : std::string("no header line (PacketCounter, Acc_X, ...): not an Xsens MT Manager text export"));
}

bool XsensTextReader::Impl::parse_plain_row(std::string_view line, std::size_t line_no, RowState& st, ImuRow& row,
                                            std::optional<std::uint32_t>& stf) {
    if (line.empty() || line.front() == ' ' || line.front() == '\t' || line.front() == '/') return false;
    const char* p = line.data();
    const char* const end = p + line.size();
    double v[6];
    std::uint32_t raw = 0, ticks = 0;
    bool have_ticks = true;
    for (std::size_t i = 0; i < needed_fields; ++i) {
        const std::uint8_t slot = slot_of[i];
        const char* q;
        if (slot == kStf && (p == end || *p == delim)) {
            // An empty SampleTimeFine (MT Manager leaves it blank in some exports): no time stamp,
            // as parse_row reads it; every row of such a file took the full parse, at half the speed.
            q = p;
            have_ticks = false;
        } else if (slot == kCounter || slot == kStf) {
            std::uint32_t& n = slot == kCounter ? raw : ticks;
            const auto r = std::from_chars(p, end, n);
            q = r.ptr;
            if (p == q || r.ec != std::errc()) return false;
        } else if (slot != kSkip) {
            q = detail::scan_number_field(p, end, delim, v[slot - kAcc]);
            if (!q) return false;
        } else {
            q = detail::field_end(p, end, delim);
        }
        if (q != end && *q != delim) return false;  // more in the field than a number
        if (q == end && i + 1 < needed_fields) return false;  // too few fields: parse_row says which is missing
        p = q + 1;
    }
    if (counter_col.index >= 0) {
        if (raw > 65535) return false;
        const std::int64_t delta = (static_cast<std::int64_t>(raw) - st.prev_raw_counter + 65536) % 65536;
        if (st.rows > 0 && (delta == 0 || delta > kCounterForwardMax)) return false;  // parse_row says why
        st.counter = st.rows == 0 ? raw : st.counter + delta;
        st.prev_raw_counter = raw;
        st.prev_counter_line = line_no;
    } else if (!counts_by_stf) {
        st.counter = static_cast<std::int64_t>(st.rows);
    }
    stf.reset();
    if (stf_col.index >= 0 && have_ticks) stf = ticks;
    if (counts_by_stf) {
        const auto c = counter_from_stf(st, stf);
        if (!c) return false;  // parse_row says why
        take_stf_counter(st, *c, stf, line_no);
    }
    for (int k = 0; k < 3; ++k) {
        row.acc_m_s2[k] = impossible_acc(v[k]) ? kNaN : v[k];
        row.gyr_rad_s[k] = impossible_gyr(v[3 + k]) ? kNaN : v[3 + k];
    }
    drop_placeholder_row(row.acc_m_s2, row.gyr_rad_s);
    row.counter = st.counter;
    row.line = line_no;
    ++st.rows;
    return true;
}

bool XsensTextReader::Impl::parse_row(std::string_view line, std::size_t line_no, RowState& st, ImuRow& row,
                                      std::optional<std::uint32_t>& stf) {
    // `//` lines after the header are comments (MT Manager writes none there).
    if (trim(line).empty() || line.substr(0, 2) == "//") return false;
    const auto where = [&] { return path + ":" + std::to_string(line_no); };
    split(line, delim, fields);
    if (fields.size() < needed_fields) {
        std::string missing;
        for (const Column* c : {&counter_col, &stf_col, &acc_cols[0], &acc_cols[1], &acc_cols[2], &gyr_cols[0],
                                &gyr_cols[1], &gyr_cols[2]})
            if (c->index >= static_cast<std::ptrdiff_t>(fields.size())) {
                missing = c->name;
                break;
            }
        throw Error(where(), fmt::format("row has {} fields but the header (line {}) has {}: column {} is missing",
                                       fields.size(), header_line_no, n_header_fields, missing));
    }
    const bool decimal_comma = delim != ',';
    auto value = [&](const Column& c) -> double {
        const std::string_view f = trim(fields[static_cast<std::size_t>(c.index)]);
        if (is_missing_value(f)) return kNaN;
        const auto v = parse_double(f, decimal_comma);
        if (!v) throw Error(where(), fmt::format("column {}: cannot read '{}' as a number", c.name, f));
        return std::isfinite(*v) ? *v : kNaN;  // an overflowing literal is as unusable as Inf
    };

    if (counter_col.index >= 0) {
        const std::string_view f = trim(fields[static_cast<std::size_t>(counter_col.index)]);
        std::uint32_t raw = 0;
        const auto r = std::from_chars(f.data(), f.data() + f.size(), raw);
        if (f.empty() || r.ec != std::errc() || r.ptr != f.data() + f.size())
            throw Error(where(), fmt::format("column PacketCounter: cannot read '{}' as a packet counter", f));
        if (raw > 65535) throw Error(where(), fmt::format("PacketCounter {} is out of range 0..65535", raw));
        if (st.rows == 0) {
            st.counter = raw;
        } else {
            const std::int64_t delta = (static_cast<std::int64_t>(raw) - st.prev_raw_counter + 65536) % 65536;
            if (delta == 0)
                throw Error(where(), fmt::format("PacketCounter {} repeats the counter of line {}: the file "
                                               "has duplicated rows or is not one sensor's recording",
                                               f, st.prev_counter_line));
            if (delta > kCounterForwardMax)
                throw Error(where(), fmt::format("PacketCounter {} is {} behind the counter {} of line {}: rows out of "
                                                 "order, or two recordings in one file (a gap of {} packets, over half "
                                                 "the 16-bit counter's range, cannot be told from that)",
                                                 f, 65536 - delta, st.prev_raw_counter, st.prev_counter_line, delta - 1));
            st.counter += delta;
        }
        st.prev_raw_counter = raw;
        st.prev_counter_line = line_no;
    } else if (!counts_by_stf) {
        st.counter = static_cast<std::int64_t>(st.rows);
    }

    stf.reset();
    if (stf_col.index >= 0) {
        const double t = value(stf_col);
        if (std::isfinite(t) && t >= 0.0 && t <= 4294967295.0 && t == std::floor(t))
            stf = static_cast<std::uint32_t>(t);
        else if (!std::isnan(t))
            throw Error(where(), fmt::format("column SampleTimeFine: '{}' is not a 32-bit tick count",
                                           trim(fields[static_cast<std::size_t>(stf_col.index)])));
    }
    if (counts_by_stf) {
        const auto c = counter_from_stf(st, stf);
        if (!c)
            throw Error(where(), fmt::format("SampleTimeFine {} does not advance by a sample period after {} on line "
                                             "{}: rows out of order or repeated (the file has no PacketCounter, so "
                                             "its time stamps are its time axis)",
                                             *stf, st.prev_stf, st.prev_stf_line));
        take_stf_counter(st, *c, stf, line_no);
    }
    for (int k = 0; k < 3; ++k) {
        // Beyond any sensor's range (recording.hpp): a bad value, as NaN, never an inf downstream.
        const double a = value(acc_cols[static_cast<std::size_t>(k)]);
        const double g = value(gyr_cols[static_cast<std::size_t>(k)]);
        row.acc_m_s2[k] = impossible_acc(a) ? kNaN : a;
        row.gyr_rad_s[k] = impossible_gyr(g) ? kNaN : g;
    }
    drop_placeholder_row(row.acc_m_s2, row.gyr_rad_s);
    row.counter = st.counter;
    row.line = line_no;
    ++st.rows;
    return true;
}

void XsensTextReader::Impl::determine_rate() {
    // Reads ahead (the first rows, or only the first one when the header states the rate), then
    // seeks back: the rows are parsed again by next(), with the same checks.
    const std::uint64_t data_offset = lines.offset();
    const std::size_t lines_before = lines.lines_read();
    // With a stated rate, a shorter prescan only checks it against SampleTimeFine.
    const bool want_stf = !header_rate && stf_col.index >= 0;
    const std::size_t limit = want_stf ? kRatePrescanRows : stf_col.index >= 0 ? kRateCheckRows : 1;
    RowState st;
    ImuRow row;
    std::optional<std::uint32_t> stf;
    std::vector<std::pair<std::uint32_t, std::int64_t>> stamps;  // (SampleTimeFine, counter)
    std::string_view line;
    std::size_t line_no = 0;
    while (st.rows < limit && lines.next(line, line_no))
        if (this->row(line, line_no, st, row, stf) && stf) stamps.emplace_back(*stf, row.counter);
    if (st.rows == 0) throw Error(path, fmt::format("no data rows after the header (line {})", header_line_no));
    lines.seek(data_offset, lines_before);

    // Rate from SampleTimeFine: median ticks per packet, then the mean over the packets near it.
    std::optional<double> stf_rate;
    std::vector<std::pair<double, double>> steps;  // (ticks, packets)
    for (std::size_t i = 1; i < stamps.size(); ++i) {
        const std::uint32_t dt = stamps[i].first - stamps[i - 1].first;  // uint32 wrap
        const std::int64_t dc = stamps[i].second - stamps[i - 1].second;
        if (dt > 0 && dc > 0) steps.emplace_back(static_cast<double>(dt), static_cast<double>(dc));
    }
    if (!steps.empty()) {
        std::vector<double> per_packet;
        per_packet.reserve(steps.size());
        for (const auto& [dt, dc] : steps) per_packet.push_back(dt / dc);
        auto mid = per_packet.begin() + static_cast<std::ptrdiff_t>(per_packet.size() / 2);
        std::nth_element(per_packet.begin(), mid, per_packet.end());
        const double median = *mid;
        double ticks = 0.0, packets = 0.0;
        for (const auto& [dt, dc] : steps)
            if (std::abs(dt / dc - median) <= 0.05 * median) {
                ticks += dt;
                packets += dc;
            }
        stf_rate = kTicksPerSecond * packets / ticks;
    }

    const std::optional<double> file_rate = header_rate ? header_rate : stf_rate;
    const std::string rate_where = header_rate ? path + ":" + std::to_string(header_rate_line) : path;
    const char* rate_origin = header_rate ? "its '// Update Rate' line" : "its SampleTimeFine column";
    if (file_rate) {
        detail::check_file_rate(rate_where, *file_rate, rate_origin);
        if (header_rate && stf_rate)
            detail::check_stated_rate(rate_where, *header_rate, "the '// Update Rate' line", *stf_rate,
                                      "the SampleTimeFine column");
        if (options.rate_hz > 0.0 && std::abs(options.rate_hz - *file_rate) > 0.01 * *file_rate)
            throw Error(rate_where, fmt::format("the file states {} (from {}) but --rate gives {}; drop --rate "
                                                "or check that this is the right file",
                                                format_rate(*file_rate), rate_origin, format_rate(options.rate_hz)));
        rate_hz = *file_rate;
        rate_source = header_rate ? "the '// Update Rate' line" : "the SampleTimeFine column";
    } else if (options.rate_hz > 0.0) {
        rate_hz = options.rate_hz;
        rate_source = "--rate";
    } else {
        throw Error(path, "sample rate unknown: the file has no '// Update Rate' line and no SampleTimeFine; "
                          "give it with --rate HZ");
    }
    if (counter_col.index < 0 && !stamps.empty()) {
        counts_by_stf = true;
        packets_per_tick = rate_hz / kTicksPerSecond;
        // Counters were row numbers in the prescan: the first stamp's row is that many packets in.
        clock_start_s = static_cast<double>(stamps.front().first) / kTicksPerSecond -
                        static_cast<double>(stamps.front().second) / rate_hz;
    }
}

XsensTextReader::XsensTextReader(const std::string& path, const XsensReadOptions& options) {
    detail::check_option_rate(path, options.rate_hz);
    impl_ = std::make_unique<Impl>(path, options);
    impl_->read_header();
    impl_->determine_rate();
    impl_->device_id = !impl_->header_device_id.empty() ? impl_->header_device_id : device_id_from_file_name(path);
}

XsensTextReader::~XsensTextReader() = default;

bool XsensTextReader::next(ImuRow& row) {
    std::string_view line;
    std::size_t line_no = 0;
    std::optional<std::uint32_t> stf;
    while (impl_->lines.next(line, line_no))
        if (impl_->row(line, line_no, impl_->state, row, stf)) return true;
    return false;
}

const std::string& XsensTextReader::source() const { return impl_->path; }
const std::string& XsensTextReader::device_id() const { return impl_->device_id; }
double XsensTextReader::rate_hz() const { return impl_->rate_hz; }
CounterOrigin XsensTextReader::counter_origin() const {
    if (impl_->counter_col.index >= 0) return CounterOrigin::packet_counter;
    return impl_->counts_by_stf ? CounterOrigin::time_column : CounterOrigin::row_number;
}
double XsensTextReader::clock_start_s() const { return impl_->clock_start_s; }
const std::string& XsensTextReader::rate_origin() const { return impl_->rate_source; }
const std::vector<std::string>& XsensTextReader::columns() const { return impl_->header_columns; }
std::size_t XsensTextReader::rows_hint() const {
    // A data row has at least one character and a delimiter (or its end of line) per needed field.
    return impl_->lines.lines_left_estimate(2 * impl_->needed_fields);
}

ImuRecording read_xsens_text(const std::string& path, const XsensReadOptions& options) {
    XsensTextReader reader(path, options);
    return read_xsens_text(reader);
}

ImuRecording read_xsens_text(XsensTextReader& reader) {
    ImuRecording rec;
    rec.source = reader.source();
    rec.rate_hz = reader.rate_hz();
    rec.device_id = reader.device_id();
    rec.counter_origin = reader.counter_origin();
    rec.clock_start_s = reader.clock_start_s();
    ImuRow row;
    auto add = [&] {
        rec.counter.push_back(row.counter);
        rec.acc_m_s2.push_back(row.acc_m_s2);
        rec.gyr_rad_s.push_back(row.gyr_rad_s);
        rec.line.push_back(row.line);
    };
    if (!reader.next(row)) return rec;
    // Reserved once the first block is read (the estimate needs its lines).
    detail::reserve_rows(rec, reader.rows_hint() + 1, true);
    add();
    while (reader.next(row)) add();
    return rec;
}

void write_xsens_text(const std::string& path, const ImuRecording& rec) {
    const std::size_t n = rec.counter.size();
    if (rec.acc_m_s2.size() != n || rec.gyr_rad_s.size() != n)
        throw Error(path, fmt::format("cannot write: recording has {} counters but {} acc and {} gyr samples", n,
                                      rec.acc_m_s2.size(), rec.gyr_rad_s.size()));
    // Only what every reader reads back: a file of another rate would be refused by all of them.
    if (!readable_rate(rec.rate_hz))
        throw Error(path, fmt::format("cannot write: sample rate {} Hz is outside [{:g}, {:g}] Hz", rec.rate_hz,
                                      kMinSampleRateHz, kMaxSampleRateHz));
    // "100.0Hz" as MT Manager writes it; other rates with all the digits they need to read back.
    const double r10 = rec.rate_hz * 10.0;
    const std::string rate_text =
        r10 == std::round(r10) ? fmt::format("{:.1f}", rec.rate_hz) : fmt::format("{}", rec.rate_hz);

    detail::write_atomically(path, [&](std::ostream& out) {
        fmt::memory_buffer buf;
        auto it = std::back_inserter(buf);
        fmt::format_to(it, "// Start Time: Unknown\n// Update Rate: {}Hz\n// Filter Profile: human (46.1)\n"
                           "// Firmware Version: 4.4.0\n",
                       rate_text);
        fmt::format_to(it, "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n");
        auto put = [&](double v) {
            if (std::isfinite(v))
                fmt::format_to(it, "\t{:.9g}", v);
            else
                fmt::format_to(it, "\tNaN");
        };
        for (std::size_t i = 0; i < n; ++i) {
            const std::int64_t c = rec.counter[i];
            const std::int64_t raw = ((c % 65536) + 65536) % 65536;
            const auto ticks = static_cast<std::uint32_t>(
                static_cast<std::uint64_t>(std::llround(static_cast<double>(c) * kTicksPerSecond / rec.rate_hz)));
            fmt::format_to(it, "{:05d}\t{}", raw, ticks);
            for (int k = 0; k < 3; ++k) put(rec.acc_m_s2[i][k]);
            for (int k = 0; k < 3; ++k) put(rec.gyr_rad_s[i][k]);
            buf.push_back('\n');
            if (buf.size() > (1u << 16)) {
                out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
                buf.clear();
            }
        }
        out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    });
}

}  // namespace kneeimu
