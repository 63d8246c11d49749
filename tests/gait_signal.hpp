// Test/bench utility: a synthetic gait-stage input (knee flexion and the shank's rate about the
// knee axis, as angles.csv holds them) with known heel strikes and toe-offs, independent of the IMU
// simulator. Header-only; no gtest.
//
// One gait cycle (phase 0 = heel strike, 1 = the next) of the shank rate is a monotone cubic
// Hermite curve through landmarks (Aminian 2002 / Salarian 2004 shape): the downward zero crossing
// at heel strike, a loading-response dip at 6 %, a slow negative rate in stance, the negative
// minimum at toe-off (60 % by default), the positive mid-swing peak at 82 %, back to zero at the
// next heel strike. The knee flexion is a loading-response bump (~15 deg at 12 %) and a swing bump
// peaking at the cycle's peak swing flexion at 72 %. The truth events are therefore the shape's
// own landmarks: the timing error measured against them is what noise, sampling, smoothing,
// irregular strides and weak steps cost the detector, not the physiological validity of the
// event model (that is what the IMU-simulator and neura-walk-left cases address).
//
// Right leg: the gait stage works on the calibrated flexion and shank rate, which are the same for
// either leg; negate_rate gives the other polarity (a mounting whose sign was not resolved).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include "kneeimu/gait.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::test {

struct GaitSegment {
    enum class Kind { Walk, Stand, Turn } kind = Kind::Walk;
    int strides = 6;        ///< Walk: swings in the segment (each ends with a heel strike)
    double seconds = 3.0;   ///< Stand: still time; Turn: total time of the on-the-spot turn
    int turn_moves = 3;     ///< Turn: shank-rate humps (pivots) without a swing
    static GaitSegment walk(int swings) { return {Kind::Walk, swings, 0.0, 0}; }
    static GaitSegment stand(double s) { return {Kind::Stand, 0, s, 0}; }
    static GaitSegment turn(double s, int moves) { return {Kind::Turn, 0, s, moves}; }
};

struct GaitSignalConfig {
    double rate_hz = 100.0;
    double stride_time_s = 1.1;       ///< mean stride time [s]
    double stride_cv = 0.0;           ///< stride-to-stride SD of the stride time / mean [-]
    double peak_swing_flexion_deg = 62.0;
    double peak_swing_sd_deg = 0.0;   ///< stride-to-stride SD of the peak swing flexion [deg]
    double toe_off_phase = 0.60;      ///< toe-off as a share of the cycle [-]
    double toe_off_phase_sd = 0.0;    ///< its stride-to-stride SD [-]
    /// Weak steps: global swing number (over all Walk segments, from 0) -> {peak swing flexion
    /// [deg], shank-rate scale of the swing (mid-swing peak and toe-off minimum) [-]}.
    std::map<int, std::pair<double, double>> weak_steps;
    std::vector<GaitSegment> segments = {GaitSegment::walk(6)};
    double rate_noise_deg_s = 3.0;    ///< white noise SD on the shank rate [deg/s]
    double flexion_noise_deg = 0.3;   ///< white noise SD on the flexion [deg]
    double impact_deg_s = 40.0;       ///< heel-impact transient (damped 25 Hz ringing) amplitude [deg/s]
    double standing_flexion_deg = 3.0;
    double turn_rate_deg_s = 150.0;   ///< peak shank rate of a pivot (no knee swing) [deg/s]
    bool negate_rate = false;
    std::uint64_t seed = 1;
};

struct GaitSignal {
    double rate_hz = 0.0;
    std::vector<double> time_s, knee_flexion_deg, shank_rate_deg_s;
    std::vector<double> heel_strike_s, toe_off_s, mid_swing_s;  ///< truth, in time order
    /// Truth strides: heel strike to the next heel strike within one Walk segment, with the
    /// toe-off between them.
    struct Stride {
        double start_s, toe_off_s, end_s;
        int segment;
    };
    std::vector<Stride> strides;

    GaitInput input() const {
        constexpr double r = kRadPerDeg;
        GaitInput in;
        in.rate_hz = rate_hz;
        in.time_s = time_s;
        for (std::size_t k = 0; k < time_s.size(); ++k) {
            in.knee_flexion_rad.push_back(knee_flexion_deg[k] * r);
            in.shank_rate_rad_s.push_back(shank_rate_deg_s[k] * r);
            in.flags.push_back(0);
        }
        return in;
    }
};

