// Reading stage: Xsens .mtb binary logs (a plain stream of Xbus messages).
//
// Message: 0xFA BID MID LEN [EXTLEN_HI EXTLEN_LO if LEN == 0xFF] DATA CS; the byte sum from BID to
// CS is 0 mod 256; multi-byte values big-endian.
// - MID 0x0D Configuration (MT low-level protocol, legacy layout, 98 + 20 N bytes): master device
//   id (4), sampling period (2, in 1/115200 s), output skip factor (2), SyncIn mode (2), SyncIn
//   skip factor (2), SyncIn offset (4), date (8 chars), time (8 chars), reserved host (32),
//   reserved client (32), number of devices (2), then per device: device id (4), data length (2),
//   output mode (2), output settings (4), reserved (8). trial031's Configuration (master 012005D6,
//   5 MTw, period 1152 = 100 Hz) matches this layout byte for byte.
// - MID 0x36 MTData2: packets of data id (2), size (1), payload. BID 0xFF = master (single MTi),
//   BID k >= 1 = k-th device of the Configuration (Awinda).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "read/readers.hpp"
#include "read/text_util.hpp"

namespace kneeimu::detail {
namespace {

constexpr double kConfigClockHz = 115200.0;
constexpr double kStfTicksPerSecond = 10000.0;

struct Message {
    std::size_t offset;
    std::uint8_t bid, mid;
    std::string_view data;
};

std::uint32_t be32(const unsigned char* p) {
    return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}
std::uint16_t be16(const unsigned char* p) { return static_cast<std::uint16_t>((p[0] << 8) | p[1]); }

std::vector<Message> parse_messages(const std::string& path, const std::string& bytes) {
    std::vector<Message> out;
    const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
    const std::size_t n = bytes.size();
    std::size_t i = 0;
    while (i < n) {
        if (b[i] != 0xFA)
            throw Error(path, fmt::format("byte offset {}: expected an Xbus preamble 0xFA, found 0x{:02X}: not an "
                                          "Xsens .mtb log or corrupted",
                                          i, b[i]));
        if (i + 4 > n)
            throw Error(path, fmt::format("byte offset {}: truncated Xbus message (header cut off at end of file)", i));
        std::size_t len = b[i + 3], head = 4;
        if (len == 0xFF) {
            if (i + 6 > n)
                throw Error(path, fmt::format("byte offset {}: truncated Xbus message (extended length cut off)", i));
            len = be16(b + i + 4);
            head = 6;
        }
        const std::size_t end = i + head + len;  // index of the checksum byte
        if (end >= n)
            throw Error(path, fmt::format("byte offset {}: truncated Xbus message (MID 0x{:02X} says {} data bytes, "
                                          "the file ends {} bytes later)",
                                          i, b[i + 2], len, n - i));
        unsigned sum = 0;
        for (std::size_t k = i + 1; k <= end; ++k) sum += b[k];
        if ((sum & 0xFF) != 0)
            throw Error(path, fmt::format("byte offset {}: wrong checksum in Xbus message MID 0x{:02X} (byte sum "
                                          "0x{:02X}, must be 0 mod 256): corrupted file",
                                          i, b[i + 2], sum & 0xFF));
        out.push_back({i, b[i + 1], b[i + 2], std::string_view(bytes).substr(i + head, len)});
        i = end + 1;
    }
    return out;
}

struct Config {
    bool present = false;
    std::string master;
    std::uint16_t period = 0;
    std::uint16_t skip = 0;
    std::vector<std::string> devices;
};

std::string hex_id(std::uint32_t v) { return fmt::format("{:08X}", v); }

Config parse_config(const std::string& path, const std::vector<Message>& msgs) {
    Config c;
    for (const auto& m : msgs) {
        if (m.mid != 0x0D) continue;
        const auto* p = reinterpret_cast<const unsigned char*>(m.data.data());
        if (m.data.size() < 98)
            throw Error(path, fmt::format("byte offset {}: Configuration message has {} bytes, expected at least 98",
                                          m.offset, m.data.size()));
        c.present = true;
        c.master = hex_id(be32(p));
        c.period = be16(p + 4);
        c.skip = be16(p + 6);
        const std::size_t nd = be16(p + 96);
        if (m.data.size() < 98 + 20 * nd)
            throw Error(path, fmt::format("byte offset {}: Configuration message lists {} devices but has only {} "
                                          "bytes (expected {})",
                                          m.offset, nd, m.data.size(), 98 + 20 * nd));
        for (std::size_t k = 0; k < nd; ++k) c.devices.push_back(hex_id(be32(p + 98 + 20 * k)));
        break;
    }
    return c;
}

/// One value of a 0x4020/0x8020 packet; precision from the low 2 bits of the data id.
double read_value(const unsigned char*& p, int precision) {
    switch (precision) {
        case 0: {
            const std::uint32_t u = be32(p);
            p += 4;
            float f;
            std::memcpy(&f, &u, 4);
            return f;
        }
        case 1: {  // fp12.20: signed 32-bit, 20 fractional bits
            const auto v = static_cast<std::int32_t>(be32(p));
            p += 4;
            return static_cast<double>(v) / 1048576.0;
        }
        case 2: {  // fp16.32: 32-bit fraction, then signed 16-bit integer part
            const std::uint32_t frac = be32(p);
            const auto ip = static_cast<std::int16_t>(be16(p + 4));
            p += 6;
            const std::int64_t v = (static_cast<std::int64_t>(ip) * 4294967296LL) + frac;
            return static_cast<double>(v) / 4294967296.0;
        }
        default: {
            std::uint64_t u = (std::uint64_t(be32(p)) << 32) | be32(p + 4);
            p += 8;
            double d;
            std::memcpy(&d, &u, 8);
            return d;
        }
    }
}
int value_size(int precision) { return precision == 0 ? 4 : precision == 1 ? 4 : precision == 2 ? 6 : 8; }

struct DevData {
    std::string id;
    // per MTData2 message
    std::vector<std::optional<std::uint16_t>> counter;
    std::vector<std::optional<std::uint32_t>> stf;
    std::vector<Eigen::Vector3d> acc, gyr;
    std::size_t n_acc = 0, n_gyr = 0;
    int acc_prec = -1, gyr_prec = -1;
    // Awinda snapshots
    std::size_t snapshots = 0, retransmitted = 0;
    std::set<std::uint32_t> frames;
};

struct Parsed {
    Config cfg;
    std::map<std::string, DevData> dev;
    std::vector<std::string> order;
    std::size_t mtdata2 = 0;
};

Parsed parse(const std::string& path) {
    const std::string bytes = read_whole_file(path, "an Xsens .mtb log");
    if (bytes.empty()) throw Error(path, "empty file");
    const auto msgs = parse_messages(path, bytes);
    Parsed P;
    P.cfg = parse_config(path, msgs);
    auto device = [&](const std::string& id) -> DevData& {
        auto [it, inserted] = P.dev.try_emplace(id);
        if (inserted) {
            it->second.id = id;
            P.order.push_back(id);
        }
        return it->second;
    };
    for (const auto& m : msgs) {
        if (m.mid != 0x36) continue;
        ++P.mtdata2;
        const auto* p = reinterpret_cast<const unsigned char*>(m.data.data());
        const std::size_t n = m.data.size();
        std::string bid_id;
        if (m.bid == 0xFF)
            bid_id = P.cfg.present ? P.cfg.master : "master";
        else if (m.bid >= 1 && m.bid <= P.cfg.devices.size())
            bid_id = P.cfg.devices[m.bid - 1u];
        else
            bid_id = fmt::format("BID{:02X}", m.bid);
        std::optional<std::uint16_t> counter;
        std::optional<std::uint32_t> stf;
        std::optional<Eigen::Vector3d> acc, gyr;
        int acc_prec = -1, gyr_prec = -1;
        std::size_t k = 0;
        while (k < n) {
            if (k + 3 > n)
                throw Error(path, fmt::format("byte offset {}: MTData2 packet header cut off", m.offset));
            const std::uint16_t id = be16(p + k);
            const std::size_t size = p[k + 2];
            const unsigned char* q = p + k + 3;
            if (k + 3 + size > n)
                throw Error(path, fmt::format("byte offset {}: MTData2 packet 0x{:04X} says {} bytes, only {} left",
                                              m.offset, id, size, n - k - 3));
            const std::uint16_t group = id & 0xFFF0;
            const int prec = id & 0x3;
            auto vec3 = [&](const char* name) {
                if (static_cast<int>(size) != 3 * value_size(prec))
                    throw Error(path, fmt::format("byte offset {}: {} packet 0x{:04X} has {} bytes, expected {} for "
                                                  "its precision",
                                                  m.offset, name, id, size, 3 * value_size(prec)));
                const unsigned char* r = q;
                Eigen::Vector3d v;
                for (int c = 0; c < 3; ++c) v[c] = read_value(r, prec);
                for (int c = 0; c < 3; ++c)
                    if (!std::isfinite(v[c])) v[c] = kNaN;
                return v;
            };
            if (id == 0x1020 && size == 2) {
                counter = be16(q);
            } else if (id == 0x1060 && size == 4) {
                stf = be32(q);
            } else if (group == 0x4020) {
                acc = vec3("Acceleration");
                acc_prec = prec;
            } else if (group == 0x8020) {
                gyr = vec3("RateOfTurn");
                gyr_prec = prec;
            } else if ((id == 0xC810 || id == 0xC811) && size >= 8) {
                DevData& d = device(hex_id(be32(q)));
                ++d.snapshots;
                if (id == 0xC811) ++d.retransmitted;
                d.frames.insert(be32(q + 4));
            }
            k += 3 + size;
        }
        if (!counter && !stf && !acc && !gyr) continue;  // snapshot/RSSI only
        DevData& d = device(bid_id);
        d.counter.push_back(counter);
        d.stf.push_back(stf);
        d.acc.push_back(acc ? *acc : Eigen::Vector3d::Constant(kNaN));
        d.gyr.push_back(gyr ? *gyr : Eigen::Vector3d::Constant(kNaN));
        d.n_acc += acc ? 1 : 0;
        d.n_gyr += gyr ? 1 : 0;
        if (acc) d.acc_prec = acc_prec;
        if (gyr) d.gyr_prec = gyr_prec;
    }
    if (P.mtdata2 == 0 && !P.cfg.present)
        throw Error(path, "valid Xbus messages but no Configuration (0x0D) and no MTData2 (0x36): nothing to read");
    return P;
}

const char* prec_name(int p) {
    return p == 0 ? "float32" : p == 1 ? "fp12.20" : p == 2 ? "fp16.32" : "float64";
}

double config_rate(const Config& c) {
    if (!c.present || c.period == 0) return 0.0;
    return kConfigClockHz / c.period / (c.skip + 1.0);
}

DeviceRead to_device(const std::string& path, const Parsed& P, const DevData& d, const ReadOptions& o) {
    if (d.counter.empty())
        throw Error(path, fmt::format("device {}: no MTData2 samples", d.id));
    if (d.n_acc == 0 || d.n_gyr == 0)
        throw Error(path, fmt::format("device {}: {} MTData2 messages but no {} packets: kneeimu needs "
                                      "Acceleration (0x4020) and RateOfTurn (0x8020); enable both in the device's "
                                      "output configuration",
                                      d.id, d.counter.size(),
                                      d.n_acc == 0 && d.n_gyr == 0 ? "Acceleration (0x4020) or RateOfTurn (0x8020)"
                                      : d.n_acc == 0               ? "Acceleration (0x4020)"
                                                                   : "RateOfTurn (0x8020)"));
    DeviceRead out;
    ImuRecording& rec = out.rec;
    rec.source = path;
    rec.device_id = d.id;
    const bool have_counter = std::any_of(d.counter.begin(), d.counter.end(), [](auto& c) { return c.has_value(); });
    if (!have_counter) rec.counter_origin = CounterOrigin::row_number;
    std::int64_t c = 0;
    std::optional<std::uint16_t> prev;
    for (std::size_t i = 0; i < d.counter.size(); ++i) {
        if (have_counter) {
            if (!d.counter[i])
                throw Error(path, fmt::format("device {}: MTData2 message {} has no PacketCounter (0x1020) while "
                                              "others have",
                                              d.id, i + 1));
            if (prev) {
                const int delta = (int(*d.counter[i]) - int(*prev) + 65536) % 65536;
                if (delta == 0)
                    throw Error(path, fmt::format("device {}: PacketCounter {} repeats (message {})", d.id,
                                                  *d.counter[i], i + 1));
                c += delta;
            } else {
                c = *d.counter[i];
            }
            prev = d.counter[i];
        } else {
            c = static_cast<std::int64_t>(i);
        }
        rec.counter.push_back(c);
        rec.acc_m_s2.push_back(d.acc[i]);
        rec.gyr_rad_s.push_back(d.gyr[i]);
        rec.line.push_back(i + 1);  // message number of this device
    }
    // Rate: Configuration, else SampleTimeFine (10 kHz ticks), else --rate.
    double file_rate = config_rate(P.cfg);
    const char* origin = "the Configuration message (115200 / sampling period / (skip + 1))";
    if (file_rate <= 0.0) {
        std::vector<double> per;
        for (std::size_t i = 1; i < d.stf.size(); ++i)
            if (d.stf[i] && d.stf[i - 1] && rec.counter[i] > rec.counter[i - 1])
                per.push_back(double(std::uint32_t(*d.stf[i] - *d.stf[i - 1])) /
                              double(rec.counter[i] - rec.counter[i - 1]));
        if (!per.empty()) {
            auto mid = per.begin() + static_cast<std::ptrdiff_t>(per.size() / 2);
            std::nth_element(per.begin(), mid, per.end());
            if (*mid > 0) file_rate = kStfTicksPerSecond / *mid;
            origin = "SampleTimeFine (median ticks per packet)";
        }
    }
    rec.rate_hz = resolve_rate(path, file_rate, origin, o.rate_hz);
    out.rate_origin = file_rate > 0 ? origin : "--rate";
    out.channels = {fmt::format("Acc_X,Acc_Y,Acc_Z [m/s^2] ({})", prec_name(d.acc_prec)),
                    fmt::format("Gyr_X,Gyr_Y,Gyr_Z [rad/s] ({})", prec_name(d.gyr_prec))};
    return out;
}

std::string awinda_message(const std::string& path) {
    (void)path;
    return "this Awinda .mtb holds only AwindaSnapshot (0xC810/0xC811) packets: raw integrated dq/dv in sensor "
           "units that only Xsens' closed software turns into acceleration and rate of turn. Open it in MT "
           "Manager and export text (File > Export, with Acceleration, Rate of Turn and PacketCounter), then "
           "give kneeimu the PREFIX-000_<DeviceID>.txt files (see 'kneeimu info' for what the .mtb holds)";
}

}  // namespace

MultiRead read_mtb_devices(const std::string& path, const ReadOptions& o) {
    const Parsed P = parse(path);
    MultiRead out;
    bool any_samples = false, any_snap = false;
    for (const auto& id : P.order) {
        const DevData& d = P.dev.at(id);
        any_samples |= !d.counter.empty();
        any_snap |= d.snapshots > 0;
    }
    if (!any_samples) {
        if (any_snap) throw Error(path, awinda_message(path));
        throw Error(path, "no MTData2 samples with Acceleration (0x4020) / RateOfTurn (0x8020)");
    }
    for (const auto& id : P.order) {
        const DevData& d = P.dev.at(id);
        if (d.counter.empty()) continue;
        out.devices.push_back(to_device(path, P, d, o));
    }
    return out;
}

FileSummary probe_mtb(const std::string& path, const ReadOptions& o) {
    const Parsed P = parse(path);
    FileSummary s;
    s.path = path;
    s.format = ImuFormat::xsens_mtb;
    if (P.cfg.present)
        s.notes.push_back(fmt::format("Configuration: master {}, {} device(s), sampling period {} (1/115200 s), "
                                      "skip {} -> {:g} Hz",
                                      P.cfg.master, P.cfg.devices.size(), P.cfg.period, P.cfg.skip,
                                      config_rate(P.cfg)));
    s.notes.push_back(fmt::format("{} MTData2 messages", P.mtdata2));
    std::vector<std::string> order = P.order;
    for (const auto& id : P.cfg.devices)
        if (!P.dev.count(id)) order.push_back(id);
    for (const auto& id : order) {
        DeviceSummary ds;
        ds.device_id = id;
        auto it = P.dev.find(id);
        if (it == P.dev.end()) {
            ds.readable = false;
            ds.rate_hz = config_rate(P.cfg);
            ds.note = "listed in the Configuration, no data";
            s.devices.push_back(ds);
            continue;
        }
        const DevData& d = it->second;
        if (!d.counter.empty()) {
            try {
                const DeviceRead dr = to_device(path, P, d, o);
                const auto& r = dr.rec;
                ds.rate_hz = r.rate_hz;
                ds.rate_origin = dr.rate_origin;
                ds.channels = dr.channels;
                count_samples(r, ds);
            } catch (const Error& e) {
                ds.readable = false;
                ds.note = e.reason();
            }
        } else {
            // Awinda snapshots: frame numbers are the packet counters (MT Manager's export has one
            // sample per frame after the first: a sample is the difference of two snapshots).
            ds.readable = false;
            ds.rate_hz = config_rate(P.cfg);
            ds.rate_origin = "the Configuration message";
            ds.channels = {"AwindaSnapshot 0xC810/0xC811 (integrated dq/dv, sensor units; not SI)", "RSSI 0xE040"};
            ds.samples = d.frames.size();
            ds.first_counter = *d.frames.begin();
            ds.last_counter = *d.frames.rbegin();
            ds.lost_packets = static_cast<std::size_t>(ds.last_counter - ds.first_counter + 1) - d.frames.size();
            ds.duration_s = ds.rate_hz > 0 ? double(ds.last_counter - ds.first_counter) / ds.rate_hz : 0.0;
            ds.note = fmt::format("{} snapshots ({} retransmitted 0xC811) over {} frames; export text from MT Manager "
                                  "to read acceleration and rate of turn",
                                  d.snapshots, d.retransmitted, d.frames.size());
        }
        s.devices.push_back(ds);
    }
    return s;
}

}  // namespace kneeimu::detail
