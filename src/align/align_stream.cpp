// Align stage, streaming: align() chunk by chunk over two row sources, in bounded memory.
#include <algorithm>
#include <cmath>

#include "align/align_internal.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu {
namespace {

constexpr std::int64_t kCounterWrap = 65536;

void push(ImuRecording& r, const ImuRow& row) {
    r.counter.push_back(row.counter);
    r.acc_m_s2.push_back(row.acc_m_s2);
    r.gyr_rad_s.push_back(row.gyr_rad_s);
    r.line.push_back(row.line);
}

// Rows [0, n) of r as a recording (same source, rate, device).
ImuRecording head(const ImuRecording& r, std::size_t n) {
    ImuRecording h;
    h.source = r.source;
    h.device_id = r.device_id;
    h.rate_hz = r.rate_hz;
    const auto e = static_cast<std::ptrdiff_t>(n);
    h.counter.assign(r.counter.begin(), r.counter.begin() + e);
    h.acc_m_s2.assign(r.acc_m_s2.begin(), r.acc_m_s2.begin() + e);
    h.gyr_rad_s.assign(r.gyr_rad_s.begin(), r.gyr_rad_s.begin() + e);
    h.line.assign(r.line.begin(), r.line.begin() + e);
    return h;
}

void drop_front(ImuRecording& r, std::size_t n) {
    const auto e = static_cast<std::ptrdiff_t>(n);
    r.counter.erase(r.counter.begin(), r.counter.begin() + e);
    r.acc_m_s2.erase(r.acc_m_s2.begin(), r.acc_m_s2.begin() + e);
    r.gyr_rad_s.erase(r.gyr_rad_s.begin(), r.gyr_rad_s.begin() + e);
    r.line.erase(r.line.begin(), r.line.begin() + e);
}

void drop_first_sample(AlignedSegment& s) {
    auto drop = [](auto& v) { v.erase(v.begin()); };
    drop(s.thigh_acc_m_s2);
    drop(s.thigh_gyr_rad_s);
    drop(s.shank_acc_m_s2);
    drop(s.shank_gyr_rad_s);
    drop(s.flags);
    ++s.first_counter;
    s.t0_s += 1.0 / s.rate_hz;
}

bool finite_row(const ImuRecording& r, std::size_t i) { return r.acc_m_s2[i].allFinite() && r.gyr_rad_s[i].allFinite(); }

}  // namespace

void append_segment(AlignedSegment& to, const AlignedSegment& more) {
    auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(to.thigh_acc_m_s2, more.thigh_acc_m_s2);
    cat(to.thigh_gyr_rad_s, more.thigh_gyr_rad_s);
    cat(to.shank_acc_m_s2, more.shank_acc_m_s2);
    cat(to.shank_gyr_rad_s, more.shank_gyr_rad_s);
    cat(to.flags, more.flags);
}

AlignStream::AlignStream(ImuRowSource& thigh, ImuRowSource& shank, const AlignOptions& options,
                         std::size_t chunk_samples)
    : src_{&thigh, &shank}, options_(options), chunk_(std::max<std::size_t>(chunk_samples, 16)) {
    for (int k = 0; k < 2; ++k) {
        buf_[k].source = first_[k].source = src_[k]->source();
        buf_[k].device_id = first_[k].device_id = src_[k]->device_id();
        buf_[k].rate_hz = first_[k].rate_hz = src_[k]->rate_hz();
    }
    // Mismatched rates are known before any row is read: said at once, as align() says it.
    rate_hz_ = detail::common_rate(buf_[0], buf_[1]);
}

bool AlignStream::read_row(int k) {
    if (eof_[k]) return false;
    ImuRow row;
    if (!src_[k]->next(row)) {
        eof_[k] = true;
        return false;
    }
    push(buf_[k], row);
    // First and last row seen: enough for align()'s "no common packets" message.
    if (first_[k].size() < 2) {
        push(first_[k], row);
    } else {
        first_[k].counter[1] = row.counter;
        first_[k].line[1] = row.line;
    }
    return true;
}

