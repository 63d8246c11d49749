// Align stage, streaming: two row sources paired by packet counter and fed to the GapBridge as
// they are read; the repaired samples handed out in chunks (align() is one chunk of this).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "align/align_internal.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu {
namespace {

std::string at_line(const std::string& source, std::size_t line) {
    return line > 0 ? source + ":" + std::to_string(line) : source;
}

}  // namespace

void append_segment(AlignedSegment& to, const AlignedSegment& more) {
    auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(to.thigh_acc_m_s2, more.thigh_acc_m_s2);
    cat(to.thigh_gyr_rad_s, more.thigh_gyr_rad_s);
    cat(to.shank_acc_m_s2, more.shank_acc_m_s2);
    cat(to.shank_gyr_rad_s, more.shank_gyr_rad_s);
    cat(to.flags, more.flags);
}

struct AlignStream::Impl final : BridgeSink {
    ImuRowSource* src[2];
    AlignOptions options;
    std::size_t chunk;
    double rate_hz = 0.0;
    GapBridge bridge;
    SensorSource sensor[2];
    const char* role[2] = {"thigh", "shank"};

    bool started = false, done = false;
    std::int64_t shift = 0;  // shank counter + shift = thigh counter
    bool by_clock = false;   // shift from the two files' time columns (ImuRowSource::clock_start_s)
    std::int64_t lo = 0;     // first common counter (thigh scale): slot 0, time 0
    const ImuRow* row[2] = {nullptr, nullptr};  // the next row of each sensor, not yet fed
    // Each source's rows at hand (next_rows): row[k] is the one before at[k]; valid until the next
    // next_rows() of that source, which is called only once they are all read.
    const ImuRow* at[2] = {nullptr, nullptr};
    const ImuRow* end[2] = {nullptr, nullptr};
    ImuRow scratch[2];  // a source without blocks reads its row here
    bool have[2] = {false, false};
    std::int64_t first_counter[2] = {0, 0}, last_counter[2] = {0, 0};  // own scale
    std::size_t first_line[2] = {0, 0}, last_line[2] = {0, 0};
    std::size_t rows_read[2] = {0, 0};
    std::size_t finite_fed[2] = {0, 0};  // rows with finite values fed (in the common range)

    std::vector<AlignedChunk> pending;  // the chunk being filled
    std::size_t pending_samples = 0;
    AlignedSegment spare;  // memory of a chunk handed out before (take_spare)
    bool have_spare = false;
    bool segment_open = false;   // the last segment may continue (no gap since its last sample)
    bool handed_out_any = false;
    AlignTrim trim;  // filled at the end of the rows

    Impl(ImuRowSource& t, ImuRowSource& s, const AlignOptions& o, std::size_t c, double rate)
        : src{&t, &s}, options(o), chunk(std::max<std::size_t>(c, 16)), rate_hz(rate),
          bridge(static_cast<std::int64_t>(std::floor(o.max_gap_s * rate + 1e-9)), *this) {
        for (int k = 0; k < 2; ++k) sensor[k] = {src[k]->source(), src[k]->device_id(), src[k]->rate_hz()};
    }

    std::int64_t to_thigh(int k, std::int64_t c) const { return k == 1 ? c + shift : c; }

    // The next row of sensor k into row[k]; counters must increase.
    bool read(int k) {
        if (at[k] == end[k]) {  // no copy of the rows: read where the source holds them
            const std::span<const ImuRow> rows = src[k]->next_rows(scratch[k]);
            if (rows.empty()) return have[k] = false;  // row[k] is not looked at again
            at[k] = rows.data();
            end[k] = rows.data() + rows.size();
        }
        const ImuRow& r = *at[k]++;
        row[k] = &r;
        if (rows_read[k] > 0 && r.counter <= last_counter[k])
            throw Error(at_line(sensor[k].file, r.line),
                        fmt::format("packet counter {} does not increase (previous row {})", r.counter,
                                    last_counter[k]));
        if (rows_read[k]++ == 0) {
            first_counter[k] = r.counter;
            first_line[k] = r.line;
        }
        last_counter[k] = r.counter;
        last_line[k] = r.line;
        return have[k] = true;
    }

    static std::int64_t raw(std::int64_t c) { return ((c % kCounterWrap) + kCounterWrap) % kCounterWrap; }

