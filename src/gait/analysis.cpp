// Gait stage, batch: events of a whole trial, strides and their knee-angle parameters, sit-to-stand
// repetitions, the walk's trend over time (definitions: docs/gait.md).
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/gait_parameters.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Knee flexion at time t by linear interpolation [deg].
double flexion_at_deg(const GaitInput& in, double t) {
    const auto& ts = in.time_s;
    if (t <= ts.front()) return in.knee_flexion_rad.front() * kDegPerRad;
    if (t >= ts.back()) return in.knee_flexion_rad.back() * kDegPerRad;
    const auto it = std::upper_bound(ts.begin(), ts.end(), t);
    const std::size_t k = static_cast<std::size_t>(it - ts.begin());
    const double a = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
    return ((1.0 - a) * in.knee_flexion_rad[k - 1] + a * in.knee_flexion_rad[k]) * kDegPerRad;
}

// Indices of the samples with time in [a, b].
std::pair<std::size_t, std::size_t> index_range(const GaitInput& in, double a, double b) {
    const auto lo = std::lower_bound(in.time_s.begin(), in.time_s.end(), a) - in.time_s.begin();
    const auto hi = std::upper_bound(in.time_s.begin(), in.time_s.end(), b) - in.time_s.begin();
    return {static_cast<std::size_t>(lo), static_cast<std::size_t>(hi)};
}

MeanSd mean_sd(const std::vector<double>& v) {
    MeanSd m;
    if (v.empty()) return {kNaN, kNaN};
    double s = 0;
    for (double x : v) s += x;
    m.mean = s / static_cast<double>(v.size());
    if (v.size() > 1) {
        double ss = 0;
        for (double x : v) ss += (x - m.mean) * (x - m.mean);
        m.sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
    }
    return m;
}

struct SwingEvents {
    std::optional<GaitEvent> to, ms, hs;
};

// Fills a stride's knee-angle parameters from the track.
void stride_angles(const GaitInput& in, const GaitParams& p, Stride& s) {
    s.curve_deg = normalised_curve_deg(in, s.start_s, s.end_s);
    s.flexion_initial_contact_deg = flexion_at_deg(in, s.start_s);
    s.flexion_toe_off_deg = flexion_at_deg(in, s.toe_off_s);
    auto [a, b] = index_range(in, s.start_s, s.end_s);
    double mx = -1e9, mn = 1e9;
    for (std::size_t k = a; k < b; ++k) {
        mx = std::max(mx, in.knee_flexion_rad[k] * kDegPerRad);
        mn = std::min(mn, in.knee_flexion_rad[k] * kDegPerRad);
    }
    s.range_of_motion_deg = mx - mn;
    // Loading response: max in the first loading_response_percent of the stride.
    const double lr_end = s.start_s + 0.01 * p.loading_response_percent * s.stride_time_s;
    auto [la, lb] = index_range(in, s.start_s, lr_end);
    double lr = s.flexion_initial_contact_deg, lr_t = s.start_s;
    for (std::size_t k = la; k < lb; ++k)
        if (in.knee_flexion_rad[k] * kDegPerRad > lr) lr = in.knee_flexion_rad[k] * kDegPerRad, lr_t = in.time_s[k];
    s.loading_response_peak_deg = lr;
    // Stance minimum: from the loading peak to toe-off.
    auto [sa, sb] = index_range(in, lr_t, s.toe_off_s);
    double smin = std::min(lr, s.flexion_toe_off_deg);
    for (std::size_t k = sa; k < sb; ++k) smin = std::min(smin, in.knee_flexion_rad[k] * kDegPerRad);
    s.stance_min_flexion_deg = smin;
    // Peak swing flexion: toe-off to the end.
    auto [wa, wb] = index_range(in, s.toe_off_s, s.end_s);
    double pk = s.flexion_toe_off_deg, pk_t = s.toe_off_s;
    for (std::size_t k = wa; k < wb; ++k)
        if (in.knee_flexion_rad[k] * kDegPerRad > pk) pk = in.knee_flexion_rad[k] * kDegPerRad, pk_t = in.time_s[k];
    s.peak_swing_flexion_deg = pk;
    s.peak_swing_time_percent = 100.0 * (pk_t - s.start_s) / s.stride_time_s;
    // Loaded window of the descent rule: mean of the normalised curve's points in it.
    const auto i0 = static_cast<std::size_t>(std::clamp(std::lround(p.stair_descent_window_start_percent), 0L, 100L));
    const auto i1 = static_cast<std::size_t>(std::clamp(std::lround(p.stair_descent_window_end_percent), 0L, 100L));
    double sum = 0;
    for (std::size_t i = i0; i <= std::max(i0, i1); ++i) sum += s.curve_deg[i];
    s.loaded_window_flexion_deg = sum / static_cast<double>(std::max(i0, i1) - i0 + 1);
    s.activity = classify_stride(s, p);
}

