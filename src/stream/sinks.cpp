// Stream stage, layer 3: grid samples -> KneeAngleEstimator::update() -> output lines, and the
// calibration from the start of the stream.
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/stream.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

// ---------------------------------------------------------------------------------------------
// Output

void append_stream_line(std::string& out, double time_s, double knee_flexion_rad, std::uint8_t flags) {
    char buf[128];
    auto r = fmt::format_to_n(buf, sizeof buf, "{:.4f},{:.4f},{}\n", time_s, knee_flexion_rad * kDegPerRad,
                              static_cast<unsigned>(flags));
    if (r.size > sizeof buf)  // never with the bounded times and angles; still never a cut line
        r = fmt::format_to_n(buf, sizeof buf, "{:.6e},{:.6e},{}\n", time_s, knee_flexion_rad * kDegPerRad,
                             static_cast<unsigned>(flags));
    out.append(buf, std::min(r.size, sizeof buf));
}

void append_stream_full_line(std::string& out, double time_s, const KneeAngleSample& a) {
    char buf[192];
    // As angles.csv (src/report/angles_csv.cpp): acc_only_deg empty where undefined.
    auto r = std::isfinite(a.acc_rad)
                 ? fmt::format_to_n(buf, sizeof buf, "{:.4f},{:.4f},{:.4f},{:.4f},{:.3f},{}\n", time_s, a.fused_rad * kDegPerRad,
                                    a.gyr_rad * kDegPerRad, a.acc_rad * kDegPerRad, a.shank_rate_rad_s * kDegPerRad,
                                    static_cast<unsigned>(a.flags))
                 : fmt::format_to_n(buf, sizeof buf, "{:.4f},{:.4f},{:.4f},,{:.3f},{}\n", time_s, a.fused_rad * kDegPerRad,
                                    a.gyr_rad * kDegPerRad, a.shank_rate_rad_s * kDegPerRad, static_cast<unsigned>(a.flags));
    if (r.size > sizeof buf)  // never with bounded inputs; still never a cut line
        r = fmt::format_to_n(buf, sizeof buf, "{:.6e},{:.6e},{:.6e},,{:.6e},{}\n", time_s, a.fused_rad * kDegPerRad,
                             a.gyr_rad * kDegPerRad, a.shank_rate_rad_s * kDegPerRad, static_cast<unsigned>(a.flags));
    out.append(buf, std::min(r.size, sizeof buf));
}

StreamAngleWriter::StreamAngleWriter(const Calibration& calibration, double rate_hz, const KneeAngleParams& params,
                                     std::string& out, StreamColumns columns, bool check_roles)
    : est_(calibration, rate_hz, params), checks_(calibration, rate_hz, check_roles, check_roles), out_(&out), columns_(columns) {
    checks_.sources({"<stdin>", "", rate_hz}, {"<stdin>", "", rate_hz});
}

void StreamAngleWriter::sample(const GridSample& s) {
    if (s.restart) est_.reset();
    last_ = est_.update(s.thigh_acc_m_s2, s.thigh_gyr_rad_s, s.shank_acc_m_s2, s.shank_gyr_rad_s, s.flags);
    if (checks_.add(s.time_s, s.thigh_acc_m_s2, s.thigh_gyr_rad_s, s.shank_acc_m_s2, s.shank_gyr_rad_s, s.flags,
                    s.restart, last_))
        checks_.check();
    have_ = true;
    if (columns_ == StreamColumns::Full)
        append_stream_full_line(*out_, s.time_s, last_);  // bad lines were not written: their repair is
    else if (!s.written)
        append_stream_line(*out_, s.time_s, last_.fused_rad, last_.flags);
    if (on_sample) on_sample(s, last_);
}

void StreamAngleWriter::carried(double time_s, std::uint8_t flags) {
    if (columns_ == StreamColumns::Full) return;
    append_stream_line(*out_, time_s, have_ ? last_.fused_rad : kNaN, flags);
}

// ---------------------------------------------------------------------------------------------
// Calibration from the start of the stream

