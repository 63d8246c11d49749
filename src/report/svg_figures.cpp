// Report stage: static SVG figures for publications, written without a browser.
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "html_model.hpp"

namespace kneeimu::detail {
namespace {

constexpr double kTextEm = 0.62;  // text width estimate per character [em]

struct Frame {
    double x0, y0, w, h;           // plot area in px
    double xmin, xmax, ymin, ymax;  // data range
    double px(double x) const { return x0 + (x - xmin) / (xmax - xmin) * w; }
    double py(double y) const { return y0 + h - (y - ymin) / (ymax - ymin) * h; }
};

// A "nice" tick step giving about `n` ticks over [lo, hi].
double tick_step(double lo, double hi, int n) {
    const double raw = (hi - lo) / std::max(1, n);
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 5.0, 10.0})
        if (raw <= m * mag) return m * mag;
    return 10 * mag;
}

void nice_range(double& lo, double& hi, double pad) {
    if (!(hi > lo)) {
        lo -= 1;
        hi += 1;
    }
    const double d = (hi - lo) * pad;
    lo -= d;
    hi += d;
    const double st = tick_step(lo, hi, 6);
    lo = std::floor(lo / st) * st;
    hi = std::ceil(hi / st) * st;
}

std::string fmt_tick(double v, double step) {
    const int dec = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
    return fmt::format("{:.{}f}", std::abs(v) < step * 1e-6 ? 0.0 : v, dec);
}

void axes(std::string& o, const Frame& f, const std::string& xlabel, const std::string& ylabel) {
    auto out = std::back_inserter(o);
    fmt::format_to(out, R"(<g class="axes" font-size="11" fill="#333">)"
                        "\n");
    fmt::format_to(out, R"(<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" fill="none" stroke="#999"/>)"
                        "\n",
                   f.x0, f.y0, f.w, f.h);
    const double xs = tick_step(f.xmin, f.xmax, 8), ys = tick_step(f.ymin, f.ymax, 6);
    for (double x = std::ceil(f.xmin / xs) * xs; x <= f.xmax + 1e-9 * xs; x += xs) {
        fmt::format_to(out,
                       R"(<line x1="{0:.1f}" y1="{1:.1f}" x2="{0:.1f}" y2="{2:.1f}" stroke="#e4e4e4"/>)"
                       R"(<text x="{0:.1f}" y="{3:.1f}" text-anchor="middle">{4}</text>)"
                       "\n",
                       f.px(x), f.y0, f.y0 + f.h, f.y0 + f.h + 15, fmt_tick(x, xs));
    }
    for (double y = std::ceil(f.ymin / ys) * ys; y <= f.ymax + 1e-9 * ys; y += ys) {
        fmt::format_to(out,
                       R"(<line x1="{0:.1f}" y1="{1:.1f}" x2="{2:.1f}" y2="{1:.1f}" stroke="#e4e4e4"/>)"
                       R"(<text x="{3:.1f}" y="{4:.1f}" text-anchor="end">{5}</text>)"
                       "\n",
                       f.x0, f.py(y), f.x0 + f.w, f.x0 - 6, f.py(y) + 4, fmt_tick(y, ys));
    }
    html_to(o, R"(<text x="{:.1f}" y="{:.1f}" text-anchor="middle" font-size="12">{}</text>)"
               "\n",
            f.x0 + f.w / 2, f.y0 + f.h + 34, xlabel);
    html_to(o, R"SVG(<text transform="translate({:.1f},{:.1f}) rotate(-90)" text-anchor="middle" font-size="12">{}</text>)SVG"
               "\n</g>\n",
            f.x0 - 42, f.y0 + f.h / 2, ylabel);
}

