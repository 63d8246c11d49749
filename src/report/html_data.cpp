// Report stage: what the page and the figures make of the earlier stages' files, and the normative band.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "html_model.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

// Knee flexion of healthy adults over the gait cycle, mean and 1 SD [deg]. Approximate values
// summarised (read off the published curves, not taken from a data table) from Kadaba et al.
// 1990 (40 adults, level walking at self-selected speed; SD about 5-7 deg) and matching the normal
// pattern of Perry & Burnfield: 0-5 deg at initial contact, 15-20 deg loading response, ~0-5 deg in
// terminal stance, 35-40 deg at toe-off, peak 60-65 deg at 70-75 % of the cycle.
const NormativePoint kNormativeKnee[] = {
    {0, 4, 5},   {5, 11, 5},  {12, 18, 5}, {20, 15, 5}, {30, 9, 5},  {40, 5, 5},
    {50, 9, 5},  {60, 37, 6}, {65, 50, 6}, {72, 62, 6}, {80, 55, 7}, {87, 37, 7},
    {93, 17, 6}, {100, 4, 5},
};
const std::size_t kNormativeKneeCount = sizeof(kNormativeKnee) / sizeof(kNormativeKnee[0]);
const char* const kNormativeSource =
    "Approximate normative band (healthy adults, level walking, mean \xC2\xB1 1 SD), summarised from "
    "the published knee flexion curves of Kadaba MP, Ramakrishnan HK, Wootten ME. Measurement of lower "
    "extremity kinematics during level walking. J Orthop Res 1990;8(3):383-392, and the normal pattern "
    "in Perry J, Burnfield JM. Gait Analysis: Normal and Pathological Function, 2nd ed. SLACK 2010 "
    "(0-5\xC2\xB0 at initial contact, 15-20\xC2\xB0 loading response, about 0-5\xC2\xB0 in terminal "
    "stance, 35-40\xC2\xB0 at toe-off, peak 60-65\xC2\xB0 at 70-75 % of the cycle). Values at 14 points "
    "of the cycle, linearly interpolated; for orientation, not a reference data set.";

NormativePoint normative_at(double percent) {
    const NormativePoint* p = kNormativeKnee;
    const std::size_t n = kNormativeKneeCount;
    if (percent <= p[0].percent) return {percent, p[0].mean_deg, p[0].sd_deg};
    for (std::size_t i = 1; i < n; ++i) {
        if (percent <= p[i].percent) {
            const double a = (percent - p[i - 1].percent) / (p[i].percent - p[i - 1].percent);
            return {percent, p[i - 1].mean_deg + a * (p[i].mean_deg - p[i - 1].mean_deg),
                    p[i - 1].sd_deg + a * (p[i].sd_deg - p[i - 1].sd_deg)};
        }
    }
    return {percent, p[n - 1].mean_deg, p[n - 1].sd_deg};
}

namespace detail {

std::vector<Stretch> flagged_stretches(const AngleData& a, std::uint8_t mask) {
    std::vector<Stretch> out;
    for (std::size_t k = 0; k < a.size(); ++k) {
        if (!(a.flags[k] & mask)) continue;
        std::size_t e = k;
        while (e + 1 < a.size() && (a.flags[e + 1] & mask)) ++e;
        out.push_back({a.time_s[k], a.time_s[e], e - k + 1});
        k = e;
    }
    return out;
}

std::vector<std::vector<double>> stride_curves(const AngleData& a, const GaitSide& side) {
    GaitInput in;
    in.time_s = a.time_s;
    in.knee_flexion_rad.reserve(a.size());
    for (double d : a.knee_flexion_deg) in.knee_flexion_rad.push_back(d * kRadPerDeg);
    std::vector<std::vector<double>> out;
    for (const auto& st : side.strides) {
        // The cycle figure is level walking (its mean curve is over level strides); stair strides
        // are summarised in the stair-bout table.
        if (st.activity != StrideActivity::Level) continue;
        if (st.start_s < a.time_s.front() || st.end_s > a.time_s.back()) continue;  // not this angles file
        out.push_back(normalised_curve_deg(in, st.start_s, st.end_s));
    }
    return out;
}

void check_gait_matches(const GaitSide& side, const AngleData& a, const std::string& gait_name, const std::string& leg) {
    const AnglesIdentity& id = side.angles;
    const std::string which = leg.empty() ? "" : " (" + leg + " leg)";
    if (id.samples == 0) {  // a file from before the identity was recorded: its strides must lie in the angles
        for (const auto& st : side.strides)
            if (st.start_s < a.time_s.front() || st.end_s > a.time_s.back())
                throw Error(gait_name, fmt::format("does not belong to {}{}: a stride at {:.2f}-{:.2f} s lies outside its "
                                                   "{:.2f}-{:.2f} s",
                                                   a.path, which, st.start_s, st.end_s, a.time_s.front(), a.time_s.back()));
        return;
    }
    double sum = 0.0;
    for (double x : a.knee_flexion_deg) sum += x;
    const double mean = sum / static_cast<double>(a.size());
    // The same file read twice gives the same numbers; the tolerance covers only rounding
    // (the gait stage sums in radians).
    auto same = [](double x, double y) { return std::abs(x - y) <= 1e-6 * std::max(1.0, std::abs(y)); };
    if (id.samples == a.size() && same(id.start_s, a.time_s.front()) && same(id.end_s, a.time_s.back()) &&
        same(id.mean_flexion_deg, mean))
        return;
    throw Error(gait_name, fmt::format("does not belong to {}{}: the gait analysis read {} samples over {:.2f}-{:.2f} s "
                                       "(mean flexion {:.2f} deg), the angles file has {} samples over {:.2f}-{:.2f} s "
                                       "(mean {:.2f} deg); give the gait.json made from these angles",
                                       a.path, which, id.samples, id.start_s, id.end_s, id.mean_flexion_deg, a.size(),
                                       a.time_s.front(), a.time_s.back(), mean));
}

std::string script_json(const nlohmann::json& j) {
    const std::string d = j.dump();
    std::string o;
    o.reserve(d.size());
    for (char c : d) {
        switch (c) {
            case '<': o += "\\u003c"; break;
            case '>': o += "\\u003e"; break;
            case '&': o += "\\u0026"; break;
            default: o += c;
        }
    }
    return o;
}

}  // namespace detail
}  // namespace kneeimu
