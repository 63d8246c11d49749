// Reading stage: format detection from content, and read_imu / probe_imu over every reader.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "read/input_file.hpp"
#include "read/readers.hpp"
#include "read/text_util.hpp"

namespace kneeimu {

const char* format_name(ImuFormat f) {
    switch (f) {
        case ImuFormat::xsens_text: return "xsens-text";
        case ImuFormat::xsens_mtb: return "xsens-mtb";
        case ImuFormat::movella_dot_csv: return "movella-dot-csv";
        case ImuFormat::apdm_csv: return "apdm-csv";
        case ImuFormat::apdm_h5: return "apdm-h5";
        case ImuFormat::generic_csv: return "generic-csv";
    }
    return "unknown";
}

namespace detail {

void drop_impossible_values(MultiRead& m) {
    for (auto& d : m.devices) {
        for (std::size_t i = 0; i < d.rec.acc_m_s2.size() && i < d.rec.gyr_rad_s.size(); ++i)
            drop_placeholder_row(d.rec.acc_m_s2[i], d.rec.gyr_rad_s[i]);
        for (auto& a : d.rec.acc_m_s2)
            for (int k = 0; k < 3; ++k)
                if (impossible_acc(a[k])) a[k] = std::numeric_limits<double>::quiet_NaN();
        for (auto& g : d.rec.gyr_rad_s)
            for (int k = 0; k < 3; ++k)
                if (impossible_gyr(g[k])) g[k] = std::numeric_limits<double>::quiet_NaN();
    }
}


void check_file_rate(const std::string& where, double rate_hz, std::string_view origin, std::string_view hint) {
    if (readable_rate(rate_hz)) return;
    throw Error(where, fmt::format("sample rate {:g} Hz from {} is outside [{:g}, {:g}] Hz: {}", rate_hz, origin,
                                   kMinSampleRateHz, kMaxSampleRateHz,
                                   hint.empty() ? std::string_view("check that this is the right file") : hint));
}

void check_stated_rate(const std::string& where, double stated_hz, std::string_view stated, double measured_hz,
                       std::string_view measured) {
    if (std::abs(stated_hz - measured_hz) <= kStatedRateMismatch * measured_hz) return;
    throw Error(where, fmt::format("{} states {:g} Hz but {} advances at {:g} Hz: the header was edited or belongs to "
                                   "another recording, so the time axis cannot be trusted",
                                   stated, stated_hz, measured, measured_hz));
}

void check_option_rate(const std::string& where, double rate_hz) {
    if (rate_hz == 0.0 || readable_rate(rate_hz)) return;
    throw Error(where, fmt::format("invalid --rate {:g}: give a sample rate in [{:g}, {:g}] Hz", rate_hz,
                                   kMinSampleRateHz, kMaxSampleRateHz));
}

double resolve_rate(const std::string& path, double file_rate, const char* origin, double option_rate,
                    std::string_view hint) {
    check_option_rate(path, option_rate);
    if (file_rate > 0.0) {
        check_file_rate(path, file_rate, origin, hint);
        if (option_rate > 0.0 && std::abs(option_rate - file_rate) > 0.01 * file_rate)
            throw Error(path, fmt::format("the file states {:g} Hz (from {}) but --rate gives {:g} Hz; drop --rate "
                                          "or check that this is the right file",
                                          file_rate, origin, option_rate));
        return file_rate;
    }
    if (option_rate > 0.0) return option_rate;
    throw Error(path, "sample rate unknown: the file does not state it; give it with --rate HZ");
}

void counters_from_time(ImuRecording& rec, const std::vector<double>& t) {
    rec.counter.clear();
    if (t.empty()) return;
    const double t0 = t.front();
    rec.clock_start_s = t0;
    rec.counter_origin = CounterOrigin::time_column;
    for (std::size_t i = 0; i < t.size(); ++i) {
        if (!std::isfinite(t[i]))
            throw Error(fmt::format("{}:{}", rec.source, i < rec.line.size() ? rec.line[i] : i + 1), "time is NaN");
        const auto c = static_cast<std::int64_t>(std::llround((t[i] - t0) * rec.rate_hz));
        if (!rec.counter.empty() && c <= rec.counter.back())
            throw Error(fmt::format("{}:{}", rec.source, i < rec.line.size() ? rec.line[i] : i + 1),
                        fmt::format("time {:.6f} s does not advance by a sample period (1/{:g} Hz) after the "
                                    "previous row",
                                    t[i], rec.rate_hz));
        rec.counter.push_back(c);
    }
}

namespace {

std::string lower(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::string norm_unit(std::string u) {
    u = lower(std::string(trim(u)));
    if (u == "m/s2" || u == "m/s²") return "m/s^2";
    if (u == "dps" || u == "°/s") return "deg/s";
    return u;
}

std::string head_bytes(const std::string& path, std::size_t n) {
    // InputFile: a FIFO with no writer times out, a pipe's bytes are kept for the reader after.
    InputFile in(path, "a sensor file");
    std::string s(n, '\0');
    std::size_t got = 0;
    while (got < n) {
        const std::size_t k = in.read(s.data() + got, n - got);
        if (k == 0) break;
        got += k;
    }
    s.resize(got);
    return s;
}

// UTF-16 text (Windows "Unicode" export): a byte order mark, or NUL in every other byte of what
// would otherwise be ASCII text.
bool looks_like_utf16(const std::string& s) {
    if (s.size() >= 2 && ((s[0] == '\xFF' && s[1] == '\xFE') || (s[0] == '\xFE' && s[1] == '\xFF'))) return true;
    const std::size_t n = std::min<std::size_t>(s.size(), 512) & ~std::size_t{1};
    if (n < 8) return false;
    std::size_t zeros_even = 0, zeros_odd = 0;
    for (std::size_t i = 0; i < n; ++i) (i % 2 ? zeros_odd : zeros_even) += s[i] == '\0';
    const std::size_t half = n / 2;
    return (zeros_odd * 10 >= half * 9 && zeros_even == 0) || (zeros_even * 10 >= half * 9 && zeros_odd == 0);
}

std::string hex_head(const std::string& s) {
    std::string r;
    for (std::size_t i = 0; i < std::min<std::size_t>(8, s.size()); ++i)
        r += fmt::format("{}{:02X}", i ? " " : "", static_cast<unsigned char>(s[i]));
    return r;
}

bool looks_like_xbus(const std::string& s) {
    const auto* b = reinterpret_cast<const unsigned char*>(s.data());
    if (s.size() < 5 || b[0] != 0xFA) return false;
    std::size_t len = b[3], head = 4;
    if (len == 0xFF) {
        if (s.size() < 7) return false;
        len = (std::size_t(b[4]) << 8) | b[5];
        head = 6;
    }
    if (head + len >= s.size()) return true;  // first message longer than the probe: trust the preamble
    unsigned sum = 0;
    for (std::size_t k = 1; k <= head + len; ++k) sum += b[k];
    return (sum & 0xFF) == 0;
}

// The one read option that concerns an Xsens text export (the rate).
XsensReadOptions xsens_options(const ReadOptions& o) {
    XsensReadOptions xo;
    xo.rate_hz = o.rate_hz;
    return xo;
}

DeviceRead from_xsens_text(const std::string& path, const ReadOptions& o) {
    XsensTextReader reader(path, xsens_options(o));
    DeviceRead d;
    d.rate_origin = reader.rate_origin();
    d.channels = xsens_column_groups(reader.columns());
    d.rec = read_xsens_text(reader);
    return d;
}

MultiRead read_devices_raw(const std::string& path, ImuFormat f, const ReadOptions& o) {
    switch (f) {
        case ImuFormat::xsens_text: {
            MultiRead m;
            m.devices.push_back(from_xsens_text(path, o));
            return m;
        }
        case ImuFormat::xsens_mtb: return read_mtb_devices(path, o);
        case ImuFormat::movella_dot_csv: return read_dot_csv_devices(path, o);
        case ImuFormat::apdm_csv: return read_apdm_csv_devices(path, o);
        case ImuFormat::apdm_h5: return read_apdm_h5_devices(path, o);
        case ImuFormat::generic_csv: return read_generic_csv_devices(path, o);
    }
    throw Error(path, "unknown format");
}

MultiRead read_devices(const std::string& path, ImuFormat f, const ReadOptions& o) {
    MultiRead m = read_devices_raw(path, f, o);
    drop_impossible_values(m);
    return m;
}

/// Format to read `path` as: --columns means generic CSV (for any text file).
ImuFormat effective_format(const std::string& path, const ReadOptions& o) {
    const ImuFormat f = detect_format(path);
    if (!o.columns.empty()) {
        if (f == ImuFormat::xsens_mtb || f == ImuFormat::apdm_h5)
            throw Error(path, fmt::format("--columns is for generic CSV, but this file is {} (binary)", format_name(f)));
        return ImuFormat::generic_csv;
    }
    return f;
}

void check_units(const std::string& path, ImuFormat f, const MultiRead& m, const ReadOptions& o) {
    if (f == ImuFormat::generic_csv) return;
    for (const auto& d : m.devices) {
        if (!o.gyr_unit.empty() && norm_unit(o.gyr_unit) != norm_unit(d.gyr_unit))
            throw Error(path, fmt::format("--gyr-unit {} given, but this {} file's gyroscope is in {} (kneeimu "
                                          "converts it): drop --gyr-unit or check the file",
                                          o.gyr_unit, format_name(f), d.gyr_unit));
        if (!o.acc_unit.empty() && norm_unit(o.acc_unit) != norm_unit(d.acc_unit))
            throw Error(path, fmt::format("--acc-unit {} given, but this {} file's accelerometer is in {}: drop "
                                          "--acc-unit or check the file",
                                          o.acc_unit, format_name(f), d.acc_unit));
    }
}

std::string list_devices(const MultiRead& m) {
    std::string s;
    for (const auto& d : m.devices) {
        s += (s.empty() ? "" : ", ") + d.rec.device_id;
        if (!d.label.empty() && d.label != d.rec.device_id) s += " (" + d.label + ")";
    }
    return s;
}

ImuRecording pick(const std::string& path, ImuFormat f, MultiRead m, const ReadOptions& o) {
    check_units(path, f, m, o);
    if (o.device.empty()) {
        if (m.devices.size() == 1) return std::move(m.devices.front().rec);
        throw Error(path, fmt::format("the file holds {} devices: {}; choose one (device id or label)",
                                      m.devices.size(), list_devices(m)));
    }
    const std::string want = lower(o.device);
    for (auto& d : m.devices)
        if (lower(d.rec.device_id) == want || (!d.label.empty() && lower(d.label) == want)) return std::move(d.rec);
    throw Error(path, fmt::format("no device '{}' in the file; it holds: {}", o.device, list_devices(m)));
}

}  // namespace

namespace {

// One sample into a summary's counts (samples, counters, lost packets, bad values): the same
// for a recording in memory and for rows read one by one.
void tally_sample(std::int64_t counter, const Eigen::Vector3d& acc_m_s2, const Eigen::Vector3d& gyr_rad_s,
                  DeviceSummary& ds) {
    if (ds.samples == 0) ds.first_counter = counter;
    else ds.lost_packets += static_cast<std::size_t>(counter - ds.last_counter - 1);
    ds.last_counter = counter;
    ++ds.samples;
    for (int k = 0; k < 3; ++k) ds.bad_values += (!std::isfinite(acc_m_s2[k])) + (!std::isfinite(gyr_rad_s[k]));
}

double tallied_duration_s(const DeviceSummary& ds, double rate_hz) {
    return rate_hz > 0 ? double(ds.last_counter - ds.first_counter) / rate_hz : 0.0;
}

}  // namespace

void count_samples(const ImuRecording& r, DeviceSummary& ds) {
    for (std::size_t i = 0; i < r.size(); ++i) tally_sample(r.counter[i], r.acc_m_s2[i], r.gyr_rad_s[i], ds);
    ds.duration_s = tallied_duration_s(ds, r.rate_hz);
}

// An Xsens text export's summary row by row: memory stays bounded whatever the file's length.
DeviceSummary summarize_xsens_text(const std::string& path, const ReadOptions& o) {
    XsensTextReader reader(path, xsens_options(o));
    DeviceSummary ds;
    ds.device_id = reader.device_id();
    ds.rate_hz = reader.rate_hz();
    ds.rate_origin = reader.rate_origin();
    ds.channels = xsens_column_groups(reader.columns());
    ImuRow row;
    while (reader.next(row)) tally_sample(row.counter, row.acc_m_s2, row.gyr_rad_s, ds);
    ds.duration_s = tallied_duration_s(ds, ds.rate_hz);
    return ds;
}

}  // namespace detail

ImuFormat detect_format(const std::string& path) {
    using namespace detail;
    const std::string head = head_bytes(path, 70000);
    if (head.empty()) throw Error(path, "empty file");
    if (head.size() >= 8 && head.compare(0, 8, "\x89HDF\r\n\x1a\n", 8) == 0) return ImuFormat::apdm_h5;
    if (static_cast<unsigned char>(head[0]) == 0xFA) {
        if (looks_like_xbus(head)) return ImuFormat::xsens_mtb;
        throw Error(path, fmt::format("starts with 0xFA like an Xsens .mtb but its first Xbus message has a wrong "
                                      "checksum (first bytes {}): corrupted .mtb?",
                                      hex_head(head)));
    }
    if (looks_like_utf16(head))
        throw Error(path, "is UTF-16 text (a Windows \"Unicode\" export); kneeimu reads UTF-8 or ASCII text: "
                          "convert it with `iconv -f UTF-16 -t UTF-8 FILE > FILE-utf8.txt`");
    const std::size_t text_part = std::min<std::size_t>(head.size(), 4096);
    if (std::find(head.begin(), head.begin() + static_cast<std::ptrdiff_t>(text_part), '\0') !=
        head.begin() + static_cast<std::ptrdiff_t>(text_part))
        throw Error(path, fmt::format("binary file that is none of the known formats (first bytes {}); kneeimu "
                                      "reads Xsens .txt/.mtb, Movella DOT CSV, APDM CSV/.h5 and generic CSV",
                                      hex_head(head)));
    const auto lines = split_lines(std::string_view(head).substr(0, std::min<std::size_t>(head.size(), 16384)));
    std::size_t first = 0;
    while (first < lines.size() && trim(lines[first]).empty()) ++first;
    if (first == lines.size()) throw Error(path, "only blank lines");
    const auto l0 = trim(lines[first]);
    if (l0.substr(0, 2) == "//") return ImuFormat::xsens_text;
    if (istarts_with(l0, "Format=")) return ImuFormat::apdm_csv;
    for (std::size_t i = first; i < lines.size() && i < first + 40; ++i) {
        const auto l = lines[i];
        if (istarts_with(trim(l), "Time,") && l.find("/Acceleration/") != std::string_view::npos)
            return ImuFormat::apdm_csv;
        if (l.find("PacketCounter") != std::string_view::npos &&
            (l.find("Acc_") != std::string_view::npos || l.find("Gyr_") != std::string_view::npos ||
             l.find("SampleTimeFine") != std::string_view::npos || l.find("Euler_") != std::string_view::npos ||
             l.find("Quat_") != std::string_view::npos)) {
            const auto ext = lower(std::filesystem::path(path).extension().string());
            // MT Manager writes .txt (with `//` lines); the DOT app writes comma-separated .csv.
            if (detect_delimiter(l) == ',' && ext != ".txt") return ImuFormat::movella_dot_csv;
            return ImuFormat::xsens_text;
        }
    }
    return ImuFormat::generic_csv;
}

ImuRecording read_imu(const std::string& path, const ReadOptions& options) {
    const ImuFormat f = detail::effective_format(path, options);
    return detail::pick(path, f, detail::read_devices(path, f, options), options);
}

ImuRecording read_imu_as(const std::string& path, ImuFormat format, const ReadOptions& options) {
    const ImuFormat found = detect_format(path);
    const bool text_as_generic = format == ImuFormat::generic_csv && found != ImuFormat::xsens_mtb &&
                                 found != ImuFormat::apdm_h5;
    if (found != format && !text_as_generic)
        throw Error(path, fmt::format("expected {}, found {} (from the file's content)", format_name(format),
                                      format_name(found)));
    return detail::pick(path, format, detail::read_devices(path, format, options), options);
}

std::unique_ptr<ImuRowSource> open_imu_rows(const std::string& path, const ReadOptions& options) {
    const ImuFormat f = detail::effective_format(path, options);
    if (f != ImuFormat::xsens_text) return std::make_unique<RecordingRows>(read_imu(path, options));
    auto reader = std::make_unique<XsensTextReader>(path, detail::xsens_options(options));
    // The unit and device checks of read_imu, on a recording without rows.
    detail::MultiRead m;
    m.devices.emplace_back();
    m.devices.back().rec.device_id = reader->device_id();
    (void)detail::pick(path, f, std::move(m), options);
    return reader;
}

std::vector<ImuRecording> read_imu_all(const std::string& path, const ReadOptions& options) {
    const ImuFormat f = detail::effective_format(path, options);
    auto m = detail::read_devices(path, f, options);
    detail::check_units(path, f, m, options);
    std::vector<ImuRecording> out;
    for (auto& d : m.devices) out.push_back(std::move(d.rec));
    return out;
}

// Declared in read.hpp since issue 7 but never defined (a link error for any caller).
std::vector<ImuRecording> read_xsens_mtb(const std::string& path, const ReadOptions& options) {
    const ImuFormat found = detect_format(path);
    if (found != ImuFormat::xsens_mtb)
        throw Error(path, fmt::format("expected {}, found {} (from the file's content)",
                                      format_name(ImuFormat::xsens_mtb), format_name(found)));
    auto m = detail::read_mtb_devices(path, options);
    detail::drop_impossible_values(m);
    detail::check_units(path, ImuFormat::xsens_mtb, m, options);
    std::vector<ImuRecording> out;
    for (auto& d : m.devices) out.push_back(std::move(d.rec));
    return out;
}

FileSummary probe_imu(const std::string& path, const ReadOptions& options) {
    const ImuFormat f = detail::effective_format(path, options);
    if (f == ImuFormat::xsens_mtb) return detail::probe_mtb(path, options);
    detail::MultiRead m;
    std::optional<DeviceSummary> streamed;  // an Xsens text export, never held whole
    try {
        if (f == ImuFormat::xsens_text) streamed = detail::summarize_xsens_text(path, options);
        else m = detail::read_devices(path, f, options);
    } catch (const Error&) {
        // An export lacking what kneeimu needs still shows what it holds, and what to supply.
        std::optional<FileSummary> partial;
        if (f == ImuFormat::xsens_text) {
            try {
                partial = detail::probe_xsens_text_partial(path, options.rate_hz);
            } catch (const Error&) {
            }
        }
        if (!partial) throw;
        return *partial;
    }
    FileSummary s;
    s.path = path;
    s.format = f;
    s.notes = m.notes;
    if (streamed) s.devices.push_back(*streamed);
    for (const auto& d : m.devices) {
        const ImuRecording& r = d.rec;
        DeviceSummary ds;
        ds.device_id = r.device_id;
        ds.label = d.label;
        ds.rate_hz = r.rate_hz;
        ds.rate_origin = d.rate_origin;
        ds.channels = d.channels;
        detail::count_samples(r, ds);
        s.devices.push_back(ds);
    }
    return s;
}

}  // namespace kneeimu