// Path data through (x[k], y[k]); NaN breaks the line. With more points than `max_points`,
// min/max per bucket (the envelope is kept).
std::string path_data(const Frame& f, const std::vector<double>& x, const std::vector<double>& y,
                      std::size_t max_points = 4000) {
    std::string d;
    auto out = std::back_inserter(d);
    bool pen = false;
    auto add = [&](double xv, double yv) {
        if (!std::isfinite(yv)) {
            pen = false;
            return;
        }
        fmt::format_to(out, "{}{:.1f},{:.1f}", pen ? " L" : (d.empty() ? "M" : " M"), f.px(xv), f.py(yv));
        pen = true;
    };
    const std::size_t n = std::min(x.size(), y.size());
    if (n <= max_points) {
        for (std::size_t k = 0; k < n; ++k) add(x[k], y[k]);
        return d;
    }
    const std::size_t buckets = max_points / 2;
    for (std::size_t b = 0; b < buckets; ++b) {
        const std::size_t a = b * n / buckets, e = (b + 1) * n / buckets;
        std::size_t imin = a, imax = a;
        bool gap = false;
        for (std::size_t k = a; k < e; ++k) {
            if (!std::isfinite(y[k])) {
                gap = true;
                continue;
            }
            if (!std::isfinite(y[imin]) || y[k] < y[imin]) imin = k;
            if (!std::isfinite(y[imax]) || y[k] > y[imax]) imax = k;
        }
        if (gap) add(x[a], std::numeric_limits<double>::quiet_NaN());
        const std::size_t p = std::min(imin, imax), q = std::max(imin, imax);
        add(x[p], y[p]);
        if (q != p) add(x[q], y[q]);
    }
    return d;
}

// Closed band between lo and hi (both finite at every point).
std::string band_data(const Frame& f, const std::vector<double>& x, const std::vector<double>& lo,
                      const std::vector<double>& hi) {
    std::string d;
    auto out = std::back_inserter(d);
    for (std::size_t k = 0; k < x.size(); ++k) fmt::format_to(out, "{}{:.1f},{:.1f}", k ? " L" : "M", f.px(x[k]), f.py(hi[k]));
    for (std::size_t k = x.size(); k-- > 0;) fmt::format_to(out, " L{:.1f},{:.1f}", f.px(x[k]), f.py(lo[k]));
    d += " Z";
    return d;
}

std::string header(double w, double h, const std::string& title) {
    // Text from outside (the title) goes through the page's one escaping formatter.
    return html("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                R"(<svg xmlns="http://www.w3.org/2000/svg" width="{0:.0f}" height="{1:.0f}" viewBox="0 0 {0:.0f} {1:.0f}" )"
                R"(font-family="Helvetica, Arial, sans-serif">)"
                "\n<title>{2}</title>\n<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>\n",
                w, h, title)
        .s;
}

// Text width estimate, conservative for Helvetica/Arial (their widest common glyphs are about
// 0.6 em; digits 0.56): every label is laid out with it, so no text runs past the figure.
double text_width_px(std::string_view text, double font_px) {
    std::size_t chars = 0;
    for (unsigned char c : text) chars += (c & 0xC0) != 0x80 ? 1 : 0;  // UTF-8: count code points
    return kTextEm * font_px * static_cast<double>(chars);
}

// A title that fits `width`: cut with an ellipsis (the <title> element keeps it whole).
std::string fitted(std::string text, double font_px, double width) {
    if (text_width_px(text, font_px) <= width) return text;
    const auto max_chars = static_cast<std::size_t>(std::max(1.0, width / (kTextEm * font_px) - 1));
    std::size_t k = 0, chars = 0;
    while (k < text.size() && chars < max_chars) {
        ++k;
        while (k < text.size() && (static_cast<unsigned char>(text[k]) & 0xC0) == 0x80) ++k;
        ++chars;
    }
    text.resize(k);
    return text + "\xE2\x80\xA6";
}

struct LegendItem {
    std::string label;
    const char* colour;
    enum Kind { Line, Dashed, Faint, Box, Text } kind;  ///< Text: no swatch (a label's continuation)
    double opacity = 0.6;
};
constexpr double kLegendFont_px = 11, kLegendRow_px = 16, kLegendSwatch_px = 18, kLegendGap_px = 14;