// Stair bouts of the strides [first, strides.size()) of one track: runs of consecutive strides
// (each starting at the heel strike ending the previous one, same walking bout) of one stair
// activity.
void find_stair_bouts(const GaitInput& in, const GaitParams& p, const std::vector<Stride>& strides, std::size_t first,
                      std::vector<StairBout>& out) {
    std::size_t a = first;
    while (a < strides.size()) {
        std::size_t b = a + 1;
        while (b < strides.size() && strides[b].activity == strides[a].activity && strides[b].bout == strides[a].bout &&
               strides[b].start_s == strides[b - 1].end_s)
            ++b;
        const int n = static_cast<int>(b - a);
        if (strides[a].activity != StrideActivity::Level && n >= p.min_stair_bout_strides) {
            StairBout sb;
            sb.type = strides[a].activity;
            sb.bout = strides[a].bout;
            sb.start_s = strides[a].start_s;
            sb.end_s = strides[b - 1].end_s;
            sb.stride_count = n;
            auto [ia, ib] = index_range(in, sb.start_s, sb.end_s);
            sb.peak_flexion_deg = std::max(flexion_at_deg(in, sb.start_s), flexion_at_deg(in, sb.end_s));
            for (std::size_t k = ia; k < ib; ++k) sb.peak_flexion_deg = std::max(sb.peak_flexion_deg, in.knee_flexion_rad[k] * kDegPerRad);
            std::vector<double> pk;
            for (std::size_t i = a; i < b; ++i) pk.push_back(strides[i].peak_swing_flexion_deg);
            sb.peak_swing_flexion_deg = mean_sd(pk);
            out.push_back(sb);
        }
        a = b;
    }
}

AnglesIdentity angles_identity(const std::vector<GaitInput>& tracks) {
    AnglesIdentity id;
    double sum_rad = 0.0;
    for (const auto& in : tracks) {
        id.samples += in.size();
        for (double x : in.knee_flexion_rad) sum_rad += x;
    }
    id.start_s = tracks.front().time_s.front();
    id.end_s = tracks.back().time_s.back();
    id.mean_flexion_deg = sum_rad / static_cast<double>(id.samples) * kDegPerRad;
    return id;
}

// Six-minute-walk style trend: windows of window_s from the first level stride, each with the
// strides starting in it.
std::vector<WalkWindow> walk_over_time(const std::vector<const Stride*>& level, double window_s) {
    std::vector<WalkWindow> out;
    const double t0 = level.front()->start_s, w = window_s;
    const double t_end = level.back()->start_s;
    std::vector<const Stride*> by_start = level;
    std::stable_sort(by_start.begin(), by_start.end(), [](const Stride* a, const Stride* b) { return a->start_s < b->start_s; });
    for (int i = 0; t0 + i * w <= t_end; ++i) {
        WalkWindow win;
        win.start_s = t0 + i * w;
        win.end_s = win.start_s + w;
        std::vector<double> st, pk;
        // Those starting in the window, by binary search over the strides sorted by start.
        auto first = std::lower_bound(by_start.begin(), by_start.end(), win.start_s,
                                      [](const Stride* s, double t) { return s->start_s < t; });
        for (auto it = first; it != by_start.end() && (*it)->start_s < win.end_s; ++it)
            st.push_back((*it)->stride_time_s), pk.push_back((*it)->peak_swing_flexion_deg);
        win.stride_count = static_cast<int>(st.size());
        win.cadence_steps_per_min = st.empty() ? kNaN : 120.0 / mean_sd(st).mean;
        win.mean_peak_swing_flexion_deg = pk.empty() ? kNaN : mean_sd(pk).mean;
        out.push_back(win);
    }
    return out;
}

