// Report stage: the HTML page of one trial and the figures beside it (include/kneeimu/html_report.hpp).
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <random>
#include <string_view>

#include <fmt/format.h>

#include "html_model.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"
#include "util/atomic_write.hpp"

namespace fs = std::filesystem;

namespace kneeimu {
namespace {

using nlohmann::json;
using detail::fixed_or_dash;

using detail::Html;
using detail::html;
using detail::html_to;
using detail::markup;

// A chart series for the page's JSON: rounded to `decimals` (the page is smaller), NaN -> null.
json series(const std::vector<double>& v, int decimals) {
    const double scale = std::pow(10.0, decimals);
    json a = json::array();
    for (double x : v) a.push_back(std::isfinite(x) ? json(std::round(x * scale) / scale) : json(nullptr));
    return a;
}

void angle_section(std::string& o, const detail::AngleData& a, const std::string& name) {
    const double dur = a.time_s.back() - a.time_s.front();
    std::size_t lost = 0, bad = 0, gyro = 0;
    for (auto f : a.flags) {
        lost += (f & kFlagLostPacket) ? 1 : 0;
        bad += (f & kFlagBadValue) ? 1 : 0;
        gyro += (f & kFlagAccUndefined) ? 1 : 0;
    }
    const auto rep = detail::flagged_stretches(a, kFlagsRepaired);
    const auto gyr = detail::flagged_stretches(a, kFlagAccUndefined);
    html_to(o, R"HTML(<section id="angle"><h2>Knee flexion over time</h2>
<p>Knee flexion in degrees (flexion positive, 0 = the calibration's straight leg) over {} s ({} samples, {:.1f} Hz).
The fused angle is shown; the gyroscope-only and accelerometer-only estimates can be switched on in the legend below the chart.
Shaded: <span class="swatch" style="background:rgba(244,162,89,.6)"></span>repaired gaps (lost packets or bad values bridged by interpolation)
<span class="swatch" style="background:rgba(158,202,225,.7)"></span>gyroscope-only stretches (accelerometer angle undefined)
<span class="swatch" style="background:rgba(120,200,120,.4)"></span>sit-to-stand repetitions.</p>
<div class="controls" id="controls-angle">Drag to zoom, mouse wheel to zoom, double-click to reset;
<button data-act="zoom-in">zoom in</button><button data-act="zoom-out">zoom out</button>
<button data-act="pan-left">&#9664; pan</button><button data-act="pan-right">pan &#9654;</button><button data-act="reset">whole trial</button>
Values at the cursor: legend.</div>
<div class="chart" id="chart-angle" data-chart="angle"></div>
<table class="flags"><tr><th>flagged samples</th><th>samples</th><th>stretches</th></tr>
<tr><td>lost packet bridged (flag 1)</td><td class="num" data-key="angles.lost_packet_samples" data-value="{}">{}</td><td class="num" rowspan="2">{}</td></tr>
<tr><td>bad value bridged (flag 2)</td><td class="num" data-key="angles.bad_value_samples" data-value="{}">{}</td></tr>
<tr><td>gyroscope only (flag 4)</td><td class="num" data-key="angles.gyro_only_samples" data-value="{}">{}</td><td class="num">{}</td></tr></table>
)HTML",
            fixed_or_dash(dur, 1), a.size(), (static_cast<double>(a.size()) - 1) / dur, lost, lost, rep.size(), bad, bad, gyro, gyro,
            gyr.size());
    for (const auto& [list, what] : {std::pair{&rep, "Repaired gaps"}, std::pair{&gyr, "Gyroscope-only stretches"}}) {
        if (list->empty()) continue;
        html_to(o, "<details class=\"no-print\"><summary>{} ({})</summary><table><tr><th>from [s]</th><th>to [s]</th><th>samples</th></tr>\n",
                what, list->size());
        std::size_t count = 0;
        for (const auto& st : *list) {
            if (++count > 200) {
                html_to(o, "<tr><td colspan=\"3\">\xE2\x80\xA6 and {} more</td></tr>\n", list->size() - 200);
                break;
            }
            html_to(o, "<tr><td class=\"num\">{:.3f}</td><td class=\"num\">{:.3f}</td><td class=\"num\">{}</td></tr>\n",
                    st.start_s, st.end_s, st.samples);
        }
        html_to(o, "</table></details>\n");
    }
    html_to(o, "<p class=\"note\">Source: {}</p></section>\n", name);
}

bool any_sts(const std::vector<detail::SideView>& sides) { return std::any_of(sides.begin(), sides.end(), detail::has_sts); }
bool any_walk(const std::vector<detail::SideView>& sides) { return std::any_of(sides.begin(), sides.end(), detail::has_walk); }

// The data the charts draw, for the page's script (JSON.parse of a <script type="application/json">).
json chart_data(const detail::AngleData& a, const std::vector<detail::SideView>& sides) {
    json d;
    d["angles"] = {{"t", series(a.time_s, 4)},
                   {"fused", series(a.knee_flexion_deg, 2)},
                   {"gyr", a.has_gyr_only ? series(a.gyr_only_deg, 2) : json(nullptr)},
                   {"acc", a.has_acc_only ? series(a.acc_only_deg, 2) : json(nullptr)}};
    // Flagged stretches widened by half a sample on each side, so that single samples show.
    const double half = 0.5 * (a.time_s.back() - a.time_s.front()) / static_cast<double>(a.size() - 1);
    auto stretches = [&](std::uint8_t mask) {
        json s = json::array();
        for (const auto& x : detail::flagged_stretches(a, mask)) s.push_back(series({x.start_s - half, x.end_s + half}, 4));
        return s;
    };
    d["flags"] = {{"repaired", stretches(kFlagsRepaired)}, {"gyro_only", stretches(kFlagAccUndefined)}};
    json sts = json::array();
    for (const auto& s : sides) {
        for (const auto& r : s.side->sit_to_stand.repetitions) {
            const double end = std::isfinite(r.end_s) ? r.end_s : a.time_s.back();  // NaN: the trial ended before sitting down
            if (std::isfinite(r.start_s)) sts.push_back(series({r.start_s, end}, 4));
        }
    }
    d["sts"] = sts;
    std::vector<double> nm(101), ns(101);
    for (int i = 0; i <= 100; ++i) {
        const auto p = normative_at(i);
        nm[static_cast<std::size_t>(i)] = p.mean_deg;
        ns[static_cast<std::size_t>(i)] = p.sd_deg;
    }
    d["normative"] = {{"mean", series(nm, 2)}, {"sd", series(ns, 2)}};
    d["sides"] = json::array();
    for (const auto& s : sides) {
        json strides = json::array();
        for (const auto& c : s.strides) strides.push_back(series(c, 2));
        d["sides"].push_back({{"name", s.name},
                              {"mean", series(s.side->mean_curve_deg, 3)},
                              {"sd", series(s.side->sd_curve_deg, 3)},
                              {"strides", strides}});
    }
    // Walk over time of the first side that has it (window start in minutes).
    for (const auto& s : sides) {
        if (!detail::has_walk(s)) continue;
        std::vector<double> t, c, p;
        for (const auto& w : s.side->walk_over_time) {
            t.push_back(w.start_s / 60.0);
            c.push_back(w.cadence_steps_per_min);
            p.push_back(w.mean_peak_swing_flexion_deg);
        }
        d["walk"] = {{"t", series(t, 4)}, {"cadence", series(c, 2)}, {"peak", series(p, 2)}};
        break;
    }
    return d;
}

// "</" must not appear inside a <script> element (the inlined scripts are the build's own).
std::string script_safe(std::string_view s) {
    std::string o;
    o.reserve(s.size());
    for (std::size_t k = 0; k < s.size(); ++k) {
        if (s[k] == '<' && k + 1 < s.size() && s[k + 1] == '/') {
            o += "<\\/";
            ++k;
        } else {
            o += s[k];
        }
    }
    return o;
}

// A fresh CSP nonce for each page (128 bits, hex): only the page's own two scripts carry it.
std::string make_nonce() {
    std::random_device rd;
    std::string n;
    for (int i = 0; i < 4; ++i) n += fmt::format("{:08x}", static_cast<std::uint32_t>(rd()));
    return n;
}

// Outputs are checked before anything is written: an existing directory, or anything else that
// is not a regular file (links followed: what a link to a file means is write_all_atomically's
// policy), at an output path is an error (issue 18: nothing half-changed).
void check_output_path(const std::string& path) {
    std::error_code ec;
    const auto st = fs::status(path, ec);
    if (ec || !fs::exists(st)) {
        const fs::path parent = fs::path(path).parent_path();
        if (!parent.empty() && !fs::is_directory(parent, ec))
            throw Error(path, fmt::format("its folder {} does not exist", parent.string()));
        return;
    }
    if (fs::is_directory(st)) throw Error(path, "is a directory");
    if (!fs::is_regular_file(st)) throw Error(path, "exists and is not a regular file");
}

}  // namespace

std::string report_figure_path(const std::string& html_path, const std::string& suffix) {
    const fs::path p(html_path);
    return (p.parent_path() / (p.stem().string() + "_" + suffix + ".svg")).string();
}

bool is_kneeimu_report_file(const std::string& path) {
    // The page's generator line comes before its 8th line; a figure's font follows its size.
    constexpr std::string_view kPage = R"(<meta name="generator" content="kneeimu )";
    constexpr std::string_view kFigure = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"";
    constexpr std::string_view kFigureFont = R"( font-family="Helvetica, Arial, sans-serif">)";
    struct stat st {};
    if (::lstat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
    std::ifstream f(path, std::ios::binary);
    std::string head(4096, '\0');
    f.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<std::size_t>(f.gcount()));
    if (head.find(kPage) != std::string::npos) return true;
    const std::string_view first = std::string_view(head).substr(0, head.find('\n', kFigure.size()));
    return first.starts_with(kFigure) && first.ends_with(kFigureFont);
}

