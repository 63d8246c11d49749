// Report stage: the calibration section, from calibration.json as load_calibration read it. The
// verdict is calibrate's own ("good": accepted, "poor": kept with --force); the page adds how close
// each accepted figure came to its limit, so that a badge never looks better than the numbers.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "html_model.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/calibration_limits.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::detail {
namespace {

std::string sources_text(const std::vector<std::string>& sources) {
    std::string s;
    for (const auto& x : sources) s += (s.empty() ? ", from " : ", ") + x;
    return s;
}

}  // namespace

std::vector<CalibrationMargin> calibration_margins(const CalibrationQuality& q) {
    // The limits calibrate refuses beyond (its defaults: calibration.json does not record options).
    const CalibrationOptions defaults;
    std::vector<CalibrationMargin> m;
    for (const CalibrationLimit* l : calibration_limits::all) {
        std::string name(l->name);
        if (!l->unit.empty()) name += fmt::format(" [{}]", l->unit);
        m.push_back({std::move(name), l->value(q), l->limit(defaults), l->upper, l->decimals});
    }
    for (auto& x : m) {
        // Share of the allowance used: value/limit for an upper limit, limit/value for a lower one.
        x.used = x.upper ? x.value / x.limit : x.limit / x.value;
        x.state = !std::isfinite(x.used) || x.used > 1.0 ? MarginState::Beyond
                  : x.used > kNearLimitShare          ? MarginState::Near
                                                      : MarginState::Clear;
    }
    return m;
}