// The clinical test figures from the repetitions: the 30-second chair-stand count (stand-ups
// reaching standing within 30 s of the first start) and the five-times sit-to-stand time.
void count_chair_tests(SitToStandResult& res) {
    constexpr double kChairStandTest_s = 30.0;
    const auto& reps = res.repetitions;
    res.chair_stand_30s_count = 0;
    for (const auto& r : reps) res.chair_stand_30s_count += (r.standing_s - reps.front().start_s <= kChairStandTest_s) ? 1 : 0;
    res.five_times_sit_to_stand_s = reps.size() >= 5 && std::isfinite(reps[4].end_s) ? reps[4].end_s - reps[0].start_s : kNaN;
}

// Mean and SD at each of the 101 points of the strides' curves; empty without strides.
void mean_curve(const std::vector<const Stride*>& strides, std::vector<double>& mean, std::vector<double>& sd) {
    mean.clear();
    sd.clear();
    if (strides.empty()) return;
    mean.assign(101, 0.0);
    sd.assign(101, 0.0);
    for (std::size_t i = 0; i <= 100; ++i) {
        std::vector<double> v;
        for (const auto* s : strides) v.push_back(s->curve_deg[i]);
        const MeanSd m = mean_sd(v);
        mean[i] = m.mean;
        sd[i] = m.sd;
    }
}

}  // namespace

StrideActivity classify_stride(const Stride& s, const GaitParams& p) {
    const double ic = s.flexion_initial_contact_deg;
    // Ascent lands flexed on the higher step and extends under load.
    if (ic >= p.stair_ascent_min_contact_deg && s.stance_min_flexion_deg <= ic - p.stair_ascent_min_extension_deg)
        return StrideActivity::StairAscent;
    // Descent lands nearly straight and flexes under load (the body lowers onto the step below).
    if (ic < p.stair_descent_max_contact_deg && s.loaded_window_flexion_deg >= ic + p.stair_descent_min_loaded_flexion_deg)
        return StrideActivity::StairDescent;
    return StrideActivity::Level;
}

std::vector<double> normalised_curve_deg(const GaitInput& in, double start_s, double end_s) {
    std::vector<double> c(101);
    for (int i = 0; i <= 100; ++i) c[static_cast<std::size_t>(i)] = flexion_at_deg(in, start_s + (end_s - start_s) * i / 100.0);
    return c;
}

double symmetry_index_percent(double left, double right) {
    const double m = 0.5 * (left + right);
    return m == 0.0 ? kNaN : 100.0 * (left - right) / m;
}

SwingPolarity resolve_swing_polarity(const GaitInput& in, const GaitParams& params) {
    // Walking repeats its mid-swing peak every stride; a fast knee bend, a kick or a calibration
    // movement is a few peaks, and took the trial's sign when the largest excursion decided it
    // (every stride then wrong, as stair descents). So: the median of each sign's broad peaks (the
    // rate averaged over 0.2 s, an impact spike is narrow; each the largest within
    // +-peak_half_window_s, at least min_swing_peak_deg_s), and negative only where its peaks are
    // clearly the larger: kneeimu's convention makes the swing positive for either leg.
    constexpr double kHalfWindow_s = 0.1;
    constexpr double kNegativeMargin = 1.25;  // negative peaks' median over positive's [-]
    const std::size_t h = std::max<std::size_t>(1, static_cast<std::size_t>(std::round(kHalfWindow_s * in.rate_hz)));
    const auto& r = in.shank_rate_rad_s;
    const std::size_t n = r.size();
    std::vector<double> avg(n);
    double s = 0;
    std::size_t m = 0;
    for (std::size_t k = 0; k < n + h; ++k) {  // centred moving average, truncated at the ends
        if (k < n) s += r[k], ++m;
        if (k >= 2 * h + 1 && k - 2 * h - 1 < n) s -= r[k - 2 * h - 1], --m;
        if (k >= h) avg[k - h] = s / static_cast<double>(m);
    }
    const std::size_t half = std::max<std::size_t>(1, static_cast<std::size_t>(std::round(params.peak_half_window_s * in.rate_hz)));
    const double floor = params.min_swing_peak_deg_s / kDegPerRad;
    auto median_peak = [&](double sign, std::size_t& count) {
        std::vector<double> peaks;
        for (std::size_t k = 0; k < n; ++k) {
            const double v = sign * avg[k];
            if (v < floor) continue;
            bool peak = true;  // nearest neighbours first: most samples fail at once
            for (std::size_t d = 1; d <= half && peak; ++d)
                peak = !(k + d < n && sign * avg[k + d] > v) && !(k >= d && sign * avg[k - d] >= v);
            if (peak) peaks.push_back(v);
        }
        count = peaks.size();
        if (peaks.empty()) return 0.0;
        auto mid = peaks.begin() + static_cast<std::ptrdiff_t>(peaks.size() / 2);
        std::nth_element(peaks.begin(), mid, peaks.end());
        return *mid;
    };
    std::size_t n_pos = 0, n_neg = 0;
    const double pos = median_peak(1.0, n_pos), neg = median_peak(-1.0, n_neg);
    // A walk's worth of peaks (a bout's strides) or the convention: one knee bend in a trial without
    // positive peaks is no walk of the other sign.
    const bool walk_of_negative_peaks = n_neg >= static_cast<std::size_t>(std::max(1, params.min_bout_strides));
    return walk_of_negative_peaks && neg > kNegativeMargin * pos ? SwingPolarity::Negative : SwingPolarity::Positive;
}