std::string default_report_title(const std::string& angles_csv) {
    const fs::path p(angles_csv);
    const std::string folder = fs::absolute(p).parent_path().filename().string();
    return p.stem() == "angles" && !folder.empty() ? folder : p.stem().string();
}

std::string recording_title(const std::vector<std::string>& files) {
    std::vector<std::string> stems;
    for (const auto& f : files) {
        if (f.empty()) continue;
        std::string s = fs::path(f).filename().string();
        if (const auto dot = s.rfind('.'); dot != std::string::npos && dot > 0 && s.find("-000_") != std::string::npos) s.resize(dot);
        // Xsens MT Manager: PREFIX-000_DEVICEID.txt
        if (const auto x = s.rfind("-000_"); x != std::string::npos) s.resize(x);
        else s = fs::path(s).stem().string();
        stems.push_back(s);
    }
    if (stems.empty()) return "";
    std::string common = stems.front();
    for (const auto& s : stems) {
        std::size_t k = 0;
        while (k < common.size() && k < s.size() && common[k] == s[k]) ++k;
        common.resize(k);
    }
    while (!common.empty() && std::string_view("-_ .").find(common.back()) != std::string_view::npos) common.pop_back();
    return common;
}

namespace {

// The headings' knee: the side the inputs give, both with a two-sided gait.json.
std::string knee_words(const std::string& side, bool two_sides) {
    if (two_sides) return "left and right knee";
    if (side == "left" || side == "right") return side + " knee";
    return "side unknown";
}

// What a page without gait or calibration lacks, and the command that adds it.
void missing_sections(std::string& o, bool gait, bool cal) {
    if (gait && cal) return;
    html_to(o, "<p class=\"missing no-print\">Not in this report: {}{}{}. <code>kneeimu report --angles ANGLES --gait GAIT "
               "--calibration CALIBRATION -o REPORT</code> shows angles, calibration and gait on one page.</p>\n",
            gait ? Html{} : markup("the gait analysis (<code>kneeimu gait</code> writes gait.json)"),
            !gait && !cal ? markup("; ") : Html{},
            cal ? Html{} : markup("the calibration (calibration.json from <code>kneeimu calibrate</code>)"));
}

// The page's name for an input: what the writer says it is called, else its path.
const std::string& shown(const std::string& name, const std::string& path) { return name.empty() ? path : name; }

}  // namespace

