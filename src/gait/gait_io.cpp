// Gait stage outputs: gait.json and the strides CSV (their reader: gait_json_load.cpp).
#include <map>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "gait/gait_json.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/gait_files.hpp"
#include "kneeimu/gait_parameters.hpp"
#include "util/atomic_write.hpp"

namespace kneeimu {
namespace {

using nlohmann::ordered_json;

ordered_json ms(const MeanSd& m) { return {{"mean", m.mean}, {"sd", m.sd}}; }

ordered_json stride_json(const Stride& st) {
    ordered_json j = {{"bout", st.bout},
                      {"start_s", st.start_s},
                      {"end_s", st.end_s},
                      {"stride_time_s", st.stride_time_s},
                      {"toe_off_s", st.toe_off_s},
                      {"stance_time_s", st.stance_time_s},
                      {"swing_time_s", st.swing_time_s}};
    for (const auto& p : kGaitParameters)
        if (p.stride != &Stride::stride_time_s) j[p.name] = st.*p.stride;  // stride_time_s is first, above
    j["loaded_window_flexion_deg"] = st.loaded_window_flexion_deg;
    j["activity"] = to_string(st.activity);
    return j;
}

ordered_json side_json(const GaitSide& s, const GaitParams& p) {
    ordered_json j;
    j["source"] = s.source;
    j["side"] = s.side ? ordered_json(std::string(to_string(*s.side))) : ordered_json(nullptr);
    j["angles"] = {{"samples", s.angles.samples},
                   {"start_s", s.angles.start_s},
                   {"end_s", s.angles.end_s},
                   {"mean_knee_flexion_deg", s.angles.mean_flexion_deg}};
    j["swing_polarity"] = to_string(s.polarity);
    j["bout_count"] = s.bout_count;
    j["close_swing_peaks"] = s.close_swing_peaks;
    j["stride_count"] = s.strides.size();
    j["excluded_stride_count"] = s.excluded.size();
    j["cadence_steps_per_min"] = s.cadence_steps_per_min;
    for (const auto& g : kGaitParameters) j[g.name] = ms(s.*g.summary);
    ordered_json strides = ordered_json::array();
    for (const auto& st : s.strides) strides.push_back(stride_json(st));
    j["strides"] = strides;
    ordered_json ex = ordered_json::array();
    std::map<std::string, int> by_reason;  // by name: the file's order is alphabetical
    for (const auto& e : s.excluded) {
        ex.push_back({{"bout", e.bout}, {"start_s", e.start_s}, {"end_s", e.end_s}, {"reason", to_string(e.reason)}});
        ++by_reason[to_string(e.reason)];
    }
    j["excluded_strides"] = ex;
    j["excluded_by_reason"] = ordered_json::object();
    for (const auto& [r, n] : by_reason) j["excluded_by_reason"][r] = n;
    std::vector<double> pct(101);
    for (int i = 0; i <= 100; ++i) pct[static_cast<std::size_t>(i)] = i;
    j["cycle_percent"] = pct;
    j["mean_curve_deg"] = s.mean_curve_deg;
    j["sd_curve_deg"] = s.sd_curve_deg;
    ordered_json ev = ordered_json::array();
    for (const auto& e : s.events) ev.push_back({{"type", to_string(e.type)}, {"time_s", e.time_s}, {"bout", e.bout}});
    j["events"] = ev;
    // Clinical tests.
    ordered_json sts;
    const auto& r = s.sit_to_stand;
    sts["repetition_count"] = r.repetitions.size();
    sts["chair_stand_30s_count"] = r.chair_stand_30s_count;
    sts["five_times_sit_to_stand_s"] = r.five_times_sit_to_stand_s;
    ordered_json reps = ordered_json::array();
    for (const auto& x : r.repetitions) {
        ordered_json rep;
        for (const auto& f : detail::kRepetitionFields) rep[f.name] = x.*f.value;
        reps.push_back(rep);
    }
    sts["repetitions"] = reps;
    j["sit_to_stand"] = sts;
    ordered_json wot;
    wot["window_s"] = p.trend_window_s;
    ordered_json wins = ordered_json::array();
    for (const auto& w : s.walk_over_time)
        wins.push_back({{"start_s", w.start_s},
                        {"end_s", w.end_s},
                        {"stride_count", w.stride_count},
                        {"cadence_steps_per_min", w.cadence_steps_per_min},
                        {"mean_peak_swing_flexion_deg", w.mean_peak_swing_flexion_deg}});
    wot["windows"] = wins;
    j["walk_over_time"] = wot;
    // Stairs: per-activity counts and summaries, and the bouts.
    j["stride_count_by_activity"] = {{"level", s.level_stride_count},
                                     {"stair_ascent", s.stair_ascent.stride_count},
                                     {"stair_descent", s.stair_descent.stride_count}};
    ordered_json acts;
    for (const auto& [name, a] : {std::pair{"stair_ascent", &s.stair_ascent}, std::pair{"stair_descent", &s.stair_descent}}) {
        ordered_json& act = acts[name];
        act["stride_count"] = a->stride_count;
        for (const auto& f : detail::kActivityFields) act[f.name] = ms((*a).*f.value);
        act["mean_curve_deg"] = a->mean_curve_deg;
        act["sd_curve_deg"] = a->sd_curve_deg;
    }
    j["stair_activities"] = acts;
    ordered_json bouts = ordered_json::array();
    for (const auto& b : s.stair_bouts)
        bouts.push_back({{"type", to_string(b.type)},
                         {"bout", b.bout},
                         {"start_s", b.start_s},
                         {"end_s", b.end_s},
                         {"duration_s", b.end_s - b.start_s},
                         {"stride_count", b.stride_count},
                         {"peak_flexion_deg", b.peak_flexion_deg},
                         {"peak_swing_flexion_deg", ms(b.peak_swing_flexion_deg)}});
    j["stair_bouts"] = bouts;
    return j;
}

ordered_json gait_document(const GaitSide& side, const GaitSide* right, const GaitParams& p) {
    ordered_json j;
    j["kneeimu_gait_version"] = 1;
    ordered_json& params = j["parameters"];
    for (const auto& s : detail::kGaitSettings) {
        if (s.real) params[s.name] = p.*s.real;
        else if (s.whole) params[s.name] = p.*s.whole;
        else params[s.name] = to_string(p.heel_strike_rule);
    }
    const ordered_json primary = side_json(side, p);
    for (const auto& [k, v] : primary.items()) j[k] = v;
    if (right) {
        j["right"] = side_json(*right, p);
        ordered_json& sym = j["symmetry_index_percent"];
        for (const auto& g : kGaitParameters)
            if (g.symmetry) sym[g.symmetry] = symmetry_index_percent((side.*g.summary).mean, ((*right).*g.summary).mean);
    }
    return j;
}

}  // namespace

detail::OutputFile gait_json_output(const std::string& path, const GaitSide& side, const GaitSide* right,
                                    const GaitParams& p) {
    auto text = std::make_shared<std::string>(gait_document(side, right, p).dump(2) + "\n");
    return {path, [text](std::ostream& out) { out << *text; }};
}

void write_gait_json(const std::string& path, const GaitSide& side, const GaitSide* right, const GaitParams& p) {
    detail::write_all_atomically({gait_json_output(path, side, right, p)});
}

void write_gait_strides_csv(const std::string& path, const GaitSide& side, const GaitSide* right) {
    detail::write_all_atomically({gait_strides_output(path, side, right)});
}

detail::OutputFile gait_strides_output(const std::string& path, const GaitSide& side, const GaitSide* right) {
    return {path, [&side, right](std::ostream& out) {
        // Columns: the parameters of the table, toe_off_s after stride_time_s (the first).
        std::string header = "side,bout,start_s,end_s";
        for (const auto& g : kGaitParameters) {
            header += fmt::format(",{}", g.name);
            if (g.stride == &Stride::stride_time_s) header += ",toe_off_s";
        }
        out << header << ",excluded_reason,activity\n";
        auto rows = [&](const GaitSide& s, const std::string& name) {
            std::string line;
            for (const auto& st : s.strides) {
                line = fmt::format("{},{},{:.4f},{:.4f}", name, st.bout, st.start_s, st.end_s);
                for (const auto& g : kGaitParameters) {
                    fmt::format_to(std::back_inserter(line), ",{:.{}f}", st.*g.stride, g.csv_decimals);
                    if (g.stride == &Stride::stride_time_s) fmt::format_to(std::back_inserter(line), ",{:.4f}", st.toe_off_s);
                }
                out << line << ",," << to_string(st.activity) << "\n";
            }
            // Excluded: their times and the reason; no parameters (empty fields).
            const std::string empty(kGaitParameterCount, ',');
            for (const auto& e : s.excluded)
                out << fmt::format("{},{},{:.4f},{:.4f},{:.4f}{},{},\n", name, e.bout, e.start_s, e.end_s, e.end_s - e.start_s,
                                   empty, to_string(e.reason));
        };
        // The leg's word; empty (unknown) for one leg of no given side.
        auto name = [](const GaitSide& s) { return s.side ? std::string(to_string(*s.side)) : std::string(); };
        rows(side, name(side));
        if (right) rows(*right, name(*right));
    }};
}

}  // namespace kneeimu
