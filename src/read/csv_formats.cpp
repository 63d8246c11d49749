// Reading stage: Movella DOT CSV, APDM Opal CSV (both layouts) and generic CSV with a mapping.
#include <algorithm>
#include <cmath>
#include <array>
#include <cstdint>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"
#include "kneeimu/read.hpp"
#include "read/plain_row.hpp"
#include "read/readers.hpp"
#include "read/text_util.hpp"

namespace kneeimu::detail {
namespace {

constexpr double kG = kStandardGravity_m_s2;  // readings in g

std::string lower(std::string_view s) {
    std::string r(s);
    for (auto& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return r;
}

/// "FILE:LINE", formatted only for an error (not once per row).
struct At {
    const std::string& path;
    std::size_t line;
    operator std::string() const { return fmt::format("{}:{}", path, line); }
};

/// A field as a number (NaN for blank/NaN/Inf); throws naming the line and column otherwise.
double number(std::string_view f, const At& where, std::string_view col, bool decimal_comma = false) {
    // The common case first: a plain number, nothing around it.
    double x = 0.0;
    const auto r = fast_float::from_chars(f.data(), f.data() + f.size(), x);
    if (r.ec == std::errc() && r.ptr == f.data() + f.size() && !f.empty() && std::isfinite(x)) return x;
    f = trim(f);
    if (is_missing_value(f)) return kNaN;
    const auto v = parse_double(f, decimal_comma);
    if (!v) throw Error(where, fmt::format("column {}: cannot read '{}' as a number", col, f));
    return std::isfinite(*v) ? *v : kNaN;
}

std::ptrdiff_t find_col(const std::vector<std::string_view>& h, std::string_view name) {
    for (std::size_t i = 0; i < h.size(); ++i)
        if (iequals(trim(h[i]), name)) return static_cast<std::ptrdiff_t>(i);
    return -1;
}

double gyr_factor(const std::string& unit, const std::string& where) {
    const std::string u = lower(trim(unit));
    if (u.empty() || u == "rad/s") return 1.0;
    if (u == "deg/s" || u == "dps" || u == "°/s") return kRadPerDeg;
    throw Error(where, fmt::format("unknown gyroscope unit '{}': use rad/s or deg/s", unit));
}
double acc_factor(const std::string& unit, const std::string& where) {
    const std::string u = lower(trim(unit));
    if (u.empty() || u == "m/s^2" || u == "m/s2" || u == "m/s²") return 1.0;
    if (u == "g") return kG;
    throw Error(where, fmt::format("unknown accelerometer unit '{}': use m/s^2 or g", unit));
}

bool is_packet_counter(double v) { return v >= 0 && v <= 4294967295.0 && v == std::floor(v); }

/// `--columns` "time=t,acc_x=ax,...": kneeimu's key -> the file's column name. Every command and
/// the Python binding reach the generic CSV through here. Each key at most once, each column for
/// at most one key (names are matched ignoring case and surrounding blanks, as the header is);
/// acc_x..gyr_z required. Errors are UsageErrors "--columns: reason" naming the keys and the column.
std::map<std::string, std::string> parse_column_mapping(const std::string& columns) {
    static const std::vector<std::string> keys{"time", "counter", "acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z"};
    std::map<std::string, std::string> map;
    std::vector<std::string> order;  // keys as given, for the messages
    std::vector<std::string_view> kv;
    split(columns, ',', kv);
    for (auto p : kv) {
        const auto eq = p.find('=');
        if (eq == std::string_view::npos) throw UsageError("--columns", fmt::format("'{}' is not key=column", p));
        const std::string key = lower(trim(p.substr(0, eq)));
        if (std::find(keys.begin(), keys.end(), key) == keys.end())
            throw UsageError("--columns", fmt::format("unknown key '{}': use time, counter, acc_x, acc_y, acc_z, "
                                                      "gyr_x, gyr_y, gyr_z",
                                                      key));
        std::string name(trim(p.substr(eq + 1)));
        if (const auto it = map.find(key); it != map.end())
            throw UsageError("--columns", fmt::format("{} is given twice ('{}' and '{}'): give each key once", key,
                                                      it->second, name));
        for (const auto& k : order) {
            const std::string& other = map[k];
            if (!iequals(other, name)) continue;
            if (other == name)
                throw UsageError("--columns", fmt::format("{} and {} both name column '{}': each key needs a column "
                                                          "of its own",
                                                          k, key, name));
            throw UsageError("--columns", fmt::format("{} ('{}') and {} ('{}') name the same column (column names are "
                                                      "matched ignoring case): each key needs a column of its own",
                                                      k, other, key, name));
        }
        order.push_back(key);
        map[key] = std::move(name);
    }
    for (const char* k : {"acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z"})
        if (!map.count(k)) throw UsageError("--columns", fmt::format("no mapping for {}", k));
    return map;
}

/// The generic CSV's time units (--time-unit), in seconds.
struct TimeUnit {
    const char* option;  ///< as --time-unit spells it
    const char* name;
    double seconds;
};
constexpr std::array<TimeUnit, 3> kTimeUnits{{{"s", "seconds", 1.0}, {"ms", "milliseconds", 1e-3},
                                              {"us", "microseconds", 1e-6}}};

/// What to say when the rate from a generic CSV's time column, read in `unit`, is out of bounds:
/// the --time-unit that gives a rate kneeimu reads (a time column in ms read as s is 0.1 Hz).
std::string time_unit_hint(double rate_hz, const TimeUnit& unit) {
    std::string s = fmt::format("the time column was read in {} (--time-unit {}{})", unit.name, unit.option,
                                unit.seconds == 1.0 ? ", the default" : "");
    bool any = false;
    for (const TimeUnit& u : kTimeUnits) {
        const double r = rate_hz * unit.seconds / u.seconds;
        if (u.seconds == unit.seconds || !readable_rate(r)) continue;
        s += fmt::format("; if it is in {}, give --time-unit {} (then {:g} Hz)", u.name, u.option, r);
        any = true;
    }
    if (!any) s += " and no other --time-unit (s, ms, us) gives a rate in that range: check the time column";
    return s + "; or leave time= out of --columns and give --rate HZ";
}

}  // namespace

// ---- Movella DOT --------------------------------------------------------------------------
MultiRead read_dot_csv_devices(const std::string& path, const ReadOptions& o) {
    const std::string data = read_whole_file(path, "a Movella DOT CSV");
    const auto lines = split_lines(data);
    DeviceRead dr;
    ImuRecording& rec = dr.rec;
    rec.source = path;
    dr.gyr_unit = "deg/s";
    std::size_t hl = lines.size();
    // The device id: the first tag or address line (as calibrations made before hold it), except a
    // tag that is the product's default ("Movella DOT"), which two sensors share: as an id it had
    // refused two such files as one sensor given twice.
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const auto l = trim(lines[i]);
        if (l.empty()) continue;
        if (lower(l).find("packetcounter") != std::string::npos) {
            hl = i;
            break;
        }
        // metadata before the header: "Key: value" or "Key,value"
        const auto sep = l.find_first_of(":,");
        if (sep != std::string_view::npos) {
            const std::string key = lower(trim(l.substr(0, sep)));
            std::string_view val = trim(l.substr(sep + 1));
            if (!val.empty() && val.front() == ',') val = trim(val.substr(1));
            const bool address = key.find("mac") != std::string::npos || key.find("address") != std::string::npos;
            const bool tag = key.find("tag") != std::string::npos || key.find("device") != std::string::npos;
            const std::string v = lower(std::string(val));
            const bool default_tag = !address && (v == "movella dot" || v == "xsens dot");
            if ((address || tag) && !default_tag && rec.device_id.empty()) rec.device_id = std::string(val);
        }
    }
    if (hl == lines.size())
        throw Error(path, "no header line with PacketCounter: not a Movella DOT CSV export");
    std::vector<std::string_view> h, f;
    split(lines[hl], ',', h);
    const std::string hwhere = fmt::format("{}:{}", path, hl + 1);
    const auto pc = find_col(h, "PacketCounter"), stf = find_col(h, "SampleTimeFine");
    std::array<std::ptrdiff_t, 3> acc{find_col(h, "Acc_X"), find_col(h, "Acc_Y"), find_col(h, "Acc_Z")};
    std::array<std::ptrdiff_t, 3> gyr{find_col(h, "Gyr_X"), find_col(h, "Gyr_Y"), find_col(h, "Gyr_Z")};
    for (int k = 0; k < 3; ++k) {
        if (acc[k] < 0 || gyr[k] < 0)
            throw Error(hwhere, fmt::format("no column {}: kneeimu needs Acc_X..Z and Gyr_X..Z; record the DOT in a "
                                            "payload mode that includes acceleration and angular velocity (e.g. "
                                            "Custom Mode 4/5) and export them",
                                            acc[k] < 0 ? "Acc_" + std::string(1, char('X' + k))
                                                       : "Gyr_" + std::string(1, char('X' + k))));
    }
    const double gf = kRadPerDeg;  // DOT gyroscope: deg/s
    // Values by slot: PacketCounter, SampleTimeFine, Acc_X..Z, Gyr_X..Z.
    const std::array<std::ptrdiff_t, 8> field_of{pc, stf, acc[0], acc[1], acc[2], gyr[0], gyr[1], gyr[2]};
    const PlainRowScanner plain_row(',', field_of);
    std::size_t need = 0;
    for (auto x : field_of)
        if (x >= 0) need = std::max(need, std::size_t(x) + 1);
    std::vector<double> stf_v;
    reserve_rows(rec, lines.size() - hl, true);
    if (stf >= 0) stf_v.reserve(lines.size() - hl);
    std::int64_t c = 0;
    std::optional<std::uint32_t> prev;
    for (std::size_t i = hl + 1; i < lines.size(); ++i) {
        if (trim(lines[i]).empty()) continue;
        const At where{path, i + 1};
        double v[8];
        // The common row in one pass; anything else split and read field by field, in the order
        // (and with the messages) of the checks below.
        const bool plain = plain_row.scan(lines[i], v) && (pc < 0 || is_packet_counter(v[0]));
        if (!plain) {
            split(lines[i], ',', f);
            if (f.size() < need)
                throw Error(where, fmt::format("row has {} fields, the header (line {}) needs {}", f.size(), hl + 1, need));
            if (pc >= 0) {
                v[0] = number(f[pc], where, "PacketCounter");
                if (!is_packet_counter(v[0]))
                    throw Error(where, fmt::format("column PacketCounter: '{}' is not a packet counter", trim(f[pc])));
            }
        }
        if (pc >= 0) {
            const auto raw = static_cast<std::uint32_t>(v[0]);
            if (prev) {
                const std::uint32_t d = raw - *prev;  // uint32 wrap
                if (d == 0) throw Error(where, fmt::format("PacketCounter {} repeats the previous row", raw));
                c += d;
            } else {
                c = raw;
            }
            prev = raw;
        } else {
            c = static_cast<std::int64_t>(rec.size());
        }
        if (!plain) {
            if (stf >= 0) v[1] = number(f[stf], where, "SampleTimeFine");
            for (int k = 0; k < 3; ++k) {
                v[2 + k] = number(f[acc[k]], where, h[acc[k]]);
                v[5 + k] = number(f[gyr[k]], where, h[gyr[k]]);
            }
        }
        if (stf >= 0) stf_v.push_back(v[1]);
        Eigen::Vector3d a, g;
        for (int k = 0; k < 3; ++k) {
            a[k] = v[2 + k];
            g[k] = v[5 + k] * gf;
        }
        rec.counter.push_back(c);
        rec.acc_m_s2.push_back(a);
        rec.gyr_rad_s.push_back(g);
        rec.line.push_back(i + 1);
    }
    if (rec.counter.empty()) throw Error(path, fmt::format("no data rows after the header (line {})", hl + 1));
    double file_rate = 0.0;
    if (!stf_v.empty()) {
        std::vector<double> per;
        for (std::size_t i = 1; i < stf_v.size(); ++i)
            if (std::isfinite(stf_v[i]) && std::isfinite(stf_v[i - 1]) && rec.counter[i] > rec.counter[i - 1]) {
                const auto dt = static_cast<std::uint32_t>(static_cast<std::uint32_t>(stf_v[i]) -
                                                           static_cast<std::uint32_t>(stf_v[i - 1]));
                per.push_back(double(dt) / double(rec.counter[i] - rec.counter[i - 1]));
            }
        if (!per.empty()) {
            auto mid = per.begin() + static_cast<std::ptrdiff_t>(per.size() / 2);
            std::nth_element(per.begin(), mid, per.end());
            if (*mid > 0) file_rate = 1e6 / *mid;  // DOT SampleTimeFine: microseconds
        }
    }
    // A Movella DOT records at 120 Hz at most. An MT Manager export saved as .csv without its `//`
    // lines has the same header, but SampleTimeFine in 10 kHz ticks and rad/s: read as a DOT it was
    // a 100 Hz walk at 10000 Hz, its gyroscope 57 times too small, with only a note.
    constexpr double kMaxDotRate_hz = 1000.0;
    if (file_rate > kMaxDotRate_hz)
        throw Error(path, fmt::format("SampleTimeFine advances {:g} per packet: {:g} Hz in microseconds, as a Movella "
                                      "DOT writes it (at most 120 Hz), or {:g} Hz in 10 kHz ticks, as MT Manager "
                                      "writes it. An MT Manager export saved without its '//' header lines reads as "
                                      "a DOT file: restore those lines, or read it as a generic CSV with --columns "
                                      "(MT Manager: rad/s, m/s^2)",
                                      1e6 / file_rate, file_rate, file_rate / 100.0));
    rec.rate_hz = resolve_rate(path, file_rate, "its SampleTimeFine column (microseconds)", o.rate_hz);
    dr.rate_origin = file_rate > 0 ? "SampleTimeFine (us)" : "--rate";
    dr.channels = {"Acc_X,Acc_Y,Acc_Z [m/s^2]", "Gyr_X,Gyr_Y,Gyr_Z [deg/s]"};
    MultiRead out;
    out.devices.push_back(std::move(dr));
    return out;
}

// ---- APDM CSV -----------------------------------------------------------------------------
MultiRead read_apdm_csv_devices(const std::string& path, const ReadOptions& o) {
    const std::string data = read_whole_file(path, "an APDM CSV export");
    const auto lines = split_lines(data);
    std::vector<std::string_view> f;
    MultiRead out;
    struct Sensor {
        std::string id, label;
        std::array<std::ptrdiff_t, 3> acc{-1, -1, -1}, gyr{-1, -1, -1};
        double af = 1.0, gf = 1.0;
        std::string au = "m/s^2", gu = "rad/s";
    };
    std::vector<Sensor> sensors;
    std::size_t first_data = 0;
    double time_scale = 1.0;  // to seconds
    double stated_rate = 0.0;
    std::size_t stated_rate_line = 0;  // 1-based line of the 'Sample Rate:' line
    if (lines.empty()) throw Error(path, "empty file");
    if (istarts_with(trim(lines[0]), "Format=")) {
        // Format=7: line 1 ids/labels, line 2 groups, line 3 axes, then data; time in microseconds.
        if (lines.size() < 4) throw Error(path, "APDM Format=7 CSV with fewer than 4 lines");
        std::vector<std::string_view> ids, groups;
        split(lines[0], ',', ids);
        split(lines[1], ',', groups);
        if (groups.empty() || !iequals(trim(groups[0]), "Time"))
            throw Error(path + ":2", "APDM Format=7 CSV: expected the group header to start with 'Time'");
        std::size_t acc_seen = 0;
        for (std::size_t i = 1; i < groups.size(); ++i) {
            if (iequals(trim(groups[i]), "Accelerometer")) {
                Sensor s;
                s.id = i < ids.size() ? std::string(trim(ids[i])) : fmt::format("sensor{}", acc_seen + 1);
                s.label = i + 3 < ids.size() ? std::string(trim(ids[i + 3])) : "";
                s.acc = {std::ptrdiff_t(i), std::ptrdiff_t(i + 1), std::ptrdiff_t(i + 2)};
                sensors.push_back(s);
                ++acc_seen;
            } else if (iequals(trim(groups[i]), "Gyroscope") && !sensors.empty()) {
                sensors.back().gyr = {std::ptrdiff_t(i), std::ptrdiff_t(i + 1), std::ptrdiff_t(i + 2)};
            }
        }
        first_data = 3;
        time_scale = 1e-6;
    } else {
        // Older layout: "Test Name:", "Sample Rate:,128,Hz", a column line "Time,Seg/Acceleration/X,...",
        // a units row.
        std::size_t hl = lines.size();
        for (std::size_t i = 0; i < lines.size() && i < 50; ++i) {
            split(lines[i], ',', f);
            if (!f.empty() && istarts_with(trim(f[0]), "Sample Rate") && f.size() > 1) {
                if (auto r = parse_double(trim(f[1]), false)) stated_rate = *r, stated_rate_line = i + 1;
            }
            if (!f.empty() && iequals(trim(f[0]), "Time") && lines[i].find("/Acceleration/") != std::string::npos) {
                hl = i;
                break;
            }
        }
        if (hl == lines.size())
            throw Error(path, "no column line 'Time,<sensor>/Acceleration/X,...': not an APDM CSV export");
        std::vector<std::string_view> h, units;
        split(lines[hl], ',', h);
        if (hl + 1 < lines.size()) split(lines[hl + 1], ',', units);
        const bool has_units = !units.empty() && iequals(trim(units[0]), "s");
        std::map<std::string, std::size_t> by_name;
        for (std::size_t i = 1; i < h.size(); ++i) {
            const std::string name(trim(h[i]));
            const auto s1 = name.find('/');
            if (s1 == std::string::npos) continue;
            const std::string seg = name.substr(0, s1), rest = name.substr(s1 + 1);
            int axis = -1;
            if (rest.size() > 2 && rest[rest.size() - 2] == '/') axis = rest.back() - 'X';
            if (axis < 0 || axis > 2) continue;
            const std::string q = rest.substr(0, rest.size() - 2);
            const bool is_acc = iequals(q, "Acceleration"), is_gyr = iequals(q, "Angular Velocity");
            if (!is_acc && !is_gyr) continue;
            if (!by_name.count(seg)) {
                by_name[seg] = sensors.size();
                Sensor s;
                s.id = seg;
                s.label = seg;
                sensors.push_back(s);
            }
            Sensor& s = sensors[by_name[seg]];
            const std::string u = has_units && i < units.size() ? std::string(trim(units[i])) : "";
            const std::string where = fmt::format("{}:{}", path, hl + 2);
            (is_acc ? s.acc : s.gyr)[axis] = std::ptrdiff_t(i);
            if (is_acc && !u.empty()) {
                s.af = acc_factor(u, where);
                s.au = u;
            }
            if (is_gyr && !u.empty()) {
                s.gf = gyr_factor(u, where);
                s.gu = u;
            }
        }
        first_data = hl + (has_units ? 2 : 1);
    }
    if (sensors.empty()) throw Error(path, "APDM CSV without accelerometer columns");
    for (const auto& s : sensors)
        for (int k = 0; k < 3; ++k)
            if (s.acc[k] < 0 || s.gyr[k] < 0)
                throw Error(path, fmt::format("sensor {}: no {} {} column: kneeimu needs accelerometer and gyroscope",
                                              s.id, s.acc[k] < 0 ? "accelerometer" : "gyroscope", char('X' + k)));
    // Data. Values by slot: the time, then per sensor Acc X..Z, Gyr X..Z.
    std::vector<std::ptrdiff_t> field_of{0};
    for (const Sensor& S : sensors) {
        field_of.insert(field_of.end(), S.acc.begin(), S.acc.end());
        field_of.insert(field_of.end(), S.gyr.begin(), S.gyr.end());
    }
    const PlainRowScanner plain_row(',', field_of);
    std::vector<double> v(field_of.size());
    std::vector<double> t;
    const std::size_t rows = lines.size() > first_data ? lines.size() - first_data : 0;
    t.reserve(rows);
    std::vector<ImuRecording> recs(sensors.size());
    for (auto& r : recs) reserve_rows(r, rows, false);
    for (std::size_t i = first_data; i < lines.size(); ++i) {
        if (trim(lines[i]).empty()) continue;
        const At where{path, i + 1};
        // The common row in one pass; anything else split and read field by field.
        const bool plain = plain_row.scan(lines[i], v.data());
        if (!plain) {
            split(lines[i], ',', f);
            v[0] = number(f[0], where, "Time");
        }
        if (std::isnan(v[0])) throw Error(where, "blank or NaN time");
        t.push_back(v[0]);
        for (std::size_t s = 0; s < sensors.size(); ++s) {
            const Sensor& S = sensors[s];
            double* const sv = &v[1 + 6 * s];
            Eigen::Vector3d a, g;
            for (int k = 0; k < 3; ++k) {
                if (!plain) {
                    if (std::size_t(std::max(S.acc[k], S.gyr[k])) >= f.size())
                        throw Error(where, fmt::format("row has {} fields: sensor {} columns are missing", f.size(), S.id));
                    sv[k] = number(f[S.acc[k]], where, "acc");
                    sv[3 + k] = number(f[S.gyr[k]], where, "gyro");
                }
                a[k] = sv[k] * S.af;
                g[k] = sv[3 + k] * S.gf;
            }
            recs[s].acc_m_s2.push_back(a);
            recs[s].gyr_rad_s.push_back(g);
            recs[s].line.push_back(i + 1);
        }
    }
    if (t.empty()) throw Error(path, "no data rows");
    const double t_first = t.front();
    for (auto& x : t) x = (x - t_first) * time_scale;  // offset first: epoch microseconds
    // The mean period of the steps near the lower median, not 1 / the median step: times rounded to
    // whole microseconds (128 Hz: 7812 and 7813 us) or milliseconds (60 Hz: 16 and 17 ms) made that
    // drift by a sample every minute or second, a lost packet or an error (time_column_rate).
    const auto measured_rate = time_column_rate(t);
    double file_rate = stated_rate > 0 ? stated_rate : measured_rate.value_or(0.0);
    const char* origin = stated_rate > 0 ? "its 'Sample Rate:' line" : "its Time column";
    const double rate = resolve_rate(path, file_rate, origin, o.rate_hz);
    // A stated rate the times contradict would turn every step into lost packets (or collide counters).
    if (stated_rate > 0 && measured_rate)
        check_stated_rate(fmt::format("{}:{}", path, stated_rate_line), stated_rate, "the 'Sample Rate:' line",
                          *measured_rate, "the Time column");
    for (std::size_t s = 0; s < sensors.size(); ++s) {
        DeviceRead dr;
        dr.rec = std::move(recs[s]);
        dr.rec.source = path;
        dr.rec.device_id = sensors[s].id;
        dr.rec.rate_hz = rate;
        counters_from_time(dr.rec, t);
        dr.rec.clock_start_s = t_first * time_scale;  // t was offset to its first time: the file's clock
        dr.label = sensors[s].label;
        dr.acc_unit = sensors[s].au;
        dr.gyr_unit = sensors[s].gu;
        dr.rate_origin = file_rate > 0 ? origin : "--rate";
        dr.channels = {fmt::format("Accelerometer X,Y,Z [{}]", sensors[s].au),
                       fmt::format("Gyroscope X,Y,Z [{}]", sensors[s].gu)};
        out.devices.push_back(std::move(dr));
    }
    return out;
}

// ---- Generic CSV --------------------------------------------------------------------------
MultiRead read_generic_csv_devices(const std::string& path, const ReadOptions& o) {
    if (o.columns.empty())
        throw Error(path, "generic CSV (no known header): give the column mapping, e.g. --columns "
                          "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz, and --gyr-unit");
    std::map<std::string, std::string> map = parse_column_mapping(o.columns);
    const double gf = gyr_factor(o.gyr_unit, "--gyr-unit");
    const double af = acc_factor(o.acc_unit, "--acc-unit");
    const TimeUnit* time_unit = &kTimeUnits[0];
    {
        const std::string tu = lower(trim(o.time_unit));
        const auto it = std::find_if(kTimeUnits.begin(), kTimeUnits.end(), [&](const TimeUnit& u) { return tu == u.option; });
        if (it != kTimeUnits.end()) time_unit = &*it;
        else if (!tu.empty()) throw UsageError("--time-unit", fmt::format("unknown unit '{}': s, ms or us", tu));
    }
    const double ts = time_unit->seconds;
    const std::string data = read_whole_file(path, "a CSV file");
    const auto lines = split_lines(data);
    std::size_t hl = 0;
    while (hl < lines.size() && (trim(lines[hl]).empty() || lines[hl].substr(0, 1) == "#")) ++hl;
    if (hl == lines.size()) throw Error(path, "no header line");
    const char delim = detect_delimiter(lines[hl]);
    std::vector<std::string_view> h, f;
    split(lines[hl], delim, h);
    std::map<std::string, std::ptrdiff_t> col;
    for (const auto& [k, name] : map) {
        const auto c = find_col(h, name);
        if (c < 0) {
            std::string have;
            for (auto x : h) have += (have.empty() ? "" : ", ") + std::string(trim(x));
            throw Error(fmt::format("{}:{}", path, hl + 1),
                        fmt::format("no column '{}' (for {}); the header has: {}", name, k, have));
        }
        col[k] = c;
    }
    DeviceRead dr;
    ImuRecording& rec = dr.rec;
    rec.source = path;
    std::vector<double> t;
    // Columns resolved once (the map lookups are not per row).
    std::size_t need = 0;
    for (const auto& [k, c] : col) need = std::max(need, std::size_t(c) + 1);
    const auto c_of = [&](const char* k) { return col.count(k) ? col[k] : std::ptrdiff_t{-1}; };
    const std::ptrdiff_t c_time = c_of("time"), c_counter = c_of("counter");
    const std::array<std::ptrdiff_t, 6> c_imu{c_of("acc_x"), c_of("acc_y"), c_of("acc_z"),
                                              c_of("gyr_x"), c_of("gyr_y"), c_of("gyr_z")};
    const std::array<std::string, 6> n_imu{map["acc_x"], map["acc_y"], map["acc_z"],
                                           map["gyr_x"], map["gyr_y"], map["gyr_z"]};
    const std::string n_time = map.count("time") ? map["time"] : "", n_counter = map.count("counter") ? map["counter"] : "";
    // Values by slot: time, counter, acc x..z, gyr x..z.
    const std::array<std::ptrdiff_t, 8> field_of{c_time, c_counter, c_imu[0], c_imu[1], c_imu[2],
                                                 c_imu[3], c_imu[4], c_imu[5]};
    const PlainRowScanner plain_row(delim, field_of);
    reserve_rows(rec, lines.size() - hl, c_counter >= 0);
    if (c_time >= 0) t.reserve(lines.size() - hl);
    const auto add_counter = [&](double c, const At& where) {
        if (!rec.counter.empty() && c <= double(rec.counter.back())) throw Error(where, "counter does not increase");
        rec.counter.push_back(static_cast<std::int64_t>(c));
    };
    for (std::size_t i = hl + 1; i < lines.size(); ++i) {
        if (trim(lines[i]).empty() || lines[i].substr(0, 1) == "#") continue;
        const At where{path, i + 1};
        double x[8];
        // The common row in one pass; anything else split and read field by field below.
        if (plain_row.scan(lines[i], x) && (c_counter < 0 || x[1] == std::floor(x[1]))) {
            if (c_time >= 0) t.push_back(x[0] * ts);
            if (c_counter >= 0) add_counter(x[1], where);
            rec.acc_m_s2.emplace_back(x[2] * af, x[3] * af, x[4] * af);
            rec.gyr_rad_s.emplace_back(x[5] * gf, x[6] * gf, x[7] * gf);
            rec.line.push_back(i + 1);
            continue;
        }
        split(lines[i], delim, f);
        if (f.size() < need)
            for (const auto& [k, c] : col)
                if (std::size_t(c) >= f.size())
                    throw Error(where, fmt::format("row has {} fields: column '{}' ({}) is missing", f.size(), map[k], k));
        auto v = [&](std::ptrdiff_t c, const std::string& name) { return number(f[c], where, name, delim != ','); };
        if (c_time >= 0) t.push_back(v(c_time, n_time) * ts);
        if (c_counter >= 0) {
            const double c = v(c_counter, n_counter);
            if (!std::isfinite(c) || c != std::floor(c))
                throw Error(where, fmt::format("counter '{}' is not an integer", trim(f[c_counter])));
            add_counter(c, where);
        }
        rec.acc_m_s2.emplace_back(v(c_imu[0], n_imu[0]) * af, v(c_imu[1], n_imu[1]) * af, v(c_imu[2], n_imu[2]) * af);
        rec.gyr_rad_s.emplace_back(v(c_imu[3], n_imu[3]) * gf, v(c_imu[4], n_imu[4]) * gf, v(c_imu[5], n_imu[5]) * gf);
        rec.line.push_back(i + 1);
    }
    if (rec.acc_m_s2.empty()) throw Error(path, "no data rows");
    double file_rate = 0.0;
    if (!t.empty())
        file_rate = time_column_rate(t).value_or(0.0);  // as the APDM reader's: rounded times
    rec.rate_hz = resolve_rate(path, file_rate, "its time column", o.rate_hz,
                               file_rate > 0 && !readable_rate(file_rate)
                                   ? time_unit_hint(file_rate, *time_unit)
                                   : std::string());
    if (!col.count("counter")) {
        if (!t.empty()) {
            counters_from_time(rec, t);
        } else {
            for (std::size_t i = 0; i < rec.acc_m_s2.size(); ++i) rec.counter.push_back(std::int64_t(i));
            rec.counter_origin = CounterOrigin::row_number;
        }
    }
    dr.acc_unit = o.acc_unit.empty() ? "m/s^2" : o.acc_unit;
    dr.gyr_unit = o.gyr_unit.empty() ? "rad/s" : o.gyr_unit;
    dr.rate_origin = file_rate > 0 ? "time column" : "--rate";
    dr.channels = {fmt::format("{},{},{} [{}]", map["acc_x"], map["acc_y"], map["acc_z"], dr.acc_unit),
                   fmt::format("{},{},{} [{}]", map["gyr_x"], map["gyr_y"], map["gyr_z"], dr.gyr_unit)};
    MultiRead out;
    out.devices.push_back(std::move(dr));
    return out;
}

}  // namespace kneeimu::detail
