// Stream stage, layer 2: parsed lines -> grid samples. Both formats are parsers over the align
// stage's GapBridge, so live repairs are offline repairs.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/stream.hpp"
#include "read/text_util.hpp"

namespace kneeimu {
namespace {

using detail::iequals;
using detail::kNaN;

std::int64_t bridge_limit(const StreamOptions& o) {
    if (!(o.rate_hz >= kStreamMinRateHz && o.rate_hz <= kStreamMaxRateHz)) {
        throw Error("--rate", fmt::format("sample rate {} Hz is outside [{:g}, {:g}] Hz", o.rate_hz, kStreamMinRateHz,
                                          kStreamMaxRateHz));
    }
    if (!(o.max_gap_s >= 0 && o.max_gap_s <= kStreamMaxGapS)) {
        throw Error("--max-gap", fmt::format("{} s is outside [0, {:g}] s", o.max_gap_s, kStreamMaxGapS));
    }
    return static_cast<std::int64_t>(std::floor(o.max_gap_s * o.rate_hz + 1e-9));
}

const SensorReading kUnreadable{Eigen::Vector3d::Constant(kNaN), Eigen::Vector3d::Constant(kNaN), 0};

}  // namespace

// ---------------------------------------------------------------------------------------------
// The common part: the bridge's samples to the sink

StreamAssembler::StreamAssembler(const StreamOptions& options, StreamSink& sink)
    : opt_(options), sink_(&sink), max_bridge_(bridge_limit(options)), bridge_(max_bridge_, *this) {}

bool StreamAssembler::take_deferred(std::uint64_t&, LineStatus&) { return false; }

void StreamAssembler::finish() {
    drain();
    bridge_.finish();
    sink_->finish();
}

void StreamAssembler::bridged(const BridgedSample& b) {
    GridSample g{b.time_s,  b.thigh_acc_m_s2, b.thigh_gyr_rad_s, b.shank_acc_m_s2, b.shank_gyr_rad_s,
                 b.flags,   b.starts_segment, false};
    if (b.starts_segment && started_output_) ++counts_.restarts;
    complete(b, g);
    started_output_ = true;
    sink_->sample(g);
    ++counts_.samples;
    if (b.repaired) ++counts_.bridged;
}

// ---------------------------------------------------------------------------------------------
// CSV

CsvStreamAssembler::CsvStreamAssembler(const StreamOptions& options, StreamSink& sink)
    : StreamAssembler(options, sink), dt_s_(1.0 / options.rate_hz) {}

void CsvStreamAssembler::complete(const BridgedSample& b, GridSample& g) {
    // A bad line's instant: its line was written at once (carried()), this is its repair.
    g.written = (b.flags & kFlagBadValue) != 0;
    if (b.starts_segment && started_output_) g.flags |= kFlagLostPacket;  // after a gap not bridged
}

void CsvStreamAssembler::bad(double time_s, bool slot) {
    ++counts_.bad_lines;
    double t = time_s;
    if (!std::isfinite(t)) t = have_last_ ? last_.time_s + static_cast<double>(pending_bad_ + 1) * dt_s_ : kNaN;
    sink_->carried(t, kFlagBadValue);
    if (slot && have_last_) ++pending_bad_;
}

bool CsvStreamAssembler::take_deferred(std::uint64_t& line_index, LineStatus& status) {
    if (deferred_line_ == 0) return false;
    line_index = deferred_line_;
    status = deferred_status_;
    deferred_line_ = 0;
    return true;
}

// `to` follows `from` within the bridge limit (a normal step, lost samples allowed).
bool CsvStreamAssembler::successor(const StreamCsvSample& from, const StreamCsvSample& to) const {
    const double steps_f = (to.time_s - from.time_s) * opt_.rate_hz;
    return steps_f >= 0.5 && steps_f - 1.5 < static_cast<double>(max_bridge_);
}

// The held time was one glitched line: a bad line at the next instant (bridged when the next
// good line arrives, as any bad line).
void CsvStreamAssembler::glitch() {
    have_candidate_ = false;
    deferred_line_ = candidate_line_;
    // Ahead: it stands for the next instant. Not ahead: a repeated time, no instant of its own.
    const bool ahead = candidate_.time_s > last_.time_s;
    deferred_status_ = ahead ? LineStatus::TimeJump : LineStatus::BadTime;
    bad(ahead ? kNaN : candidate_.time_s, ahead);
}

void CsvStreamAssembler::check_rate(double step_s) {
    if (n_steps_ >= steps_.size()) return;
    if (step_s > 0) steps_[n_steps_++] = step_s;
    if (n_steps_ < steps_.size()) return;
    std::array<double, 64> s = steps_;
    std::nth_element(s.begin(), s.begin() + 32, s.end());
    const double median = s[32], ratio = median * opt_.rate_hz;
    if (ratio < 0.75 || ratio >= 1.5)
        throw Error("<stdin>", fmt::format("the times disagree with the sample rate {:g} Hz: they step by {:.4g} s "
                                           "(median of the first 64 steps), i.e. about {:.4g} Hz; give --rate {:.4g} "
                                           "(or check the calibration's rate_hz)",
                                           opt_.rate_hz, median, 1.0 / median, 1.0 / median));
}

// Puts `cur` on the grid: round(step * rate) slots after the last line, the unreadable lines
// since standing for the slots right after it (as many as fit).
void CsvStreamAssembler::accept(const StreamCsvSample& cur, bool restart, bool partial) {
    std::int64_t slot = last_slot_ + 1;
    if (restart) {
        bridge_.break_segment();
    } else if (have_last_) {
        const std::int64_t steps = std::llround((cur.time_s - last_.time_s) * opt_.rate_hz);  // >= 1: successor()
        const std::int64_t unreadable = std::min(pending_bad_, steps - 1);
        for (std::int64_t i = 1; i <= unreadable; ++i) bridge_.push(last_slot_ + i, &kUnreadable, &kUnreadable);
        slot = last_slot_ + steps;
    }
    const SensorReading thigh{cur.thigh_acc_m_s2, cur.thigh_gyr_rad_s, 0};
    const SensorReading shank{cur.shank_acc_m_s2, cur.shank_gyr_rad_s, 0};
    bridge_.push(slot, &thigh, &shank, cur.time_s);
    // Its line now (the last angle carried); its repaired sample follows with the next good line.
    if (partial) {
        ++counts_.bad_lines;
        sink_->carried(cur.time_s, kFlagBadValue);
    }
    last_ = cur;
    last_slot_ = slot;
    have_last_ = true;
    pending_bad_ = 0;
}

LineStatus CsvStreamAssembler::push_line(std::string_view line) {
    ++counts_.lines;
    const LineStatus st = parse_stream_csv(line, cur_, &counts_.last_fields);
    if (st == LineStatus::Skip) return st;
    // Bad sensor values with a valid time: the finite ones are used (per component, as offline).
    const bool partial = st != LineStatus::Ok && usable_values(st) && std::isfinite(cur_.time_s);
    if (st != LineStatus::Ok && !partial) {
        bad(cur_.time_s, true);
        return st;
    }
    if (!have_last_) {
        accept(cur_, false, partial);
        return st;
    }
    const double step_s = cur_.time_s - last_.time_s;
    check_rate(step_s);
    if (step_s > 0 && step_s * opt_.rate_hz < 0.5 && !have_candidate_) {
        bad(cur_.time_s, false);
        return LineStatus::ShortStep;
    }
    if (have_candidate_) {
        if (successor(last_, cur_)) {
            glitch();
        } else if (successor(candidate_, cur_)) {
            have_candidate_ = false;  // the clock jumped: start afresh at the held line
            accept(candidate_, true, candidate_partial_);
            accept(cur_, false, partial);
            return st;
        } else {
            glitch();
            candidate_ = cur_;  // this one jumps too: hold it in turn
            candidate_partial_ = partial;
            have_candidate_ = true;
            candidate_line_ = counts_.lines;
            return st;
        }
    }
    if (successor(last_, cur_)) {
        accept(cur_, false, partial);
        return st;
    }
    // A jump: decided by the next line.
    candidate_ = cur_;
    candidate_partial_ = partial;
    have_candidate_ = true;
    candidate_line_ = counts_.lines;
    return st;
}

void CsvStreamAssembler::drain() {
    // A jump on the last line: ahead, a restart (nothing contradicts it); back, a bad time.
    if (!have_candidate_) return;
    if (candidate_.time_s > last_.time_s) {
        have_candidate_ = false;
        accept(candidate_, true, candidate_partial_);
    } else {
        glitch();
    }
}

// ---------------------------------------------------------------------------------------------
// Interleaved

SensorIds sensor_ids_from_sources(const std::vector<std::string>& sources) {
    std::vector<std::string> found;
    for (const auto& s : sources) {
        std::string id = device_id_from_file_name(s);
        if (!id.empty()) found.push_back(std::move(id));
    }
    SensorIds ids;
    if (found.size() == 2 && found[0] != found[1]) {
        ids.thigh = found[0];
        ids.shank = found[1];
    }
    return ids;
}

InterleavedStreamAssembler::InterleavedStreamAssembler(const StreamOptions& options, SensorIds ids, StreamSink& sink)
    : StreamAssembler(options, sink), ids_(std::move(ids)), ring_(std::max<std::size_t>(options.reorder_window, 1)) {
    ids_.thigh.reserve(32);
    ids_.shank.reserve(32);
}

int InterleavedStreamAssembler::sensor_index(std::string_view id) {
    if (!ids_.thigh.empty() && id == ids_.thigh) return 0;
    if (!ids_.shank.empty() && id == ids_.shank) return 1;
    if (id == "0" || iequals(id, "thigh")) return 0;
    if (id == "1" || iequals(id, "shank")) return 1;
    if (!ids_.thigh.empty() && iequals(id, ids_.thigh)) return 0;
    if (!ids_.shank.empty() && iequals(id, ids_.shank)) return 1;
    if (id.size() > 32) return -1;
    if (ids_.thigh.empty()) {
        ids_.thigh.assign(id);
        return 0;
    }
    if (ids_.shank.empty()) {
        ids_.shank.assign(id);
        return 1;
    }
    return -1;
}

LineStatus InterleavedStreamAssembler::push_line(std::string_view line) {
    ++counts_.lines;
    SensorPacket p;
    LineStatus st = parse_interleaved_line(line, p, &counts_.last_fields);
    if (st == LineStatus::Skip) return st;
    const int s = usable_values(st) ? sensor_index(p.sensor) : -1;
    if (usable_values(st) && s < 0) st = LineStatus::UnknownSensor;
    if (!usable_values(st)) {
        ++counts_.bad_lines;
        bad_pending_ = true;
        return st;
    }
    if (st != LineStatus::Ok) ++counts_.bad_lines;  // bad values: kept per component, flagged there
    const std::int64_t W = static_cast<std::int64_t>(ring_.size());
    if (!started_) {
        started_ = true;
        base_ = newest_ = p.counter;
    }
    const auto low = static_cast<std::uint16_t>(newest_ & 0xFFFF);
    std::int64_t u = newest_ + static_cast<std::int16_t>(static_cast<std::uint16_t>(p.counter - low));
    if (u < base_) {
        // Late, unless the stream has long moved on (a gap of more than half the counter range):
        // then resynchronise on it.
        if (++late_run_ <= 4 * W + 16) {
            if (st == LineStatus::Ok) ++counts_.bad_lines;
            bad_pending_ = true;
            return LineStatus::Late;
        }
        u = newest_ + static_cast<std::uint16_t>(p.counter - low);
    }
    late_run_ = 0;
    if (u - newest_ > max_bridge_ + W) {
        // Both sensors silent for longer than the bridge limit: out with what is there; the
        // bridge restarts on the counter gap.
        drain();
        base_ = newest_ = u;
    }
    while (u - base_ >= W) emit(base_);
    Slot& sl = slot(u);
    if (sl.counter != u) {
        sl.counter = u;
        sl.has[0] = sl.has[1] = false;
    }
    if (sl.has[s]) {
        if (st == LineStatus::Ok) ++counts_.bad_lines;
        bad_pending_ = true;
        return LineStatus::Duplicate;
    }
    sl.has[s] = true;
    sl.reading[s] = {p.acc_m_s2, p.gyr_rad_s, 0};
    newest_ = std::max(newest_, u);
    while (base_ <= newest_) {
        const Slot& b = slot(base_);
        if (b.counter != base_ || !b.has[0] || !b.has[1]) break;
        emit(base_);
    }
    return st;
}

// Counter c leaves the window, to the bridge (a counter neither sensor delivered is not pushed:
// the bridge takes it as lost by both).
void InterleavedStreamAssembler::emit(std::int64_t c) {
    const Slot& sl = slot(c);
    if (sl.counter == c && (sl.has[0] || sl.has[1]))
        bridge_.push(c, sl.has[0] ? &sl.reading[0] : nullptr, sl.has[1] ? &sl.reading[1] : nullptr);
    base_ = c + 1;
}

void InterleavedStreamAssembler::complete(const BridgedSample& b, GridSample& g) {
    if (first_ < 0) first_ = b.slot;
    g.time_s = static_cast<double>(b.slot - first_) / opt_.rate_hz;
    if (bad_pending_) g.flags |= kFlagBadValue;  // a dropped line came before this sample
    bad_pending_ = false;
}

void InterleavedStreamAssembler::drain() {
    while (started_ && base_ <= newest_) emit(base_);
}

}  // namespace kneeimu