double swatch_px(const LegendItem& it) { return it.kind == LegendItem::Text ? 0.0 : kLegendSwatch_px; }

// Where each item goes: left to right from x0, a new row before one would pass `right`.
std::vector<std::pair<double, int>> legend_layout(const std::vector<LegendItem>& items, double x0, double right) {
    std::vector<std::pair<double, int>> at;
    double x = x0;
    int row = 0;
    for (const auto& it : items) {
        const double w = std::min(right - x0, swatch_px(it) + text_width_px(it.label, kLegendFont_px));
        if (x > x0 && x + w > right) x = x0, ++row;
        at.emplace_back(x, row);
        x += w + kLegendGap_px;
    }
    return at;
}
int legend_rows(const std::vector<LegendItem>& items, double x0, double right) {
    const auto at = legend_layout(items, x0, right);
    return at.empty() ? 0 : at.back().second + 1;
}

// The legend, its first row's text baseline at y0.
void legend(std::string& o, const std::vector<LegendItem>& items, double x0, double y0, double right) {
    const auto at = legend_layout(items, x0, right);
    o += "<g class=\"legend\" font-size=\"11\">\n";
    for (std::size_t i = 0; i < items.size(); ++i) {
        const auto& it = items[i];
        const double x = at[i].first, y = y0 + kLegendRow_px * at[i].second;
        if (it.kind == LegendItem::Box) {
            html_to(o, R"(<rect x="{:.1f}" y="{:.1f}" width="14" height="9" fill="{}" fill-opacity="{}"/>)", x, y - 8, it.colour, it.opacity);
        } else if (it.kind != LegendItem::Text) {
            html_to(o, R"(<line x1="{:.1f}" y1="{:.1f}" x2="{:.1f}" y2="{:.1f}" stroke="{}" stroke-width="2"{}/>)", x, y - 4, x + 14, y - 4,
                    it.colour, it.kind == LegendItem::Dashed ? markup(R"( stroke-dasharray="4 2")")
                               : it.kind == LegendItem::Faint ? markup(R"( stroke-opacity="0.3")") : Html{});
        }
        // A label longer than a whole row is cut (none of the figures' own labels is).
        html_to(o, R"(<text x="{:.1f}" y="{:.1f}">{}</text>)"
                   "\n",
                x + swatch_px(it), y, fitted(it.label, kLegendFont_px, right - x0 - swatch_px(it)));
    }
    o += "</g>\n";
}

}  // namespace