bool AlignStream::next(std::vector<AlignedChunk>& out) {
    out.clear();
    if (done_) return false;
    const auto to_thigh = [&](int k, std::int64_t c) { return k == 1 ? c + shift_ : c; };
    if (!started_) {
        started_ = true;
        const bool a = read_row(0), b = read_row(1);
        if (!a || !b) {  // an empty source: align() says which
            done_ = true;
            (void)align(buf_[0], buf_[1], options_);
            return false;
        }
        const std::int64_t d = buf_[0].counter.front() - buf_[1].counter.front();
        shift_ = static_cast<std::int64_t>(std::llround(static_cast<double>(d) / static_cast<double>(kCounterWrap))) *
                 kCounterWrap;
        lo_ = std::max(buf_[0].counter.front(), buf_[1].counter.front() + shift_);
        // The rows before the common start are never used: drop them as they are read.
        for (int k = 0; k < 2; ++k) {
            while (to_thigh(k, buf_[k].counter.back()) < lo_) {
                drop_front(buf_[k], buf_[k].size());
                if (!read_row(k)) {
                    // No common packets: align() on the first and last rows gives the message.
                    done_ = true;
                    while (read_row(1 - k)) drop_front(buf_[1 - k], buf_[1 - k].size());
                    (void)align(first_[0], first_[1], options_);
                    return false;
                }
            }
        }
    }

    // Read until both sensors reach the target counter, then cut at the latest counter at or
    // before it where both have a finite sample; none there: a longer chunk.
    const std::int64_t start = have_cut_ ? cut_ : lo_;
    std::int64_t target = start + static_cast<std::int64_t>(chunk_);
    std::size_t cut_rows[2] = {0, 0};
    bool final = false;
    std::int64_t cut = 0;
    while (true) {
        for (int k = 0; k < 2; ++k)
            while (!eof_[k] && (buf_[k].size() == 0 || to_thigh(k, buf_[k].counter.back()) < target)) read_row(k);
        if (eof_[0] || eof_[1]) {
            if ((eof_[0] && (buf_[0].size() == 0 || buf_[0].counter.back() < target)) ||
                (eof_[1] && (buf_[1].size() == 0 || to_thigh(1, buf_[1].counter.back()) < target))) {
                final = true;
                break;
            }
        }
        bool found = false;
        const auto& ct = buf_[0].counter;
        const auto& cs = buf_[1].counter;
        for (std::size_t i = ct.size(); i-- > 0;) {
            const std::int64_t c = ct[i];
            if (c > target) continue;
            if (c <= start + 1) break;
            if (!finite_row(buf_[0], i)) continue;
            const auto it = std::lower_bound(cs.begin(), cs.end(), c - shift_);
            if (it == cs.end() || *it != c - shift_) continue;
            const auto j = static_cast<std::size_t>(it - cs.begin());
            if (!finite_row(buf_[1], j)) continue;
            cut = c;
            cut_rows[0] = i + 1;
            cut_rows[1] = j + 1;
            found = true;
            break;
        }
        if (found) break;
        target += static_cast<std::int64_t>(chunk_);
    }

    ImuRecording part[2];
    if (final) {
        part[0] = std::move(buf_[0]);
        part[1] = std::move(buf_[1]);
        done_ = true;
    } else {
        for (int k = 0; k < 2; ++k) {
            part[k] = head(buf_[k], cut_rows[k]);
            drop_front(buf_[k], cut_rows[k] - 1);  // the cut's row starts the next chunk
        }
    }
    // After a cut the chunk may hold nothing new (trailing holes the batch trims too).
    std::vector<AlignedSegment> segs = detail::align_segments(part[0], part[1], options_, have_cut_);
    const bool cut_was_output = have_cut_ && cut_output_;
    for (auto& seg : segs) {
        seg.t0_s = static_cast<double>(seg.first_counter - lo_) / seg.rate_hz;
        AlignedChunk ch;
        if (have_cut_ && seg.first_counter == cut_ && cut_was_output) {
            drop_first_sample(seg);
            ch.continues = true;
            if (seg.size() == 0) continue;
        }
        ch.segment = std::move(seg);
        out.push_back(std::move(ch));
    }
    if (!final) {
        cut_output_ = !out.empty() &&
                      out.back().segment.first_counter + static_cast<std::int64_t>(out.back().segment.size()) - 1 == cut;
        cut_ = cut;
        have_cut_ = true;
    }
    return true;
}

}  // namespace kneeimu
