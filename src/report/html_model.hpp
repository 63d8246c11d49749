// Internal to the report stage (html*.cpp, svg*.cpp): the inputs as read from the files of the
// earlier stages, and the pieces the HTML page and the SVG figures share.
#pragma once

#include <cstdint>
#include <iterator>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "kneeimu/angles_csv.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/html_report.hpp"
#include "util/text.hpp"

namespace kneeimu::detail {

// uPlot, inlined at build time (cmake/report_assets.cmake, generated report_assets.cpp).
std::string_view uplot_js();
std::string_view uplot_css();
std::string_view uplot_version();

// The page's own style and script (html_assets.cpp).
std::string_view report_css();
std::string_view report_js();

/// angles.csv as the report reads it (with the estimates).
using AngleData = AnglesCsv;
inline AngleData read_report_angles(const std::string& path) { return load_angles_csv(path, {.estimates = true}); }


/// A run of consecutive samples whose flags have any bit of a mask.
struct Stretch {
    double start_s = 0.0, end_s = 0.0;
    std::size_t samples = 0;
};
std::vector<Stretch> flagged_stretches(const AngleData& a, std::uint8_t mask);

/// The knee curve of each accepted level stride of a gait.json side (its start_s/end_s) that
/// lies in angles.csv, resampled at 101 points with the gait stage's own normalised_curve_deg.
std::vector<std::vector<double>> stride_curves(const AngleData& a, const GaitSide& side);

/// One knee's gait cycle, for the figures.
struct CycleSide {
    std::string name;  ///< "left", "right" or "" (one side)
    std::vector<double> mean_deg, sd_deg;
    std::vector<std::vector<double>> strides;
};

/// Throws Error(gait_name, ...) unless the gait.json side was computed from these angles (its
/// AnglesIdentity; in files without one, every stride must lie within the angles' time range).
/// `leg`: "left"/"right" with two sides, for the message.
void check_gait_matches(const GaitSide& side, const AngleData& a, const std::string& gait_name, const std::string& leg);

std::string svg_angle_figure(const AngleData& a, const std::string& title);
std::string svg_cycle_figure(const std::vector<CycleSide>& sides, const std::string& title);


// The one formatter of the page (issue 18: escaping by construction). Every piece of the page is
// made by html(FORMAT, ARGS...): FORMAT is the report's own markup (a literal, checked at compile
// time); each argument is
//   - Html (markup made by html() itself or a literal marked as markup with markup()): as is;
//   - a string of any kind (std::string, string_view, const char*): escaped for element content
//     and quoted attribute values (& < > " ');
//   - an arithmetic value: formatted as a number (format specs such as {:.2f} apply).
// A nlohmann::json value does not compile: it must be type-checked into one of these first.
// So a value from an input file can reach the page only escaped or as a number.
struct Html {
    std::string s;
};
/// Marks a string literal of the report's own as markup (it is not escaped).
template <std::size_t N>
Html markup(const char (&literal)[N]) {
    return Html{std::string(literal, N - 1)};
}

struct EscapedText {
    std::string_view s;
};
}  // namespace kneeimu::detail

// Strings are written escaped; no format spec (a width could not be honoured after escaping).
template <>
struct fmt::formatter<kneeimu::detail::EscapedText> {
    constexpr auto parse(fmt::format_parse_context& ctx) {
        if (ctx.begin() != ctx.end() && *ctx.begin() != '}') throw fmt::format_error("text takes no format spec");
        return ctx.begin();
    }
    template <class Ctx>
    auto format(const kneeimu::detail::EscapedText& t, Ctx& ctx) const {
        return kneeimu::detail::append_xml_escaped(ctx.out(), t.s);
    }
};

namespace kneeimu::detail {

inline std::string_view html_arg(const Html& h) { return h.s; }
inline EscapedText html_arg(std::string_view s) { return {s}; }
inline EscapedText html_arg(const std::string& s) { return {s}; }
inline EscapedText html_arg(const char* s) { return {s}; }
template <class T>
    requires std::is_arithmetic_v<T> && (!std::is_same_v<T, char>) && (!std::is_same_v<T, bool>)
T html_arg(T v) {
    return v;
}
void html_arg(const nlohmann::json&) = delete;

template <class... A>
using html_format = fmt::format_string<decltype(html_arg(std::declval<const A&>()))...>;

/// Appends html(f, a...) to `out`.
template <class... A>
void html_to(std::string& out, html_format<A...> f, const A&... a) {
    fmt::format_to(std::back_inserter(out), f, html_arg(a)...);
}
template <class... A>
Html html(html_format<A...> f, const A&... a) {
    Html h;
    html_to(h.s, f, a...);
    return h;
}

/// JSON for a `<script type="application/json">` block: written by nlohmann-json, with every
/// '<', '>' and '&' (only possible inside strings) as \u003c, \u003e, \u0026, so that neither
/// `</script` nor `<!--` can occur in it; JSON.parse reads it back unchanged.
std::string script_json(const nlohmann::json& j);

// ---- The calibration section (html_calibration.cpp) ----

/// A figure calibrate checks against a limit, and how much of the allowance it used.
enum class MarginState { Clear, Near, Beyond };
/// "Near a limit": more than this share of the allowance used (value/limit for an upper limit,
/// limit/value for a lower one). The real walk in ../shared uses 77 % of the residual's [-].
inline constexpr double kNearLimitShare = 2.0 / 3.0;
struct CalibrationMargin {
    std::string name;    ///< the limit's name, with its unit: "knee axis uncertainty (1 SD) [deg]"
    double value, limit;
    bool upper;          ///< true: at most `limit`; false: at least
    int decimals;        ///< of value and limit
    double used = 0.0;   ///< share of the allowance [-]
    MarginState state = MarginState::Clear;
};
/// The figures of `q` against calibrate's default limits (calibration_limits::all at CalibrationOptions{}).
std::vector<CalibrationMargin> calibration_margins(const CalibrationQuality& q);
void calibration_section(std::string& o, const Calibration& c, const std::string& path);

// ---- The gait sections (html_gait.cpp), from gait.json as load_gait_json read it ----

/// One knee of gait.json as the page shows it.
struct SideView {
    std::string name;    ///< "left"/"right", or "" with one side
    std::string prefix;  ///< "" or "right.": the side's place in gait.json (data-key)
    const GaitSide* side = nullptr;
    std::vector<std::vector<double>> strides;  ///< each stride's curve, from angles.csv
    double trial_end_s = 0.0;                  ///< last sample of the side's angles [s]
    std::string heading;                       ///< "Left knee", "Right knee", "Knee (side unknown)"
};

/// A table cell holding a gait.json number: shown with `decimals` ("–" when undetermined);
/// data-key is its field in gait.json ("strides.3.stance_percent"), data-value the number as
/// gait.json has it (null when undetermined), for machines.
Html cell(const std::string& key, double v, int decimals);
Html whole_cell(const std::string& key, long long v, int decimals);
template <class T>
    requires std::is_integral_v<T>
Html cell(const std::string& key, T v, int decimals) {
    return whole_cell(key, static_cast<long long>(v), decimals);
}

void gait_section(std::string& o, const GaitResult& g, const std::string& path, const std::vector<SideView>& sides);
bool has_sts(const SideView& s);
bool has_walk(const SideView& s);
void sts_section(std::string& o, const std::vector<SideView>& sides);
void walk_section(std::string& o, const std::vector<SideView>& sides);

}  // namespace kneeimu::detail