std::vector<GaitEvent> detect_gait_events(const GaitInput& in, const GaitParams& params,
                                          std::uint64_t* close_peaks) {
    GaitParams p = params;
    if (p.polarity == SwingPolarity::Auto) p.polarity = resolve_swing_polarity(in, p);
    GaitEventDetector det(in.rate_hz, p);
    std::vector<GaitEvent> out;
    for (std::size_t k = 0; k < in.size(); ++k) {
        auto ev = det.update(in.time_s[k], in.shank_rate_rad_s[k], in.knee_flexion_rad[k]);
        out.insert(out.end(), ev.begin(), ev.end());
    }
    auto ev = det.finish();
    out.insert(out.end(), ev.begin(), ev.end());
    if (close_peaks) *close_peaks = det.close_peaks();
    return out;
}

SitToStandResult detect_sit_to_stand(const GaitInput& in, const SitToStandParams& p,
                                     const std::vector<std::pair<double, double>>& walking) {
    SitToStandResult res;
    const std::size_t n = in.size();
    if (n < 3) return res;
    std::vector<double> f(n), rate(n, 0.0);
    for (std::size_t k = 0; k < n; ++k) f[k] = in.knee_flexion_rad[k] * kDegPerRad;
    // Flexion rate: central difference over +-kRateHalfWindow_s [deg/s].
    constexpr double kRateHalfWindow_s = 0.05;
    const std::size_t h = std::max<std::size_t>(1, static_cast<std::size_t>(std::round(kRateHalfWindow_s * in.rate_hz)));
    for (std::size_t k = 0; k < n; ++k) {
        const std::size_t a = k >= h ? k - h : 0, b = std::min(n - 1, k + h);
        if (b > a) rate[k] = (f[b] - f[a]) / (in.time_s[b] - in.time_s[a]);
    }
    // Walking intervals sorted by start, with the running max of their ends: a binary search per
    // sample instead of a scan of every bout (linear in the trial, however many bouts).
    std::vector<std::pair<double, double>> walk = walking;
    std::sort(walk.begin(), walk.end());
    std::vector<double> end_max(walk.size());
    for (std::size_t i = 0; i < walk.size(); ++i) end_max[i] = std::max(walk[i].second, i ? end_max[i - 1] : -1e300);
    auto walking_at = [&](double t) {
        const auto it = std::upper_bound(walk.begin(), walk.end(), std::pair{t, 1e300});
        if (it == walk.begin()) return false;
        return end_max[static_cast<std::size_t>(it - walk.begin()) - 1] >= t;
    };
    auto back_to_still = [&](std::size_t k) {
        while (k > 0 && std::abs(rate[k]) > p.still_rate_deg_s) --k;
        return k;
    };
    auto fwd_to_still = [&](std::size_t k) {
        while (k + 1 < n && std::abs(rate[k]) > p.still_rate_deg_s) ++k;
        return k;
    };
    enum class State { Unknown, Seated, Standing } state = State::Unknown;
    std::size_t last_seated = 0, last_standing = 0, seated_since = 0;
    SitToStandRep* open = nullptr;
    for (std::size_t k = 0; k < n; ++k) {
        if (f[k] > p.seated_min_flexion_deg) {
            if (state == State::Standing && open) {
                // Sat down again: from the last standing sample to this one.
                open->sit_down_start_s = in.time_s[back_to_still(last_standing)];
                const std::size_t e = fwd_to_still(k);
                open->end_s = in.time_s[e];
                open->duration_s = open->end_s - open->start_s;
                auto [a, b] = index_range(in, open->start_s, open->end_s);
                for (std::size_t i = a; i < b; ++i) open->peak_flexion_deg = std::max(open->peak_flexion_deg, f[i]);
                open = nullptr;
            }
            if (state != State::Seated || k != last_seated + 1) seated_since = k;
            state = State::Seated;
            last_seated = k;
        } else if (f[k] < p.standing_max_flexion_deg) {
            if (state == State::Seated && in.time_s[k] - in.time_s[last_seated] >= p.min_transition_s &&
                in.time_s[last_seated] - in.time_s[seated_since] >= p.min_seated_s &&
                !walking_at(in.time_s[k]) && !walking_at(in.time_s[last_seated])) {
                SitToStandRep r;
                const std::size_t s0 = back_to_still(last_seated);
                r.start_s = in.time_s[s0];
                r.standing_s = in.time_s[fwd_to_still(k)];
                r.stand_up_duration_s = r.standing_s - r.start_s;
                r.end_s = r.duration_s = r.sit_down_start_s = kNaN;
                r.peak_flexion_deg = -1e9;
                r.standing_flexion_deg = f[k];
                auto [a, b] = index_range(in, r.start_s, r.standing_s);
                for (std::size_t i = a; i < b; ++i) r.peak_flexion_deg = std::max(r.peak_flexion_deg, f[i]);
                res.repetitions.push_back(r);
                open = &res.repetitions.back();
            }
            state = State::Standing;
            last_standing = k;
            if (open) open->standing_flexion_deg = std::min(open->standing_flexion_deg, f[k]);
        }
    }
    count_chair_tests(res);
    return res;
}

