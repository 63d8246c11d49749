// Align stage: the one gap-bridging mechanism, fed slot by slot (align(), AlignStream and both
// live stream assemblers hand their samples to it).
#include <cmath>
#include <stdexcept>

#include "kneeimu/align.hpp"

namespace kneeimu {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void store(double (&v)[6], const SensorReading* r) {
    for (int d = 0; d < 3; ++d) {
        v[d] = r ? r->acc_m_s2[d] : kNaN;
        v[3 + d] = r ? r->gyr_rad_s[d] : kNaN;
    }
}

}  // namespace

GapBridge::GapBridge(std::int64_t max_gap_samples, BridgeSink& sink)
    : max_gap_(max_gap_samples < 0 ? 0 : max_gap_samples), sink_(&sink) {
    // Reserved once: the waiting slots never exceed max_gap_ + 1 (a longer stretch is dropped).
    waiting_.reserve(static_cast<std::size_t>(std::min<std::int64_t>(max_gap_ + 2, 1 << 16)));
}

void GapBridge::extend_run(int k, std::int64_t from, std::int64_t to, const SensorReading* r, bool held) {
    HoleRun& h = run_[k];
    if (h.last < h.first) h = HoleRun{from, to, false, false, false, last_line_[k], 0, 0};
    h.held = h.held || held;
    h.last = to;
    if (!r) {
        h.lost = true;
        return;
    }
    if (!h.bad) h.first_bad_line = r->line;
    h.bad = true;
    h.last_bad_line = r->line;
}

void GapBridge::close_run(int k) {
    HoleRun& h = run_[k];
    if (h.last < h.first) return;
    if (h.length() > max_gap_ && !have_long_[k]) {
        long_[k] = h;
        have_long_[k] = true;
    }
    h = HoleRun{};
}

void GapBridge::break_segment() {
    waiting_.clear();
    if (started_) cutting_ = forced_ = true;
}

void GapBridge::push(std::int64_t slot, const SensorReading* thigh, const SensorReading* shank, double time_s) {
    if (slot < next_slot_) throw std::logic_error("GapBridge: slots must increase");
    const SensorReading* r[2] = {thigh, shank};
    if (slot > next_slot_) {  // slots never pushed: lost packets of both sensors
        for (int k = 0; k < 2; ++k) extend_run(k, next_slot_, slot - 1, nullptr);
        if (started_ && !cutting_) {
            if (slot - 1 - last_.slot > max_gap_) {
                cutting_ = true;
                waiting_.clear();
            } else {
                for (std::int64_t c = next_slot_; c < slot; ++c) {
                    Waiting w;
                    w.slot = c;
                    w.time_s = kNaN;
                    store(w.v[0], nullptr);
                    store(w.v[1], nullptr);
                    w.flags = kFlagLostPacket;
                    waiting_.push_back(w);
                }
            }
        }
    }
    next_slot_ = slot + 1;

    Waiting w;
    w.slot = slot;
    w.time_s = time_s;
    bool valid[2], held[2];
    for (int k = 0; k < 2; ++k) held[k] = r[k] && repeats(k, *r[k]);
    for (int k = 0; k < 2; ++k) {
        store(w.v[k], r[k]);
        valid[k] = r[k] && r[k]->valid();
        if (held[k] && !held[1 - k]) {  // one sensor repeating while the other is not: not measured
            for (double& x : w.v[k]) x = kNaN;
            valid[k] = false;
        }
        if (!r[k]) w.flags |= kFlagLostPacket;
        else if (!valid[k]) w.flags |= kFlagBadValue;
        if (valid[k]) {
            close_run(k);
            last_line_[k] = r[k]->line;
        } else {
            extend_run(k, slot, slot, r[k], held[k] && !held[1 - k]);
        }
    }
    if (!(valid[0] && valid[1])) {
        if (!started_ || cutting_) return;  // trimmed (start) or dropped (a long gap)
        waiting_.push_back(w);
        if (slot - last_.slot > max_gap_) {  // too long already: no need to keep it
            cutting_ = true;
            waiting_.clear();
        }
        return;
    }

    bool starts = false;
    if (!started_) {
        started_ = starts = true;
    } else if (cutting_) {
        if (!forced_) {
            LongGap g;
            g.first = last_.slot + 1;
            g.last = slot - 1;
            for (int k = 0; k < 2; ++k) g.line_before[k] = line_at_last_[k];
            for (int k = 0; k < 2; ++k)
                if (have_long_[k] && (g.sensor < 0 || long_[k].first < g.run.first)) {
                    g.sensor = k;
                    g.run = long_[k];
                }
            sink_->long_gap(g);
        }
        cutting_ = forced_ = false;
        starts = true;
    }
    if (starts) {
        waiting_.clear();
    } else if (!waiting_.empty()) {  // the common case, nothing to repair, costs nothing here
        interpolate_waiting(w);
        for (const Waiting& e : waiting_) emit(e, true, false);
        waiting_.clear();
    }
    emit(w, false, starts);
    last_ = w;
    for (int k = 0; k < 2; ++k) {
        line_at_last_[k] = last_line_[k];
        have_long_[k] = false;
    }
}