    // Disjoint counter ranges: the file that starts after the other ends is named (it is the one
    // that does not belong: another trial, or a sensor switched on late).
    [[noreturn]] void no_common_packets() {
        for (int k = 0; k < 2; ++k)
            while (read(k)) {
            }
        const int late = to_thigh(1, first_counter[1]) > last_counter[0] ? 1 : 0;
        const int other = 1 - late;
        if (by_clock) {
            const int later = src[1]->clock_start_s() > src[0]->clock_start_s() ? 1 : 0, earlier = 1 - later;
            auto span = [&](int k) {  // on the file's clock [s]
                const double t0 = src[k]->clock_start_s();
                return fmt::format("{:.3f}..{:.3f} s", t0,
                                   t0 + static_cast<double>(last_counter[k] - first_counter[k]) / rate_hz);
            };
            throw Error(sensor[later].file,
                        fmt::format("no common time with {}: time {} here, {} there; this {} recording starts after "
                                    "the {} recording ends: the files are not from the same recording, or their "
                                    "time columns are not on one clock",
                                    sensor[earlier].file, span(later), span(earlier), role[later], role[earlier]));
        }
        const std::int64_t f = first_counter[late], l = last_counter[late];
        const std::int64_t of = first_counter[other], ol = last_counter[other];
        throw Error(sensor[late].file,
                    fmt::format("no common packets with {}: PacketCounter {}..{} here, {}..{} there (raw {:05d}..{:05d} "
                                "and {:05d}..{:05d}); this {} recording starts after the {} recording ends: the files "
                                "are not from the same recording",
                                sensor[other].file, f, l, of, ol, raw(f), raw(l), raw(of), raw(ol), role[late],
                                role[other]));
    }

    void start() {
        started = true;
        for (int k = 0; k < 2; ++k)
            if (!read(k)) throw Error(sensor[k].file, fmt::format("{} recording has no samples", role[k]));
        const double clock_s[2] = {src[0]->clock_start_s(), src[1]->clock_start_s()};
        const CounterOrigin origin[2] = {src[0]->counter_origin(), src[1]->counter_origin()};
        by_clock = origin[0] == CounterOrigin::time_column && origin[1] == CounterOrigin::time_column &&
                   std::isfinite(clock_s[0]) && std::isfinite(clock_s[1]);
        // A packet counter, a clock and row order are not one time axis: compared, a thigh
        // PacketCounter starting at 30000 had dropped the shank's first 300 s and paired the rest
        // 300 s apart. With no common time, the first rows are the only pairing.
        const bool both_packet_counters =
            origin[0] == CounterOrigin::packet_counter && origin[1] == CounterOrigin::packet_counter;
        trim.thigh_origin = origin[0];
        trim.shank_origin = origin[1];
        trim.paired_from_first_rows = origin[0] != origin[1];
        if (by_clock) {
            // Counters from two time columns start at each file's first row: the clocks say how
            // the two starts lie (a file that starts later is not paired from its first row).
            const double d = (clock_s[1] - clock_s[0]) * rate_hz;
            if (!(std::abs(d) < 1e15)) no_common_packets();
            shift = std::llround(d);
        } else if (!both_packet_counters) {
            shift = row[0]->counter - row[1]->counter;
        } else {
            // Counters restart from the file's first uint16 value when read, so two sensors that
            // started on different sides of a 65535 -> 0 wrap differ by a multiple of 65536: undo that.
            const double d = static_cast<double>(row[0]->counter - row[1]->counter);
            shift = static_cast<std::int64_t>(std::llround(d / kCounterWrap)) * kCounterWrap;
        }
        lo = std::max(row[0]->counter, row[1]->counter + shift);
        for (int k = 0; k < 2; ++k)  // the rows before the common start are never used
            while (to_thigh(k, row[k]->counter) < lo)
                if (!read(k)) no_common_packets();
    }

    // Feeds the rows of the next common counter; false when either sensor has ended.
    bool feed() {
        if (!have[0] || !have[1]) return false;
        const std::int64_t c = std::min(row[0]->counter, to_thigh(1, row[1]->counter));
        SensorReading r[2];
        const SensorReading* p[2] = {nullptr, nullptr};
        for (int k = 0; k < 2; ++k) {
            const ImuRow& rk = *row[k];
            if (to_thigh(k, rk.counter) != c) continue;
            r[k] = {rk.acc_m_s2, rk.gyr_rad_s, rk.line};
            p[k] = &r[k];
            finite_fed[k] += r[k].valid() ? 1 : 0;
        }
        bridge.push(c - lo, p[0], p[1]);
        for (int k = 0; k < 2; ++k)
            if (p[k]) read(k);
        return true;
    }

    void bridged(const BridgedSample& s) override {
        if (s.starts_segment) {
            drop_single_sample_segment();
            segment_open = false;
        }
        if (!segment_open || pending.empty()) {
            AlignedChunk ch;
            ch.continues = segment_open;
            AlignedSegment& seg = ch.segment;
            seg.rate_hz = rate_hz;
            seg.t0_s = static_cast<double>(s.slot) / rate_hz;
            seg.first_counter = lo + s.slot;
            seg.thigh_sensor = sensor[0];
            seg.shank_sensor = sensor[1];
            if (pending.empty()) take_spare(seg);
            pending.push_back(std::move(ch));
            segment_open = true;
        }
        AlignedSegment& seg = pending.back().segment;
        seg.thigh_acc_m_s2.push_back(s.thigh_acc_m_s2);
        seg.thigh_gyr_rad_s.push_back(s.thigh_gyr_rad_s);
        seg.shank_acc_m_s2.push_back(s.shank_acc_m_s2);
        seg.shank_gyr_rad_s.push_back(s.shank_gyr_rad_s);
        seg.flags.push_back(s.flags);
        ++pending_samples;
    }