namespace {

// Walking, for the sit-to-stand search: from this long before a bout's first mid-swing to this
// long after its last [s] (a stand-up is not taken from the first or last step of a walk).
constexpr double kWalkingMargin_s = 0.5;

// The events of one track by bout (numbered from bout_offset) and swing; each appended to `all`.
std::map<int, std::map<int, SwingEvents>> group_by_swing(const std::vector<GaitEvent>& events, int bout_offset,
                                                         std::vector<GaitEvent>& all) {
    std::map<int, std::map<int, SwingEvents>> bouts;
    for (const auto& e : events) {
        GaitEvent g = e;
        g.bout += bout_offset;
        all.push_back(g);
        auto& sw = bouts[g.bout][g.swing];
        if (g.type == GaitEventType::ToeOff) sw.to = g;
        else if (g.type == GaitEventType::MidSwing) sw.ms = g;
        else sw.hs = g;
    }
    return bouts;
}

// Why the stride from the heel strike of swing `start_swing` to that of swing `i` (toe-off from
// `mid`) is not accepted; fills its stance and swing times when it is.
std::optional<ExclusionReason> judge_stride(Stride& s, const std::map<int, SwingEvents>& swings, int start_swing, int i,
                                            const SwingEvents& mid, const GaitParams& p) {
    // A skipped swing number is a bridged missing swing (the detector saw the stride timing go
    // on without one); a swing without a heel strike is the other.
    if (i != start_swing + 1)
        return swings.count(i - 1) ? ExclusionReason::MissingHeelStrike : ExclusionReason::MissingSwing;
    if (s.stride_time_s < p.min_stride_s) return ExclusionReason::StrideTimeTooShort;
    if (s.stride_time_s > p.max_stride_s) return ExclusionReason::StrideTimeTooLong;
    if (!mid.to || !(s.toe_off_s > s.start_s && s.toe_off_s < s.end_s)) return ExclusionReason::MissingToeOff;
    s.stance_time_s = s.toe_off_s - s.start_s;
    s.swing_time_s = s.end_s - s.toe_off_s;
    s.stance_percent = kPercent * s.stance_time_s / s.stride_time_s;
    s.swing_percent = kPercent - s.stance_percent;
    if (s.stance_percent < p.min_stance_percent || s.stance_percent > p.max_stance_percent)
        return ExclusionReason::StancePercentOutOfRange;
    return std::nullopt;
}

// The strides of one walking bout, heel strike to the next heel strike: accepted ones (with
// their knee-angle parameters) to side.strides, the others to side.excluded.
void segment_strides(const GaitInput& in, const GaitParams& p, int bout, const std::map<int, SwingEvents>& swings,
                     GaitSide& side) {
    std::optional<GaitEvent> start;
    int start_swing = -1;
    for (const auto& [i, sw] : swings) {
        if (!sw.hs) continue;
        if (start) {
            Stride s;
            s.bout = bout;
            s.start_s = start->time_s;
            s.end_s = sw.hs->time_s;
            s.stride_time_s = s.end_s - s.start_s;
            s.toe_off_s = sw.to ? sw.to->time_s : kNaN;
            if (const auto reason = judge_stride(s, swings, start_swing, i, sw, p)) {
                side.excluded.push_back({bout, s.start_s, s.end_s, *reason});
            } else {
                stride_angles(in, p, s);
                side.strides.push_back(std::move(s));
            }
        }
        start = sw.hs;
        start_swing = i;
    }
}

// The clinical gait numbers over level strides only (stairs change every one of them); the
// stair strides by activity; the walk's trend over time.
void summarise_strides(const GaitParams& p, GaitSide& side) {
    std::vector<const Stride*> level, ascent, descent;
    for (const auto& s : side.strides)
        (s.activity == StrideActivity::StairAscent ? ascent : s.activity == StrideActivity::StairDescent ? descent : level)
            .push_back(&s);
    side.level_stride_count = static_cast<int>(level.size());
    auto collect = [](const std::vector<const Stride*>& v, double Stride::*member) {
        std::vector<double> x;
        for (const auto* s : v) x.push_back(s->*member);
        return mean_sd(x);
    };
    for (const auto& g : kGaitParameters) side.*g.summary = collect(level, g.stride);
    side.cadence_steps_per_min = level.empty() ? kNaN : 2.0 * 60.0 / side.stride_time_s.mean;
    mean_curve(level, side.mean_curve_deg, side.sd_curve_deg);
    for (auto [sum, v] : {std::pair{&side.stair_ascent, &ascent}, std::pair{&side.stair_descent, &descent}}) {
        sum->stride_count = static_cast<int>(v->size());
        sum->stride_time_s = collect(*v, &Stride::stride_time_s);
        sum->flexion_initial_contact_deg = collect(*v, &Stride::flexion_initial_contact_deg);
        sum->peak_swing_flexion_deg = collect(*v, &Stride::peak_swing_flexion_deg);
        sum->range_of_motion_deg = collect(*v, &Stride::range_of_motion_deg);
        mean_curve(*v, sum->mean_curve_deg, sum->sd_curve_deg);
    }
    if (!level.empty()) side.walk_over_time = walk_over_time(level, p.trend_window_s);
}

}  // namespace