bool GapBridge::repeats(int k, const SensorReading& r) {
    double* p = previous_[k];
    const Eigen::Vector3d &a = r.acc_m_s2, &g = r.gyr_rad_s;
    // The first comparison nearly always differs: one compare and six stores per reading.
    const bool same = have_previous_[k] && a[0] == p[0] && a[1] == p[1] && a[2] == p[2] && g[0] == p[3] &&
                      g[1] == p[4] && g[2] == p[5];
    if (!same) {
        p[0] = a[0], p[1] = a[1], p[2] = a[2], p[3] = g[0], p[4] = g[1], p[5] = g[2];
        have_previous_[k] = true;
        return false;
    }
    return g.squaredNorm() > kHeldValueMinRate_rad_s * kHeldValueMinRate_rad_s;
}

// Each component of each sensor (and the time), linearly between its nearest finite values:
// last_ and `next` are finite, so every waiting value has two ends.
void GapBridge::interpolate_waiting(const Waiting& next) {
    const std::size_t n = waiting_.size();
    auto fill = [&](auto value_of) {
        std::int64_t s0 = last_.slot;
        double y0 = value_of(last_);
        std::size_t from = 0;  // first waiting index after the last anchor
        for (std::size_t i = 0; i <= n; ++i) {
            const Waiting& e = i < n ? waiting_[i] : next;
            const double y = value_of(e);
            if (!std::isfinite(y)) continue;
            const double span = static_cast<double>(e.slot - s0);
            for (std::size_t j = from; j < i; ++j)
                value_of(waiting_[j]) = y0 + (y - y0) * static_cast<double>(waiting_[j].slot - s0) / span;
            s0 = e.slot;
            y0 = y;
            from = i + 1;
        }
    };
    for (int k = 0; k < 2; ++k)
        for (int d = 0; d < 6; ++d) fill([k, d](auto& e) -> auto& { return e.v[k][d]; });
    fill([](auto& e) -> auto& { return e.time_s; });
}

void GapBridge::emit(const Waiting& e, bool repaired, bool starts) {
    BridgedSample& s = out_;
    s.slot = e.slot;
    s.time_s = e.time_s;
    s.thigh_acc_m_s2 = {e.v[0][0], e.v[0][1], e.v[0][2]};
    s.thigh_gyr_rad_s = {e.v[0][3], e.v[0][4], e.v[0][5]};
    s.shank_acc_m_s2 = {e.v[1][0], e.v[1][1], e.v[1][2]};
    s.shank_gyr_rad_s = {e.v[1][3], e.v[1][4], e.v[1][5]};
    s.flags = e.flags;
    s.repaired = repaired;
    s.starts_segment = starts;
    sink_->bridged(s);
}

}  // namespace kneeimu