void check_report_outputs(const std::string& html_path, bool with_gait, const std::vector<std::string>& inputs) {
    // The page's own path first: a missing folder is named as the user gave it.
    for (const auto& out : {html_path, report_figure_path(html_path, "angle"),
                            with_gait ? report_figure_path(html_path, "cycle") : std::string()}) {
        if (out.empty()) continue;
        for (const auto& src : inputs) {
            std::error_code ec;
            if (!src.empty() && (out == src || fs::equivalent(out, src, ec)))
                throw Error(out, "output would overwrite the input " + src);
        }
        check_output_path(out);
    }
}

std::vector<detail::OutputFile> report_outputs(const ReportInputs& in, const std::string& html_path) {
    if (in.angles_csv.empty()) throw Error("report", "an angles.csv is required (--angles)");
    ReportFiles files;
    files.html = html_path;
    files.angle_svg = report_figure_path(html_path, "angle");
    const bool with_gait = !in.gait_json.empty();
    if (with_gait) files.cycle_svg = report_figure_path(html_path, "cycle");
    check_report_outputs(html_path, with_gait, {in.angles_csv, in.angles_right_csv, in.gait_json, in.calibration_json});
    // Read and check every input before anything is written.
    const detail::AngleData angles = detail::read_report_angles(in.angles_csv);
    std::optional<detail::AngleData> angles_right;
    if (!in.angles_right_csv.empty()) angles_right = detail::read_report_angles(in.angles_right_csv);
    std::optional<GaitResult> gait;
    if (with_gait) gait = load_gait_json(in.gait_json);
    std::optional<Calibration> cal;
    if (!in.calibration_json.empty()) cal = load_calibration(in.calibration_json);
    const std::string& angles_name = shown(in.shown.angles, in.angles_csv);
    const std::string& gait_name = shown(in.shown.gait, in.gait_json);
    const std::string& cal_name = shown(in.shown.calibration, in.calibration_json);

    // The side named in the heading: as given, else as the gait analysis or the calibration recorded it.
    std::string side = in.side;
    if (side.empty() && gait && !gait->right && gait->side.side) side = to_string(*gait->side.side);
    if (side.empty() && cal && cal->side) side = to_string(*cal->side);

    std::vector<detail::SideView> sides;
    if (gait) {
        const bool two = gait->right.has_value();
        detail::check_gait_matches(gait->side, angles, gait_name, two ? "left" : "");
        if (two && angles_right) detail::check_gait_matches(*gait->right, *angles_right, gait_name, "right");
        const std::string one = side == "left" ? "Left knee" : side == "right" ? "Right knee" : "Knee (side unknown)";
        sides.push_back({two ? "left" : "", "", &gait->side, detail::stride_curves(angles, gait->side), angles.time_s.back(),
                         two ? "Left knee" : one});
        if (two)
            sides.push_back({"right", "right.", &*gait->right,
                             angles_right ? detail::stride_curves(*angles_right, *gait->right)
                                          : std::vector<std::vector<double>>{},
                             angles_right ? angles_right->time_s.back() : angles.time_s.back(), "Right knee"});
    }
    const std::string title = in.title.empty() ? default_report_title(angles_name) : in.title;
    const std::string knee = knee_words(side, gait && gait->right);
    const std::string heading = "Knee flexion report (" + knee + ")";
    const std::string nonce = make_nonce();

    auto h = std::make_shared<std::string>();
    h->reserve(200000 + angles.size() * 40);
    // The page needs no network and runs only its own two inline scripts; styles are inline.
    html_to(*h, R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; script-src 'nonce-{}'; style-src 'unsafe-inline'; img-src data:; base-uri 'none'; form-action 'none'">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="kneeimu 0.1.0 report; uPlot {}">
<link rel="icon" href="data:,">
<title>{}: {}</title>
<style>{}</style>
<style>{}</style>
</head><body>
<header><h1>{}: {}</h1>
<p class="meta">Two-IMU knee flexion (kneeimu). Inputs: angles {}{}{}{}. Every number here is read from these files.</p>
<nav class="toc no-print"><a href="#angle">Angle over time</a>{}{}{}{}<a href="#methods">Methods</a>
<button id="print-button" class="no-print">Print / PDF</button></nav></header>
)HTML",
            nonce, detail::uplot_version(), heading, title, Html{std::string(detail::uplot_css())},
            Html{std::string(detail::report_css())}, heading, title, angles_name,
            angles_right ? html(", {}", in.angles_right_csv) : Html{},
            gait ? html("; gait {}", gait_name) : Html{}, cal ? html("; calibration {}", cal_name) : Html{},
            cal ? markup("<a href=\"#calibration\">Calibration</a>") : Html{}, gait ? markup("<a href=\"#gait\">Gait</a>") : Html{},
            any_sts(sides) ? markup("<a href=\"#sit-to-stand\">Sit-to-stand</a>") : Html{},
            any_walk(sides) ? markup("<a href=\"#walk-over-time\">Walk over time</a>") : Html{});
    missing_sections(*h, gait.has_value(), cal.has_value());
    angle_section(*h, angles, angles_name);
    if (cal) detail::calibration_section(*h, *cal, cal_name);
    if (gait) {
        detail::gait_section(*h, *gait, gait_name, sides);
        if (any_sts(sides)) detail::sts_section(*h, sides);
        if (any_walk(sides)) detail::walk_section(*h, sides);
    }
    html_to(*h, R"HTML(<section id="methods"><h2>Methods and sources</h2>
<p>Knee flexion from two inertial sensors (thigh, shank): joint axes and positions calibrated from arbitrary leg motion
(Seel et al. 2012/2014), a complementary filter of a drift-free accelerometer angle and a smooth gyroscope angle. Gait events
from the shank gyroscope (Aminian et al. 2002; Salarian et al. 2004); definitions of every parameter: docs/gait.md.</p>
<p>Normative band: {}</p>
<p>Figures for publication (SVG, beside this file): {}{}.</p>
</section>
<script type="application/json" id="kneeimu-data">{}</script>
<script nonce="{}">{}</script>
<script nonce="{}">{}</script>
</body></html>
)HTML",
            kNormativeSource, fs::path(files.angle_svg).filename().string(),
            files.cycle_svg.empty() ? Html{} : html(", {}", fs::path(files.cycle_svg).filename().string()),
            Html{detail::script_json(chart_data(angles, sides))}, nonce, Html{script_safe(detail::uplot_js())}, nonce,
            Html{script_safe(detail::report_js())});

    auto svg_angle = std::make_shared<std::string>(detail::svg_angle_figure(angles, "Knee flexion over time (" + knee + "): " + title));
    std::vector<detail::OutputFile> outputs;
    outputs.push_back({files.html, [h](std::ostream& out) { out << *h; }});
    outputs.push_back({files.angle_svg, [svg_angle](std::ostream& out) { out << *svg_angle; }});
    if (gait) {
        std::vector<detail::CycleSide> cs;
        for (const auto& s : sides)
            cs.push_back({s.name, s.side->mean_curve_deg, s.side->sd_curve_deg, s.strides});
        auto svg_cycle = std::make_shared<std::string>(detail::svg_cycle_figure(cs, "Knee flexion over the gait cycle (" + knee + "): " + title));
        outputs.push_back({files.cycle_svg, [svg_cycle](std::ostream& out) { out << *svg_cycle; }});
    }
    return outputs;
}

ReportFiles write_report(const ReportInputs& in, const std::string& html_path) {
    // All written, then all renamed: a failure leaves every output as it was.
    detail::write_all_atomically(report_outputs(in, html_path));
    ReportFiles files;
    files.html = html_path;
    files.angle_svg = report_figure_path(html_path, "angle");
    if (!in.gait_json.empty()) files.cycle_svg = report_figure_path(html_path, "cycle");
    return files;
}

}  // namespace kneeimu
