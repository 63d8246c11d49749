// Report stage: the gait sections of the page (gait cycle, parameters, stair bouts, strides and
// exclusions, sit-to-stand, walk over time), from gait.json as load_gait_json read it.
#include <algorithm>
#include <cmath>
#include <tuple>

#include <fmt/format.h>

#include "html_model.hpp"
#include "kneeimu/gait_parameters.hpp"

namespace kneeimu::detail {
namespace {

const char* side_title(const SideView& s) { return s.name.empty() ? "" : (s.name == "left" ? " (left)" : " (right)"); }
const char* knee_title(const SideView& s) { return s.name == "left" ? "Left" : "Right"; }

std::string reason_in_words(ExclusionReason r, const GaitParams& p) {
    switch (r) {
    case ExclusionReason::StrideTimeTooShort: return fmt::format("stride shorter than {} s", fixed_or_dash(p.min_stride_s, 2));
    case ExclusionReason::StrideTimeTooLong: return fmt::format("stride longer than {} s", fixed_or_dash(p.max_stride_s, 2));
    case ExclusionReason::MissingToeOff: return "no toe-off found in the stride";
    case ExclusionReason::MissingHeelStrike: return "a swing without a heel strike";
    case ExclusionReason::MissingSwing: return "no swing seen where the stride timing expects one (bridged)";
    case ExclusionReason::StancePercentOutOfRange:
        return fmt::format("stance outside {}\xE2\x80\x93{} % of the stride", fixed_or_dash(p.min_stance_percent, 0),
                           fixed_or_dash(p.max_stance_percent, 0));
    }
    return to_string(r);
}

void cycle_figures(std::string& o, const std::vector<SideView>& sides) {
    html_to(o, R"HTML(<section id="gait"><h2>Gait</h2>
<p>Knee flexion over the gait cycle (heel strike to the next heel strike of the same leg, 0&#8211;100 %): the mean of the
accepted strides with its &#177; 1 SD band, each stride faint behind it, and the approximate range of healthy adults (grey).</p>
<div class="pair">
)HTML");
    for (const auto& s : sides) {
        const std::string id = s.name.empty() ? "knee" : s.name;
        html_to(o, R"HTML(<figure style="margin:0"><h3>{}</h3>
<div class="controls"><label><input type="checkbox" id="strides-toggle-{}" checked> each stride</label> Drag to zoom, double-click to reset.</div>
<div class="chart" id="chart-cycle-{}" data-chart="cycle"></div>
<figcaption>{} accepted strides, {} excluded.</figcaption></figure>
)HTML",
                s.heading, id, id, s.side->strides.size(),
                s.side->excluded.size());
    }
    html_to(o, "</div>\n<p class=\"note\" id=\"normative-source\">Grey band: {}</p>\n", kNormativeSource);
}

void parameter_table(std::string& o, const GaitResult& g, const std::vector<SideView>& sides) {
    const bool two = sides.size() == 2;
    html_to(o, "<h3>Parameters</h3>\n<table class=\"params\"><tr><th>parameter</th><th>unit</th>");
    for (const auto& s : sides) {
        const std::string n = s.name.empty() ? "" : (s.name == "left" ? "left " : "right ");
        html_to(o, "<th>{}mean</th><th>{}SD</th>", n, n);
    }
    if (two) html_to(o, "<th>symmetry index [%]</th>");
    html_to(o, "<th>healthy adults (approx.)</th></tr>\n");
    auto count_row = [&](const char* key, const char* label, const char* unit, auto count) {
        html_to(o, "<tr><td>{}</td><td>{}</td>", label, unit);
        for (const auto& s : sides) html_to(o, "{}<td></td>", cell(s.prefix + key, count(*s.side), 0));
        if (two) html_to(o, "<td></td>");
        html_to(o, "<td></td></tr>\n");
    };
    count_row("stride_count", "Accepted strides", "strides", [](const GaitSide& s) { return s.strides.size(); });
    count_row("excluded_stride_count", "Excluded strides", "strides", [](const GaitSide& s) { return s.excluded.size(); });
    count_row("bout_count", "Walking bouts", "bouts", [](const GaitSide& s) { return s.bout_count; });
    html_to(o, "<tr><td>Cadence</td><td>steps/min</td>");
    for (const auto& s : sides) html_to(o, "{}<td></td>", cell(s.prefix + "cadence_steps_per_min", s.side->cadence_steps_per_min, 1));
    if (two) html_to(o, "<td></td>");
    html_to(o, "<td></td></tr>\n");
    for (const auto& r : kGaitParameters) {
        html_to(o, "<tr><td>{}</td><td>{}</td>", r.label, r.unit);
        for (const auto& s : sides) {
            const MeanSd& m = (*s.side).*r.summary;
            html_to(o, "{}{}", cell(s.prefix + r.name + ".mean", m.mean, r.report_decimals),
                    cell(s.prefix + r.name + ".sd", m.sd, r.report_decimals));
        }
        if (two) {
            if (r.symmetry) {
                const auto it = g.symmetry_index_percent.find(r.symmetry);
                const double v = it == g.symmetry_index_percent.end() ? NAN : it->second;
                html_to(o, "{}", cell(std::string("symmetry_index_percent.") + r.symmetry, v, 1));
            } else {
                html_to(o, "<td></td>");
            }
        }
        html_to(o, "<td>{}</td></tr>\n", r.typical);
    }
    html_to(o, "</table>\n<p class=\"note\">Means and SDs (n&#8722;1) over the accepted level-walking strides "
               "(stair strides are in the stair-bout table), as in gait.json; "
               "definitions in docs/gait.md. Symmetry index = 100 &#183; (L &#8722; R) / (0.5 &#183; (L + R)). "
               "Healthy-adult ranges: the normal pattern in Perry &amp; Burnfield 2010 (see the grey band).</p>\n");
}

void stair_table(std::string& o, const SideView& s) {
    const auto& sb = s.side->stair_bouts;
    if (sb.empty()) return;
    html_to(o, "<h3>Stair bouts{}</h3>\n<table class=\"stairs\"><tr><th>type</th><th>from [s]</th><th>to [s]</th>"
               "<th>strides</th><th>peak flexion [deg]</th><th>peak swing flexion mean [deg]</th><th>SD [deg]</th></tr>\n",
            side_title(s));
    for (std::size_t i = 0; i < sb.size(); ++i) {
        const std::string k = fmt::format("{}stair_bouts.{}.", s.prefix, i);
        const auto& b = sb[i];
        html_to(o, "<tr><td data-key=\"{}type\">{}</td>{}{}{}{}{}{}</tr>\n", k,
                b.type == StrideActivity::StairAscent ? "ascent" : b.type == StrideActivity::StairDescent ? "descent"
                                                                                                         : to_string(b.type),
                cell(k + "start_s", b.start_s, 2), cell(k + "end_s", b.end_s, 2), cell(k + "stride_count", b.stride_count, 0),
                cell(k + "peak_flexion_deg", b.peak_flexion_deg, 1),
                cell(k + "peak_swing_flexion_deg.mean", b.peak_swing_flexion_deg.mean, 1),
                cell(k + "peak_swing_flexion_deg.sd", b.peak_swing_flexion_deg.sd, 1));
    }
    html_to(o, "</table>\n<p class=\"note\">Stair strides from the knee pattern: ascent lands flexed and "
               "extends under load, descent lands nearly straight and flexes under load (rule and thresholds: "
               "docs/gait.md).</p>\n");
}

void stride_tables(std::string& o, const SideView& s, const GaitParams& params) {
    const auto& st = s.side->strides;
    html_to(o, "<details><summary>Each accepted stride{} ({})</summary>\n<table class=\"strides\"><tr><th>#</th><th>bout</th>"
               "<th>start [s]</th><th>stride [s]</th><th>stance [%]</th><th>IC [deg]</th><th>LR peak [deg]</th>"
               "<th>stance min [deg]</th><th>toe-off [deg]</th><th>peak swing [deg]</th><th>ROM [deg]</th><th>activity</th></tr>\n",
            side_title(s), st.size());
    for (std::size_t i = 0; i < st.size(); ++i) {
        const std::string k = fmt::format("{}strides.{}.", s.prefix, i);
        const Stride& x = st[i];
        html_to(o, "<tr><td>{}</td>{}{}{}{}{}{}{}{}{}{}<td>{}</td></tr>\n", i + 1, cell(k + "bout", x.bout, 0),
                cell(k + "start_s", x.start_s, 2), cell(k + "stride_time_s", x.stride_time_s, 3),
                cell(k + "stance_percent", x.stance_percent, 1),
                cell(k + "flexion_initial_contact_deg", x.flexion_initial_contact_deg, 1),
                cell(k + "loading_response_peak_deg", x.loading_response_peak_deg, 1),
                cell(k + "stance_min_flexion_deg", x.stance_min_flexion_deg, 1),
                cell(k + "flexion_toe_off_deg", x.flexion_toe_off_deg, 1),
                cell(k + "peak_swing_flexion_deg", x.peak_swing_flexion_deg, 1),
                cell(k + "range_of_motion_deg", x.range_of_motion_deg, 1), to_string(x.activity));
    }
    html_to(o, "</table></details>\n");
    const auto& ex = s.side->excluded;
    html_to(o, "<h3>Excluded strides{}</h3>\n", side_title(s));
    if (ex.empty()) {
        html_to(o, "<p>None.</p>\n");
        return;
    }
    html_to(o, "<table class=\"excluded\"><tr><th>bout</th><th>from [s]</th><th>to [s]</th><th>why</th></tr>\n");
    for (std::size_t i = 0; i < ex.size(); ++i) {
        const std::string k = fmt::format("{}excluded_strides.{}.", s.prefix, i);
        html_to(o, "<tr>{}{}{}<td data-key=\"{}reason\">{} <span class=\"note\">({})</span></td></tr>\n",
                cell(k + "bout", ex[i].bout, 0), cell(k + "start_s", ex[i].start_s, 2), cell(k + "end_s", ex[i].end_s, 2), k,
                reason_in_words(ex[i].reason, params), to_string(ex[i].reason));
    }
    html_to(o, "</table>\n");
}

}  // namespace

Html cell(const std::string& key, double v, int decimals) {
    // data-value: the number as gait.json has it (the shortest text that reads back; null when undetermined).
    return html(R"(<td class="num" data-key="{}" data-value="{}" data-decimals="{}">{}</td>)", key,
                nlohmann::json(v).dump(), decimals, fixed_or_dash(v, decimals));
}
Html whole_cell(const std::string& key, long long v, int decimals) {
    return html(R"(<td class="num" data-key="{}" data-value="{}" data-decimals="{}">{}</td>)", key, v, decimals,
                decimals == 0 ? fmt::format("{}", v) : fixed_or_dash(static_cast<double>(v), decimals));
}

void gait_section(std::string& o, const GaitResult& g, const std::string& path, const std::vector<SideView>& sides) {
    cycle_figures(o, sides);
    parameter_table(o, g, sides);
    for (const auto& s : sides) stair_table(o, s);
    for (const auto& s : sides) stride_tables(o, s, g.params);
    html_to(o, "<p class=\"note\">Source: {}</p></section>\n", path);
}

bool has_sts(const SideView& s) { return !s.side->sit_to_stand.repetitions.empty(); }
bool has_walk(const SideView& s) { return !s.side->walk_over_time.empty(); }

void sts_section(std::string& o, const std::vector<SideView>& sides) {
    html_to(o, R"HTML(<section id="sit-to-stand"><h2>Sit-to-stand</h2>
<p>Repetitions found from the knee angle alone (seated: flexion above 60&#176;; standing: below 25&#176;); also shaded green in the chart of
knee flexion over time. 30-second chair-stand count: stand-ups reaching standing within 30 s of the first start;
five-times sit-to-stand: from the start of the first to the end of the fifth repetition.</p>
)HTML");
    for (const auto& s : sides) {
        if (!has_sts(s)) continue;
        const auto& r = s.side->sit_to_stand;
        const std::string k0 = s.prefix + "sit_to_stand.";
        if (!s.name.empty()) html_to(o, "<h3>{} knee</h3>\n", knee_title(s));
        html_to(o,
                "<table><tr><td>repetitions</td>{}</tr><tr><td>30-second chair-stand count</td>{}</tr>"
                "<tr><td>five-times sit-to-stand [s]</td>{}</tr></table>\n",
                cell(k0 + "repetition_count", r.repetitions.size(), 0), cell(k0 + "chair_stand_30s_count", r.chair_stand_30s_count, 0),
                cell(k0 + "five_times_sit_to_stand_s", r.five_times_sit_to_stand_s, 2));
        html_to(o, "<table class=\"sts\"><tr><th>#</th><th>start [s]</th><th>standing [s]</th><th>sit-down start [s]</th>"
                   "<th>end [s]</th><th>duration [s]</th><th>stand-up [s]</th><th>peak flexion [deg]</th>"
                   "<th>standing flexion [deg]</th></tr>\n");
        for (std::size_t i = 0; i < r.repetitions.size(); ++i) {
            const std::string k = fmt::format("{}repetitions.{}.", k0, i);
            const SitToStandRep& x = r.repetitions[i];
            html_to(o, "<tr><td>{}</td>", i + 1);
            for (const auto& [f, v, d] :
                 {std::tuple{"start_s", x.start_s, 2}, {"standing_s", x.standing_s, 2}, {"sit_down_start_s", x.sit_down_start_s, 2},
                  {"end_s", x.end_s, 2}, {"duration_s", x.duration_s, 2}, {"stand_up_duration_s", x.stand_up_duration_s, 2},
                  {"peak_flexion_deg", x.peak_flexion_deg, 1}, {"standing_flexion_deg", x.standing_flexion_deg, 1}})
                html_to(o, "{}", cell(k + f, v, d));
            html_to(o, "</tr>\n");
        }
        html_to(o, "</table>\n");
    }
    html_to(o, "</section>\n");
}

void walk_section(std::string& o, const std::vector<SideView>& sides) {
    html_to(o, R"HTML(<section id="walk-over-time"><h2>Walk over time</h2>
<p>Six-minute-walk style trend: cadence and mean peak swing flexion in consecutive windows from the first stride
(strides starting in each window; the last window ends with the trial).</p>
)HTML");
    bool chart = false;
    for (const auto& s : sides) {
        if (!has_walk(s)) continue;
        if (!s.name.empty()) html_to(o, "<h3>{} knee</h3>\n", knee_title(s));
        const auto& w = s.side->walk_over_time;
        if (!chart && w.size() >= 2) {
            html_to(o, "<div class=\"chart\" id=\"chart-walk\" data-chart=\"walk\"></div>\n");
            chart = true;
        }
        html_to(o, "<table class=\"walk\"><tr><th>window [s]</th><th>strides</th><th>cadence [steps/min]</th>"
                   "<th>mean peak swing flexion [deg]</th></tr>\n");
        for (std::size_t i = 0; i < w.size(); ++i) {
            const std::string k = fmt::format("{}walk_over_time.windows.{}.", s.prefix, i);
            // gait.json's windows are window_s long; the last is cut where the trial ends.
            const double end = std::min(w[i].end_s, s.trial_end_s);
            html_to(o, "<tr><td>{} \xE2\x80\x93 {}{}</td>{}{}{}</tr>\n", fixed_or_dash(w[i].start_s, 1), fixed_or_dash(end, 1),
                    end < w[i].end_s ? html(" (trial end; a {} s window)", fixed_or_dash(w[i].end_s - w[i].start_s, 0)) : Html{},
                    cell(k + "stride_count", w[i].stride_count, 0), cell(k + "cadence_steps_per_min", w[i].cadence_steps_per_min, 1),
                    cell(k + "mean_peak_swing_flexion_deg", w[i].mean_peak_swing_flexion_deg, 1));
        }
        html_to(o, "</table>\n");
    }
    html_to(o, "</section>\n");
}

}  // namespace kneeimu::detail