    // A chunk's first segment gets the memory of the last chunk handed out (or a streamed chunk's
    // size reserved): no allocation, regrowth or fresh pages per chunk. (align() grows on.)
    void take_spare(AlignedSegment& seg) {
        if (have_spare) {
            seg.thigh_acc_m_s2 = std::move(spare.thigh_acc_m_s2);
            seg.thigh_gyr_rad_s = std::move(spare.thigh_gyr_rad_s);
            seg.shank_acc_m_s2 = std::move(spare.shank_acc_m_s2);
            seg.shank_gyr_rad_s = std::move(spare.shank_gyr_rad_s);
            seg.flags = std::move(spare.flags);
            have_spare = false;
            return;
        }
        const std::size_t n = std::min<std::size_t>(chunk, 16384);
        seg.thigh_acc_m_s2.reserve(n);
        seg.thigh_gyr_rad_s.reserve(n);
        seg.shank_acc_m_s2.reserve(n);
        seg.shank_gyr_rad_s.reserve(n);
        seg.flags.reserve(n);
    }
    // The chunks the caller had from the last next() are done with: keep the first one's memory.
    void recycle(std::vector<AlignedChunk>& out) {
        if (out.empty() || have_spare || out.front().segment.flags.capacity() == 0) return;  // moved out (align())
        spare = std::move(out.front().segment);
        for (auto* v : {&spare.thigh_acc_m_s2, &spare.thigh_gyr_rad_s, &spare.shank_acc_m_s2, &spare.shank_gyr_rad_s})
            v->clear();
        spare.flags.clear();
        have_spare = true;
    }

    // A segment of one sample is no segment (nothing to estimate on): dropped once it is known
    // to stay alone.
    void drop_single_sample_segment() {
        if (!pending.empty() && !pending.back().continues && pending.back().segment.size() == 1) {
            pending.pop_back();
            --pending_samples;
        }
    }

    void long_gap(const LongGap& g) override {
        if (options.split) return;
        const std::string tail = fmt::format("({:.2f} s at {:g} Hz), too long to bridge (limit {:g} s); use --split "
                                             "to process the parts separately",
                                             static_cast<double>(g.sensor >= 0 ? g.run.length() : g.length()) / rate_hz,
                                             rate_hz, options.max_gap_s);
        if (g.sensor < 0) {
            throw Error(at_line(sensor[0].file, g.line_before[0]),
                        fmt::format("{} samples between PacketCounter {} and {} without a sample where both sensors "
                                    "are valid (lost or bad values of this file and {} in turn) {}",
                                    g.length(), raw(lo + g.first - 1), raw(lo + g.last + 1), sensor[1].file, tail));
        }
        const int k = g.sensor;
        const HoleRun& h = g.run;
        const std::int64_t own = k == 1 ? shift : 0;  // counters on this file's own scale
        const std::int64_t before = lo + h.first - 1 - own, after = lo + h.last + 1 - own;
        const std::string& file = sensor[k].file;
        if (h.lost && !h.bad)
            throw Error(at_line(file, h.line_before),
                        fmt::format("{} packets lost between PacketCounter {} and {} {}", h.length(), raw(before),
                                    raw(after), tail));
        // Held values (a row repeating the previous one exactly while turning) are bad values too.
        const char* what = h.held ? "NaN/Inf, or held: rows repeating the previous row exactly while turning" : "NaN/Inf";
        if (!h.lost)
            throw Error(at_line(file, h.first_bad_line),
                        fmt::format("{} bad values ({}) from line {} to {} {}", h.length(), what, h.first_bad_line,
                                    h.last_bad_line, tail));
        throw Error(at_line(file, h.line_before),
                    fmt::format("{} samples lost or bad ({}) between PacketCounter {} and {} (bad values on lines "
                                "{} to {}) {}",
                                h.length(), what, raw(before), raw(after), h.first_bad_line, h.last_bad_line, tail));
    }

