// Reading stage: what `kneeimu info` shows of an Xsens text export the reader refuses (a
// missing channel or rate), and the channel names of an export's header.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "kneeimu/read.hpp"
#include "read/readers.hpp"
#include "read/text_util.hpp"

namespace kneeimu {

using detail::detect_delimiter;
using detail::iequals;
using detail::parse_double;
using detail::split;
using detail::trim;

namespace detail {

std::vector<std::string> xsens_column_groups(const std::vector<std::string>& columns) {
    // Consecutive columns with the same stem (Acc_X, Acc_Y, Acc_Z; Mat[1][1], ...) form one channel.
    auto stem = [](const std::string& c) { return c.substr(0, c.find_first_of("_[")); };
    std::vector<std::string> groups;
    std::string prev;
    for (const auto& c : columns) {
        if (c.empty()) continue;
        if (!groups.empty() && stem(c) == prev && c.find_first_of("_[") != std::string::npos) groups.back() += "," + c;
        else groups.push_back(c);
        prev = stem(c);
    }
    for (auto& g : groups) {
        if (g == "Acc_X,Acc_Y,Acc_Z") g += " [m/s^2]";
        if (g == "Gyr_X,Gyr_Y,Gyr_Z") g += " [rad/s]";
    }
    return groups;
}

std::optional<FileSummary> probe_xsens_text_partial(const std::string& path, double option_rate_hz) {
    LineReader lines(path, "an Xsens text export");
    std::string_view line;
    std::size_t line_no = 0;
    std::optional<double> header_rate;
    std::string device_id;
    std::vector<std::string> columns;
    char delim = '\t';
    while (lines.next(line, line_no)) {  // the `//` lines, then the column header
        if (trim(line).empty()) continue;
        if (line.substr(0, 2) != "//") {
            delim = detect_delimiter(line);
            for (const auto f : split(line, delim)) columns.emplace_back(trim(f));
            break;
        }
        const std::string_view body = trim(line.substr(2));
        if (body.substr(0, 12) == "Update Rate:") {
            std::string_view v = trim(body.substr(12));
            if (v.size() >= 2 && iequals(v.substr(v.size() - 2), "hz")) v = trim(v.substr(0, v.size() - 2));
            header_rate = parse_double(v, true);
        } else if (body.substr(0, 9) == "DeviceId:") {
            device_id = std::string(trim(body.substr(9)));
        }
    }
    auto has = [&](const char* name) { return std::find(columns.begin(), columns.end(), name) != columns.end(); };
    const bool acc = has("Acc_X") && has("Acc_Y") && has("Acc_Z"), gyr = has("Gyr_X") && has("Gyr_Y") && has("Gyr_Z");
    if (columns.empty() || (!has("PacketCounter") && !acc && !gyr)) return std::nullopt;  // not an export
    std::vector<std::string> sorted = columns;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) return std::nullopt;  // a broken header
    DeviceSummary ds;
    ds.device_id = !device_id.empty() ? device_id : device_id_from_file_name(path);
    ds.channels = xsens_column_groups(columns);
    ds.readable = false;
    if (header_rate) ds.rate_hz = *header_rate, ds.rate_origin = "the '// Update Rate' line";
    else if (option_rate_hz > 0.0) ds.rate_hz = option_rate_hz, ds.rate_origin = "--rate";
    // Rows and counters: what the file holds, without the reader's checks.
    auto column = [&](const char* name) {
        return static_cast<std::size_t>(std::find(columns.begin(), columns.end(), name) - columns.begin());
    };
    const std::size_t counter_col = column("PacketCounter"), stf_col = column("SampleTimeFine");
    std::vector<std::string_view> fields;
    std::optional<std::int64_t> first, last;
    std::size_t stf_values = 0;
    while (lines.next(line, line_no)) {
        if (trim(line).empty() || line.substr(0, 2) == "//") continue;
        ++ds.samples;
        split(line, delim, fields);
        if (stf_col < fields.size()) {
            const auto v = parse_double(trim(fields[stf_col]), false);
            stf_values += v && std::isfinite(*v);
        }
        if (counter_col >= fields.size()) continue;
        // Read as the reader reads it (an unsigned integer): a "nan" or "1e300" here is no counter.
        const std::string_view f = trim(fields[counter_col]);
        std::uint32_t c = 0;
        const auto r = std::from_chars(f.data(), f.data() + f.size(), c);
        if (f.empty() || r.ec != std::errc() || r.ptr != f.data() + f.size()) continue;
        last = c;
        if (!first) first = last;
    }
    const bool rate = header_rate.has_value() || stf_values >= 2 || option_rate_hz > 0.0;
    if (ds.samples == 0 || (acc && gyr && rate)) return std::nullopt;  // the reader's error stands
    if (first) {
        ds.first_counter = *first;
        ds.last_counter = *last;
        // Unwrapped counters only (16-bit counters wrap: then the gaps are not known here).
        const std::int64_t span = *last - *first + 1;
        if (span >= static_cast<std::int64_t>(ds.samples)) ds.lost_packets = static_cast<std::size_t>(span) - ds.samples;
    }
    if (ds.rate_hz > 0.0)
        ds.duration_s = static_cast<double>(first ? ds.last_counter - ds.first_counter : std::int64_t(ds.samples) - 1) /
                        ds.rate_hz;
    std::vector<std::string> missing;
    if (!gyr) missing.push_back("no gyroscope columns (Gyr_X, Gyr_Y, Gyr_Z): re-export from MT Manager with "
                                "'Rate of Turn' enabled");
    if (!acc) missing.push_back("no accelerometer columns (Acc_X, Acc_Y, Acc_Z): re-export from MT Manager with "
                                "'Acceleration' enabled");
    if (!rate) missing.push_back("no sample rate (no '// Update Rate' line, no SampleTimeFine values): give it with "
                                 "--rate HZ");
    ds.note = "kneeimu needs acceleration, angular rate and the sample rate; missing: ";
    for (std::size_t i = 0; i < missing.size(); ++i) ds.note += (i ? "; " : "") + missing[i];
    FileSummary s;
    s.path = path;
    s.format = ImuFormat::xsens_text;
    s.devices.push_back(ds);
    return s;
}

}  // namespace detail

}  // namespace kneeimu