GaitSide analyse_gait(const std::vector<GaitInput>& tracks, const GaitParams& params, const SitToStandParams& sts) {
    GaitSide side;
    if (tracks.empty()) throw Error("gait", "no samples");
    GaitParams p = params;
    if (p.polarity == SwingPolarity::Auto) {
        // One polarity for the trial: from its longest track.
        const auto& longest = *std::max_element(tracks.begin(), tracks.end(),
                                                [](const auto& a, const auto& b) { return a.size() < b.size(); });
        p.polarity = resolve_swing_polarity(longest, p);
    }
    side.polarity = p.polarity;
    side.angles = angles_identity(tracks);
    int bout_offset = 0;
    for (const auto& in : tracks) {
        const std::size_t first_stride = side.strides.size();
        std::uint64_t close = 0;
        const auto bouts = group_by_swing(detect_gait_events(in, p, &close), bout_offset, side.events);
        side.close_swing_peaks += static_cast<int>(close);
        std::vector<std::pair<double, double>> walking;
        for (const auto& [b, swings] : bouts) {
            walking.emplace_back(swings.begin()->second.ms->time_s - kWalkingMargin_s,
                                 swings.rbegin()->second.ms->time_s + kWalkingMargin_s);
            segment_strides(in, p, b, swings, side);
        }
        find_stair_bouts(in, p, side.strides, first_stride, side.stair_bouts);
        const int bouts_here = bouts.empty() ? 0 : bouts.rbegin()->first - bout_offset + 1;
        side.bout_count += bouts_here;
        bout_offset += bouts_here;
        // Sit-to-stand repetitions outside walking.
        auto sr = detect_sit_to_stand(in, sts, walking);
        side.sit_to_stand.repetitions.insert(side.sit_to_stand.repetitions.end(), sr.repetitions.begin(),
                                             sr.repetitions.end());
    }
    count_chair_tests(side.sit_to_stand);
    summarise_strides(p, side);
    return side;
}

}  // namespace kneeimu