namespace gait_signal_detail {

// Cubic Hermite on [x0, x1] with values y and slopes d (per unit x).
inline double hermite(double x, double x0, double x1, double y0, double y1, double d0, double d1) {
    const double h = x1 - x0, t = (x - x0) / h;
    const double t2 = t * t, t3 = t2 * t;
    return (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * h * d0 + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * h * d1;
}

// Normalised bump on the cycle: 1 at c, 0 at phase 0 and 1 (so cycles of different amplitude join).
inline double bump(double ph, double c, double sd) {
    auto g = [&](double x) {
        double s = 0;
        for (int k = -1; k <= 1; ++k) s += std::exp(-0.5 * std::pow((x - c + k) / sd, 2));
        return s;
    };
    const double g0 = g(0.0);
    return (g(ph) - g0) / (g(c) - g0);
}

struct Cycle {
    double t0, T, peak_flex_deg, swing_scale, to_phase;
};

// Shank rate of a cycle at phase ph [deg/s].
inline double cycle_rate(const Cycle& c, double ph) {
    // Mid-swing peak grows with the swing and with speed: ~340 deg/s at 62 deg and 1.1 s.
    const double speed = std::sqrt(1.1 / c.T);
    const double P = (110.0 + 3.7 * c.peak_flex_deg) * speed * c.swing_scale;
    const double M = 150.0 * speed * c.swing_scale;  // toe-off minimum (push-off)
    const double L = 50.0 * speed;                   // loading-response dip
    const double to = c.to_phase, ms = 0.82;
    // Landmarks: phase, value, slope (0 at extrema; a monotone choice elsewhere).
    const double x[] = {0.0, 0.06, 0.15, to - 0.15, to, ms, 1.0};
    const double y[] = {0.0, -L, -0.3 * L, -0.35 * M, -M, P, 0.0};
    double d[7];
    const double s_hs = -std::min({3.0 * P / (1.0 - ms), 3.0 * L / 0.06, 0.5 * (P / (1.0 - ms) + L / 0.06)});
    d[0] = d[6] = s_hs;
    d[1] = d[2] = d[4] = d[5] = 0.0;
    d[3] = std::max(-3.0 * (0.35 * M - 0.3 * L) / (to - 0.3), (y[4] - y[2]) / (x[4] - x[2]));
    for (int i = 0; i < 6; ++i)
        if (ph <= x[i + 1]) return hermite(ph, x[i], x[i + 1], y[i], y[i + 1], d[i], d[i + 1]);
    return 0.0;
}

inline double cycle_flexion(const Cycle& c, double ph, double base) {
    const double stiff = std::clamp((c.peak_flex_deg - base) / 57.0, 0.3, 1.0);
    return base + 12.0 * stiff * bump(ph, 0.12, 0.05) + (c.peak_flex_deg - base) * bump(ph, 0.72, 0.10);
}

}  // namespace gait_signal_detail

/// The signal of a configuration. Each Walk segment starts from standing in late stance
/// (phase 0.45 of its first cycle, faded in over 0.15 s) and ends at the heel strike of its last
/// swing followed by the loading part of the next stance (faded out).
inline GaitSignal make_gait_signal(const GaitSignalConfig& cfg) {
    using namespace gait_signal_detail;
    std::mt19937_64 rng(cfg.seed);
    std::normal_distribution<double> nd(0.0, 1.0);
    GaitSignal out;
    out.rate_hz = cfg.rate_hz;
    const double dt = 1.0 / cfg.rate_hz;
    // Continuous-time pieces: fill the signal on a fine analytic definition, then sample.
    struct Piece {
        double t0, t1;
        int kind;  // 0 stand, 1 walk, 2 turn
        std::vector<Cycle> cycles;
        double phase0;  // walk: phase of the first cycle at t0
        int moves;
    };
    std::vector<Piece> pieces;
    double t = 0.0;
    int swing_no = 0, seg_no = 0;
    for (const auto& seg : cfg.segments) {
        Piece p{};
        p.t0 = t;
        if (seg.kind == GaitSegment::Kind::Stand) {
            p.kind = 0;
            p.t1 = t + seg.seconds;
        } else if (seg.kind == GaitSegment::Kind::Turn) {
            p.kind = 2;
            p.t1 = t + seg.seconds;
            p.moves = seg.turn_moves;
        } else {
            p.kind = 1;
            p.phase0 = 0.45;
            double c0 = t - p.phase0 * cfg.stride_time_s;  // start of the first cycle
            double prev_hs = -1.0, prev_to = -1.0;
            for (int i = 0; i < seg.strides; ++i, ++swing_no) {
                Cycle c{};
                c.T = cfg.stride_time_s * std::max(0.5, 1.0 + cfg.stride_cv * nd(rng));
                c.t0 = c0;
                c.peak_flex_deg = cfg.peak_swing_flexion_deg + cfg.peak_swing_sd_deg * nd(rng);
                c.swing_scale = 1.0;
                c.to_phase = std::clamp(cfg.toe_off_phase + cfg.toe_off_phase_sd * nd(rng), 0.5, 0.7);
                if (auto it = cfg.weak_steps.find(swing_no); it != cfg.weak_steps.end()) {
                    c.peak_flex_deg = it->second.first;
                    c.swing_scale = it->second.second;
                }
                if (i == 0) c0 = t - p.phase0 * c.T, c.t0 = c0;
                const double to = c.t0 + c.to_phase * c.T, hs = c.t0 + c.T;
                out.toe_off_s.push_back(to);
                out.mid_swing_s.push_back(c.t0 + 0.82 * c.T);
                out.heel_strike_s.push_back(hs);
                if (prev_hs >= 0) out.strides.push_back({prev_hs, to, hs, seg_no});
                (void)prev_to;
                prev_hs = hs, prev_to = to;
                p.cycles.push_back(c);
                c0 += c.T;
            }
            // The stance after the last heel strike up to 25 % of a cycle, then standing.
            p.t1 = c0 + 0.25 * cfg.stride_time_s;
        }
        pieces.push_back(std::move(p));
        t = pieces.back().t1;
        ++seg_no;
    }
    const double total = t + 1.0;  // one second of standing at the end
    const double sign = cfg.negate_rate ? -1.0 : 1.0;
    std::size_t pi = 0, ci = 0;  // piece and cycle of the sample: both only move forward
    for (std::size_t k = 0;; ++k) {
        const double tk = static_cast<double>(k) * dt;
        if (tk > total) break;
        while (pi < pieces.size() && tk >= pieces[pi].t1) ++pi, ci = 0;
        double rate = 0.0, flex = cfg.standing_flexion_deg;
        if (pi < pieces.size() && tk >= pieces[pi].t0) {
            const Piece& p = pieces[pi];
            if (p.kind == 1) {
                // The cycle holding tk (after the last one: its following stance).
                while (ci + 1 < p.cycles.size() && tk >= p.cycles[ci].t0 + p.cycles[ci].T) ++ci;
                Cycle c = p.cycles[ci];
                double ph = (tk - c.t0) / c.T;
                if (ph >= 1.0) {  // after the last heel strike: a normal stance of the next cycle
                    c.t0 += c.T;
                    ph = (tk - c.t0) / c.T;
                    c.peak_flex_deg = cfg.standing_flexion_deg;
                }
                rate = cycle_rate(c, ph);
                flex = cycle_flexion(c, std::clamp(ph, 0.0, 1.0), cfg.standing_flexion_deg);
                // Fade in from standing, fade out to standing.
                const double fin = std::clamp((tk - p.t0) / 0.15, 0.0, 1.0);
                const double fout = std::clamp((p.t1 - tk) / (0.15 * cfg.stride_time_s), 0.0, 1.0);
                const double f = std::min(fin, fout);
                rate *= f;
                flex = cfg.standing_flexion_deg + f * (flex - cfg.standing_flexion_deg);
                // Heel impact: damped ringing just after each contact of this piece.
                for (std::size_t j = ci > 0 ? ci - 1 : 0; j <= ci; ++j) {
                    const double s = tk - (p.cycles[j].t0 + p.cycles[j].T);
                    if (s >= 0.0 && s < 0.12)
                        rate -= cfg.impact_deg_s * std::exp(-s / 0.02) * std::sin(2 * std::numbers::pi * 25.0 * s);
                }
            } else if (p.kind == 2) {
                // Pivots: shank-rate humps of alternating sign, knee nearly still.
                const double seg_t = (p.t1 - p.t0) / p.moves;
                const int m = std::min(p.moves - 1, static_cast<int>((tk - p.t0) / seg_t));
                const double u = (tk - p.t0 - m * seg_t) / seg_t;
                rate = cfg.turn_rate_deg_s * (m % 2 ? -0.6 : 1.0) * std::pow(std::sin(std::numbers::pi * u), 2);
                flex = cfg.standing_flexion_deg + 3.0 * std::pow(std::sin(std::numbers::pi * u), 2);
            }
        }
        out.time_s.push_back(tk);
        out.shank_rate_deg_s.push_back(sign * (rate + cfg.rate_noise_deg_s * nd(rng)));
        out.knee_flexion_deg.push_back(flex + cfg.flexion_noise_deg * nd(rng));
    }
    return out;
}

/// Detected vs truth: a truth stride is found when an accepted stride starts and ends within
/// `tol_s` of its heel strikes. Timing errors are over the found strides' events.
struct GaitScore {
    int truth_strides = 0, found = 0, extra = 0, bouts = 0;
    std::vector<double> hs_err_s, to_err_s;  ///< detected - truth [s]
};

inline GaitScore score_gait(const GaitSignal& sig, const GaitSide& side, double tol_s) {
    GaitScore s;
    s.truth_strides = static_cast<int>(sig.strides.size());
    s.bouts = side.bout_count;
    std::vector<bool> used(side.strides.size(), false);
    for (const auto& ts : sig.strides) {
        for (std::size_t i = 0; i < side.strides.size(); ++i) {
            const auto& d = side.strides[i];
            if (used[i] || std::abs(d.start_s - ts.start_s) > tol_s || std::abs(d.end_s - ts.end_s) > tol_s) continue;
            used[i] = true;
            ++s.found;
            s.hs_err_s.push_back(d.start_s - ts.start_s);
            s.hs_err_s.push_back(d.end_s - ts.end_s);
            s.to_err_s.push_back(d.toe_off_s - ts.toe_off_s);
            break;
        }
    }
    for (bool u : used) s.extra += u ? 0 : 1;
    return s;
}

}  // namespace kneeimu::test