StreamCalibrator::StreamCalibrator(double seconds, double rate_hz, const CalibrationOptions& copt,
                                   const KneeAngleParams& params, std::string& out, StreamColumns columns)
    : rate_hz_(rate_hz), copt_(copt), params_(params), out_(&out), columns_(columns) {
    // The settings are the command line's (--calibrate-seconds, --rate): its errors.
    if (!(seconds >= kStreamMinCalibrateS && seconds <= kStreamMaxCalibrateS)) {
        throw UsageError("--calibrate-seconds", fmt::format("{} s is outside [{:g}, {:g}] s (a calibration needs a "
                                                            "still start and some motion: 20 s is typical)",
                                                            seconds, kStreamMinCalibrateS, kStreamMaxCalibrateS));
    }
    if (!(rate_hz >= kStreamMinRateHz && rate_hz <= kStreamMaxRateHz)) {
        throw UsageError("--rate", fmt::format("sample rate {} Hz is outside [{:g}, {:g}] Hz", rate_hz,
                                               kStreamMinRateHz, kStreamMaxRateHz));
    }
    const double n = std::round(seconds * rate_hz);
    if (n > static_cast<double>(kStreamMaxCalibrateSamples)) {
        throw UsageError("--calibrate-seconds", fmt::format("{:g} s at {:g} Hz are {:g} samples; at most {} are "
                                                            "buffered for the calibration: give fewer seconds",
                                                            seconds, rate_hz, n, kStreamMaxCalibrateSamples));
    }
    n_ = std::max<std::size_t>(2, static_cast<std::size_t>(n));
    buf_.reserve(n_ + 256);
}

void StreamCalibrator::sample(const GridSample& s) {
    if (writer_) {
        writer_->sample(s);
        return;
    }
    // A sample is only ever appended up to n_ (then calibrate_now() empties the buffer), so the
    // buffer is bounded however the input looks.
    buf_.push_back(s);
    buf_.back().written = false;  // its carried line (a bad line here) was not kept: write the repair
    if (++samples_ >= n_) calibrate_now(false);
}

void StreamCalibrator::carried(double time_s, std::uint8_t flags) {
    if (writer_) {
        writer_->carried(time_s, flags);
        return;
    }
    // Not buffered: a stream of garbage would otherwise grow the buffer without end. The bad
    // line's instant is written as its repaired sample (flag 2) when the next good line comes.
    (void)time_s;
    (void)flags;
    ++bad_lines_;
}

void StreamCalibrator::finish() {
    if (!writer_) calibrate_now(true);
    writer_->finish();
}

void StreamCalibrator::calibrate_now(bool at_end) {
    // The longest run without a restart (as `kneeimu calibrate` takes the longest segment).
    std::size_t best_from = 0, best_n = 0, from = 0, n = 0;
    for (std::size_t i = 0; i < buf_.size(); ++i) {
        if (buf_[i].restart || n == 0) {
            from = i;
            n = 0;
        }
        ++n;
        if (n > best_n) {
            best_n = n;
            best_from = from;
        }
    }
    if (best_n < 2) {
        if (at_end)
            throw Error("<stdin>", fmt::format("input ended after {} sample(s) ({} bad line(s)), too few to calibrate "
                                               "(--calibrate-seconds asks for {})",
                                               samples_, bad_lines_, n_));
        throw Error("<stdin>", fmt::format("no two samples in a row without a gap longer than --max-gap in the first "
                                           "{} samples: nothing to calibrate on",
                                           n_));
    }
    AlignedSegment seg;
    seg.rate_hz = rate_hz_;
    seg.t0_s = buf_[best_from].time_s;
    for (std::size_t i = best_from; i < best_from + best_n; ++i) {
        const auto& e = buf_[i];
        seg.thigh_acc_m_s2.push_back(e.thigh_acc_m_s2);
        seg.thigh_gyr_rad_s.push_back(e.thigh_gyr_rad_s);
        seg.shank_acc_m_s2.push_back(e.shank_acc_m_s2);
        seg.shank_gyr_rad_s.push_back(e.shank_gyr_rad_s);
        seg.flags.push_back(e.flags);
    }
    cal_ = calibrate(seg, copt_, {"<stdin>"});
    if (on_calibrated) on_calibrated(*cal_);
    writer_.emplace(*cal_, rate_hz_, params_, *out_, columns_, false);  // its own roles
    writer_->on_sample = on_sample;
    for (const auto& e : buf_) writer_->sample(e);
    buf_.clear();
    buf_.shrink_to_fit();
}

}  // namespace kneeimu