    // At the end of the common rows: the longer recording read to its end, and what each sensor has
    // outside the common counters (a note for the user: time 0 is the later start).
    void measure_trim() {
        for (int k = 0; k < 2; ++k)
            while (have[k] && read(k)) {
            }
        const std::int64_t hi = std::min(last_counter[0], to_thigh(1, last_counter[1]));
        trim.rate_hz = rate_hz;
        trim.thigh_start_packets = lo - first_counter[0];
        trim.shank_start_packets = lo - to_thigh(1, first_counter[1]);
        trim.thigh_end_packets = last_counter[0] - hi;
        trim.shank_end_packets = to_thigh(1, last_counter[1]) - hi;
    }

    // Hands out the pending chunk (a lone first sample of a segment waits for its second).
    void hand_out(std::vector<AlignedChunk>& out) {
        AlignedChunk held;
        bool hold = false;
        if (!done && !pending.empty() && !pending.back().continues && pending.back().segment.size() == 1) {
            held = std::move(pending.back());
            pending.pop_back();
            hold = true;
        }
        for (auto& ch : pending) {
            const AlignedSegment& s = ch.segment;
            // Two copies of one sensor's file under other names and ids.
            if (s.thigh_gyr_rad_s == s.shank_gyr_rad_s && s.thigh_acc_m_s2 == s.shank_acc_m_s2)
                throw Error(sensor[0].file, fmt::format("thigh and shank hold identical samples (this file and {}): "
                                                        "one sensor was given twice",
                                                        sensor[1].file));
            out.push_back(std::move(ch));
        }
        handed_out_any = handed_out_any || !out.empty();
        pending.clear();
        pending_samples = 0;
        if (hold) {
            pending.push_back(std::move(held));
            pending_samples = 1;
        }
    }

    [[noreturn]] void nothing_aligned() {
        if (!bridge.started()) {
            for (int k = 0; k < 2; ++k)
                while (read(k)) {
                }
            const std::int64_t hi = std::min(last_counter[0], to_thigh(1, last_counter[1]));
            // The file without a finite sample there is named; when each has some but never at the
            // same counter (or neither has any), neither alone is at fault: both are named.
            if ((finite_fed[0] == 0) != (finite_fed[1] == 0)) {
                const int k = finite_fed[0] == 0 ? 0 : 1;
                const std::int64_t own = k == 1 ? shift : 0;  // counters on this file's own scale
                throw Error(sensor[k].file,
                            fmt::format("no sample with finite values in the PacketCounter range {}..{} it shares "
                                        "with {} (every row there is blank, NaN/Inf or beyond the sensor range)",
                                        lo - own, hi - own, sensor[1 - k].file));
            }
            const std::string both = fmt::format("{} and {}", sensor[0].file, sensor[1].file);
            if (finite_fed[0] == 0)
                throw Error(both, fmt::format("no sample with finite values in the common PacketCounter range {}..{} "
                                              "in either file",
                                              lo, hi));
            throw Error(both, fmt::format("no sample in the common PacketCounter range {}..{} where both files have "
                                          "finite values ({} and {} rows with finite values there, never at the "
                                          "same counter)",
                                          lo, hi, finite_fed[0], finite_fed[1]));
        }
        throw Error(sensor[0].file, fmt::format("after splitting at the gaps longer than {:g} s, no part of at least "
                                                "2 samples is left in common with {}",
                                                options.max_gap_s, sensor[1].file));
    }

    bool next(std::vector<AlignedChunk>& out) {
        recycle(out);
        out.clear();
        if (done) return false;
        if (!started) start();
        while (pending_samples < chunk || (pending.size() == 1 && !pending.back().continues &&
                                           pending.back().segment.size() == 1)) {
            if (!feed()) {
                measure_trim();
                bridge.finish();  // trailing holes: trimmed
                drop_single_sample_segment();
                done = true;
                break;
            }
        }
        hand_out(out);
        if (done && !handed_out_any) nothing_aligned();
        return !out.empty() || !done;
    }
};

AlignStream::AlignStream(ImuRowSource& thigh, ImuRowSource& shank, const AlignOptions& options,
                         std::size_t chunk_samples) {
    if (!std::isfinite(options.max_gap_s) || options.max_gap_s < 0.0)
        throw Error("", fmt::format("invalid maximum gap {} s: give a duration >= 0", options.max_gap_s));
    ImuRecording t, s;
    t.source = thigh.source();
    t.device_id = thigh.device_id();
    t.rate_hz = thigh.rate_hz();
    s.source = shank.source();
    s.device_id = shank.device_id();
    s.rate_hz = shank.rate_hz();
    // Mismatched rates and one sensor given twice are known before any row is read.
    rate_hz_ = detail::common_rate(t, s);
    impl_ = std::make_unique<Impl>(thigh, shank, options, chunk_samples, rate_hz_);
}

AlignStream::~AlignStream() = default;

bool AlignStream::next(std::vector<AlignedChunk>& out) { return impl_->next(out); }

const AlignTrim& AlignStream::trimmed() const { return impl_->trim; }

}  // namespace kneeimu
