// Gait stage input: the angle stage's output as GaitInput tracks, from memory or from angles.csv.
#include <algorithm>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

GaitInput gait_input(const AlignedSegment& seg, const std::vector<KneeAngleSample>& angles) {
    if (angles.size() != seg.size()) throw Error("gait input", "angles and segment differ in length");
    GaitInput in;
    in.rate_hz = seg.rate_hz;
    in.time_s.reserve(angles.size());
    for (std::size_t k = 0; k < angles.size(); ++k) {
        in.time_s.push_back(seg.time_s(k));
        in.knee_flexion_rad.push_back(angles[k].fused_rad);
        in.shank_rate_rad_s.push_back(angles[k].shank_rate_rad_s);
        in.flags.push_back(angles[k].flags);
    }
    return in;
}

std::vector<GaitInput> gait_inputs(AnglesCsv&& csv) {
    // The file's degrees become radians in place: the trial is held once.
    std::vector<double>& t = csv.time_s;
    std::vector<double>& fl = csv.knee_flexion_deg;
    std::vector<double>& rt = csv.shank_rate_deg_s;
    std::vector<std::uint8_t>& flags = csv.flags;
    if (t.size() < 2) throw Error(csv.path, fmt::format("{} data rows; at least 2 needed", t.size()));
    if (rt.size() != t.size()) throw Error(csv.path, "read without its shank_rate_deg_s column (the gait stage needs it)");
    for (double& x : fl) x *= kRadPerDeg;
    for (double& x : rt) x *= kRadPerDeg;
    double period = 0.0;
    {
        std::vector<double> dt;
        dt.reserve(t.size() - 1);
        for (std::size_t k = 1; k < t.size(); ++k) dt.push_back(t[k] - t[k - 1]);
        std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
        period = dt[dt.size() / 2];
    }
    std::vector<GaitInput> tracks;
    std::size_t a = 0;
    for (std::size_t k = 1; k <= t.size(); ++k) {
        if (k < t.size() && t[k] - t[k - 1] <= 1.5 * period) continue;
        GaitInput in;
        in.rate_hz = 1.0 / period;
        if (a == 0 && k == t.size()) {  // one track (the usual case): no copy of a long trial
            in.time_s = std::move(t);
            in.knee_flexion_rad = std::move(fl);
            in.shank_rate_rad_s = std::move(rt);
            in.flags = std::move(flags);
            tracks.push_back(std::move(in));
            break;
        }
        in.time_s.assign(t.begin() + static_cast<std::ptrdiff_t>(a), t.begin() + static_cast<std::ptrdiff_t>(k));
        in.knee_flexion_rad.assign(fl.begin() + static_cast<std::ptrdiff_t>(a), fl.begin() + static_cast<std::ptrdiff_t>(k));
        in.shank_rate_rad_s.assign(rt.begin() + static_cast<std::ptrdiff_t>(a), rt.begin() + static_cast<std::ptrdiff_t>(k));
        in.flags.assign(flags.begin() + static_cast<std::ptrdiff_t>(a), flags.begin() + static_cast<std::ptrdiff_t>(k));
        if (in.size() >= 2) tracks.push_back(std::move(in));
        a = k;
    }
    return tracks;
}

}  // namespace kneeimu