void calibration_section(std::string& o, const Calibration& c, const std::string& path) {
    const auto& q = c.quality;
    const bool good = q.verdict == CalibrationVerdict::Good;
    const auto margins = calibration_margins(q);
    std::vector<const CalibrationMargin*> near;
    for (const auto& m : margins)
        if (m.state != MarginState::Clear) near.push_back(&m);
    const bool clear = good && near.empty();
    auto vec = [](const Eigen::Vector3d& v, int d) { return fmt::format("({}, {}, {})", fixed_or_dash(v.x(), d), fixed_or_dash(v.y(), d), fixed_or_dash(v.z(), d)); };
    // data-value: the verdict as calibration.json (and calibrate) has it; the badge's words add the margin.
    html_to(o, R"HTML(<section id="calibration"><h2>Calibration</h2>
<p>Quality verdict: <span class="verdict {}" data-key="calibration.quality.verdict" data-value="{}">{}</span></p>
<p>{}</p>
)HTML",
            clear ? "good" : good ? "marginal" : "poor", to_string(q.verdict),
            clear ? "good" : good ? "good, near a limit" : "poor",
            clear ? markup("<b>Good</b>: the joint axes and positions are well determined by the calibration motion: every quality "
                           "figure is well within the limits kneeimu accepts (table below: none uses more than two thirds of its "
                           "allowance). The angles below can be used as measured.")
            : good ? markup("<b>Good, near a limit</b>: calibrate accepted this calibration (every figure within kneeimu's "
                            "limits), but the figures marked below use more than two thirds of their allowance. The angles can be "
                            "used; check them against what you saw (e.g. the knee straight when standing), and record a new "
                            "calibration motion (a few seconds of varied thigh and shank rotation, with clear knee bending) if "
                            "they look wrong.")
                   : markup("<b>Poor</b>: this calibration did not meet the limits kneeimu accepts and was kept only because it was "
                            "forced (<code>--force</code>). The knee angle may carry a systematic error (a wrong axis tilts the "
                            "plane in which flexion is measured). The reasons are listed below; record a new calibration motion "
                            "(a few seconds of varied thigh and shank rotation, with clear knee bending) if you can."));
    html_to(o, "<h3>Problems found</h3>\n");
    if (q.problems.empty()) {
        html_to(o, "<p>None.</p>\n");
    } else {
        html_to(o, "<ul class=\"problems\">\n");
        for (const auto& p : q.problems) html_to(o, "<li>{}</li>\n", p);
        html_to(o, "</ul>\n");
    }
    html_to(o, "<h3>Margins to the limits (kneeimu's defaults)</h3>\n<table class=\"margins\"><tr><th>figure</th><th>value</th>"
               "<th>limit</th><th>share of the allowance</th><th></th></tr>\n");
    for (const auto& m : margins)
        html_to(o, "<tr class=\"{}\"><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{} {}</td><td class=\"num\">{} %</td><td>{}</td></tr>\n",
                m.state == MarginState::Clear ? "clear" : m.state == MarginState::Near ? "near" : "beyond", m.name,
                fixed_or_dash(m.value, m.decimals), m.upper ? "at most" : "at least", fixed_or_dash(m.limit, m.decimals),
                fixed_or_dash(kPercent * m.used, 0),
                m.state == MarginState::Clear ? "" : m.state == MarginState::Near ? "near the limit" : "beyond the limit");
    html_to(o, "</table>\n");
    html_to(o, R"HTML(<h3>Axes and positions (sensor frames)</h3>
<table><tr><th></th><th>value (x, y, z)</th><th>uncertainty (1 SD)</th></tr>
<tr><td>knee axis, thigh sensor j<sub>1</sub></td><td class="num">{}</td><td class="num">&#177; {} deg</td></tr>
<tr><td>knee axis, shank sensor j<sub>2</sub></td><td class="num">{}</td><td class="num">&#177; {} deg</td></tr>
<tr><td>joint centre to thigh sensor o<sub>1</sub></td><td class="num">{} m</td><td class="num">&#177; {} m</td></tr>
<tr><td>joint centre to shank sensor o<sub>2</sub></td><td class="num">{} m</td><td class="num">&#177; {} m</td></tr>
</table>
<h3>Quality figures</h3>
<table>
<tr><td>axis method</td><td>{}</td><td class="note">hinge: Seel's gyroscope constraint; level: axes sought in the horizontal plane of the standing pose</td></tr>
<tr><td>gyroscope-constraint residual (RMS)</td><td class="num">{} rad/s</td><td class="note">of a motion of {} rad/s RMS ({} %; calibrate refuses above {} %)</td></tr>
<tr><td>accelerometer-constraint residual (RMS)</td><td class="num">{} m/s&#178;</td><td></td></tr>
<tr><td>motion of thigh / shank (RMS)</td><td class="num">{} / {} rad/s</td><td></td></tr>
<tr><td>knee's own rotation (RMS)</td><td class="num">{} rad/s</td><td class="note">near 0: the leg moved as one piece</td></tr>
<tr><td>axis sign agreement</td><td class="num">{}</td><td class="note">correlation, 1 = clear</td></tr>
<tr><td>largest tilt of the hinge-fit axes from horizontal</td><td class="num">{} deg</td><td></td></tr>
<tr><td>zero (straight leg) from</td><td class="num">{} &#8211; {} s</td><td class="note">offset {} deg</td></tr>
<tr><td>samples used / recorded</td><td class="num">{} / {}</td><td class="note">at {} Hz</td></tr>
</table>
<p class="note">Source: {}{}</p></section>
)HTML",
            vec(c.j_thigh, 3), fixed_or_dash(q.j_thigh_sd_deg, 2), vec(c.j_shank, 3), fixed_or_dash(q.j_shank_sd_deg, 2), vec(c.o_thigh_m, 3),
            fixed_or_dash(q.o_thigh_sd_m, 3), vec(c.o_shank_m, 3), fixed_or_dash(q.o_shank_sd_m, 3), to_string(q.axis_method), fixed_or_dash(q.axis_rms_rad_s, 3),
            fixed_or_dash(q.motion_rms_rad_s, 2), fixed_or_dash(kPercent * q.residual_ratio, 0), fixed_or_dash(kPercent * calibration_limits::residual_ratio.limit({}), 0),
            fixed_or_dash(q.position_rms_m_s2, 3), fixed_or_dash(q.thigh_motion_rms_rad_s, 2),
            fixed_or_dash(q.shank_motion_rms_rad_s, 2), fixed_or_dash(q.relative_motion_rms_rad_s, 2), fixed_or_dash(q.sign_agreement, 2),
            fixed_or_dash(q.hinge_tilt_deg, 1), fixed_or_dash(q.zero_start_s, 2), fixed_or_dash(q.zero_end_s, 2), fixed_or_dash(c.zero_offset_rad * kDegPerRad, 2),
            q.samples_used, q.samples_total, fixed_or_dash(c.rate_hz, 1), path, sources_text(c.sources));
}

}  // namespace kneeimu::detail