std::string svg_angle_figure(const AngleData& a, const std::string& title) {
    const double W = 960;
    std::vector<LegendItem> items{{"fused", "#1f77b4", LegendItem::Line}};
    if (a.has_gyr_only) items.push_back({"gyroscope only", "#9467bd", LegendItem::Dashed});
    items.push_back({"repaired gap", "#f4a259", LegendItem::Box});
    items.push_back({"gyroscope-only stretch", "#9ecae1", LegendItem::Box});
    const double plot_h = 276, top = 34;
    Frame f{64, top, W - 64 - 20, plot_h, a.time_s.front(), a.time_s.back(), 0, 0};
    const double H = top + plot_h + 50 + kLegendRow_px * legend_rows(items, f.x0, W - 10);
    // The range is the fused angle's: the accelerometer-only estimate (up to +-180 deg where the
    // accelerometer is not a clean inclination) is not drawn; the gyroscope-only one is clipped.
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (double x : a.knee_flexion_deg)
        if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
    nice_range(lo, hi, 0.03);
    f.ymin = lo;
    f.ymax = hi;
    std::string o = header(W, H, title);
    auto out = std::back_inserter(o);
    html_to(o, R"(<text x="{}" y="20" font-size="14" font-weight="bold">{}</text>)"
               "\n",
            f.x0, fitted(title, 14, W - f.x0 - 10));
    fmt::format_to(out, R"(<clipPath id="plot-area"><rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}"/></clipPath>)"
                        "\n",
                   f.x0, f.y0, f.w, f.h);
    // Flagged stretches behind the curves (at least 1 px wide so that single samples show).
    const double half = 0.5 * (a.time_s.back() - a.time_s.front()) / static_cast<double>(a.size() - 1);
    for (const auto& [mask, cls, colour] : {std::tuple{std::uint8_t{3}, "flag-repaired", "#f4a259"},
                                            std::tuple{std::uint8_t{4}, "flag-gyro-only", "#9ecae1"}}) {
        fmt::format_to(out, R"(<g class="{}" fill="{}" fill-opacity="0.45">)"
                            "\n",
                       cls, colour);
        for (const auto& s : flagged_stretches(a, mask)) {
            const double x1 = f.px(std::max(f.xmin, s.start_s - half)), x2 = f.px(std::min(f.xmax, s.end_s + half));
            fmt::format_to(out, R"(<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}"/>)"
                                "\n",
                           x1, f.y0, std::max(1.0, x2 - x1), f.h);
        }
        o += "</g>\n";
    }
    axes(o, f, "time [s]", "knee flexion [deg]");
    if (a.has_gyr_only)
        fmt::format_to(out, R"SVG(<path id="gyr-only" class="series" clip-path="url(#plot-area)" d="{}" fill="none" stroke="#9467bd" stroke-width="0.8" stroke-dasharray="4 2"/>)SVG"
                            "\n",
                       path_data(f, a.time_s, a.gyr_only_deg));
    fmt::format_to(out, R"(<path id="fused" class="series" d="{}" fill="none" stroke="#1f77b4" stroke-width="1.4"/>)"
                        "\n",
                   path_data(f, a.time_s, a.knee_flexion_deg));
    legend(o, items, f.x0, f.y0 + f.h + 54, W - 10);
    o += "</svg>\n";
    return o;
}

std::string svg_cycle_figure(const std::vector<CycleSide>& sides, const std::string& title) {
    const double PW = 480, PH = 360;
    const double W = PW * static_cast<double>(std::max<std::size_t>(1, sides.size()));
    const std::vector<LegendItem> items{{"mean", "#1f77b4", LegendItem::Line},
                                        {"\xC2\xB1 1 SD", "#1f77b4", LegendItem::Box, 0.25},
                                        {"each stride", "#1f77b4", LegendItem::Faint},
                                        {"healthy adults, approx. mean \xC2\xB1 1 SD", "#bbbbbb", LegendItem::Box},
                                        {"(Kadaba et al. 1990; Perry & Burnfield 2010)", "", LegendItem::Text}};
    // A title too long for the panel goes on two lines, split after its ": " (what, then whose).
    const double title_w = W - 64 - 10;
    std::vector<std::string> lines{title};
    if (const auto colon = title.find(": "); text_width_px(title, 14) > title_w && colon != std::string::npos)
        lines = {title.substr(0, colon + 1), title.substr(colon + 2)};
    const double dy = 18.0 * static_cast<double>(lines.size() - 1);  // everything below moves down
    const double H = PH + dy + 20 + kLegendRow_px * legend_rows(items, 64, W - 10);
    std::vector<double> pct(101), nlo(101), nhi(101), nmean(101);
    for (int i = 0; i <= 100; ++i) {
        const auto p = normative_at(i);
        pct[static_cast<std::size_t>(i)] = i;
        nmean[static_cast<std::size_t>(i)] = p.mean_deg;
        nlo[static_cast<std::size_t>(i)] = p.mean_deg - p.sd_deg;
        nhi[static_cast<std::size_t>(i)] = p.mean_deg + p.sd_deg;
    }
    // One y range for all panels.
    double lo = *std::min_element(nlo.begin(), nlo.end()), hi = *std::max_element(nhi.begin(), nhi.end());
    for (const auto& s : sides) {
        for (std::size_t i = 0; i < s.mean_deg.size() && i < s.sd_deg.size(); ++i)
            if (std::isfinite(s.mean_deg[i]) && std::isfinite(s.sd_deg[i]))
                lo = std::min(lo, s.mean_deg[i] - s.sd_deg[i]), hi = std::max(hi, s.mean_deg[i] + s.sd_deg[i]);
        for (const auto& c : s.strides)
            for (double v : c) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    nice_range(lo, hi, 0.02);
    std::string o = header(W, H, title);
    auto out = std::back_inserter(o);
    for (std::size_t i = 0; i < lines.size(); ++i)
        html_to(o, R"(<text x="64" y="{:.0f}" font-size="14" font-weight="bold">{}</text>)"
                   "\n",
                20.0 + 18.0 * static_cast<double>(i), fitted(lines[i], 14, title_w));
    for (std::size_t si = 0; si < sides.size(); ++si) {
        const auto& s = sides[si];
        const double ox = PW * static_cast<double>(si);
        Frame f{ox + 64, 52 + dy, PW - 64 - 16, PH - 52 - 40, 0, 100, lo, hi};
        fmt::format_to(out, R"(<g class="panel" id="cycle-{}">)"
                            "\n",
                       s.name.empty() ? "knee" : s.name);
        if (!s.name.empty())
            fmt::format_to(out, R"(<text x="{:.1f}" y="{:.0f}" font-size="13" font-weight="bold">{} knee</text>)"
                                "\n",
                           f.x0, 42 + dy, s.name == "left" ? "Left" : "Right");
        fmt::format_to(out, R"(<path class="normative-band" d="{}" fill="#bbbbbb" fill-opacity="0.35" stroke="none"/>)"
                            "\n",
                       band_data(f, pct, nlo, nhi));
        fmt::format_to(out, R"(<path class="normative-mean" d="{}" fill="none" stroke="#888" stroke-width="1" stroke-dasharray="5 3"/>)"
                            "\n",
                       path_data(f, pct, nmean));
        axes(o, f, "gait cycle [%]", "knee flexion [deg]");
        o += R"(<g class="strides" fill="none" stroke="#1f77b4" stroke-opacity="0.18" stroke-width="0.8">)"
             "\n";
        for (const auto& c : s.strides) fmt::format_to(out, R"(<path class="stride" d="{}"/>)"
                                                            "\n",
                                                       path_data(f, pct, c));
        o += "</g>\n";
        bool have_mean = s.mean_deg.size() == 101 && s.sd_deg.size() == 101;
        for (std::size_t i = 0; have_mean && i < 101; ++i) have_mean = std::isfinite(s.mean_deg[i]) && std::isfinite(s.sd_deg[i]);
        if (have_mean) {
            std::vector<double> a(101), b(101);
            for (std::size_t i = 0; i < 101; ++i) a[i] = s.mean_deg[i] - s.sd_deg[i], b[i] = s.mean_deg[i] + s.sd_deg[i];
            fmt::format_to(out, R"(<path class="sd-band" d="{}" fill="#1f77b4" fill-opacity="0.25" stroke="none"/>)"
                                "\n",
                           band_data(f, pct, a, b));
            fmt::format_to(out, R"(<path class="mean" d="{}" fill="none" stroke="#1f77b4" stroke-width="2"/>)"
                                "\n",
                           path_data(f, pct, s.mean_deg));
        } else {
            fmt::format_to(out, R"(<text x="{:.1f}" y="{:.1f}" text-anchor="middle" font-size="13">no accepted strides</text>)"
                                "\n",
                           f.x0 + f.w / 2, f.y0 + f.h / 2);
        }
        o += "</g>\n";
    }
    legend(o, items, 64, PH + dy + 16, W - 10);
    o += "</svg>\n";
    return o;
}

}  // namespace kneeimu::detail
