// Internal, shared by the stages that write text (report, gait, batch summary): escaping,
// quoting and the number formats of kneeimu's outputs, one copy of each.
#pragma once

#include <cmath>
#include <iterator>
#include <string>
#include <string_view>

#include <fmt/format.h>

namespace kneeimu::detail {

/// What a table shows for a number that is not known (NaN, null): an en dash.
inline constexpr const char* kNoValue = "\xE2\x80\x93";

/// `v` with `decimals` fixed decimals, or kNoValue when not finite.
inline std::string fixed_or_dash(double v, int decimals) {
    return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : std::string(kNoValue);
}

/// Appends `s` made safe inside HTML/XML element content and quoted attribute values
/// (& < > " ' as entities).
template <class Out>
Out append_xml_escaped(Out out, std::string_view s) {
    for (char c : s) {
        switch (c) {
            case '&': out = fmt::format_to(out, "&amp;"); break;
            case '<': out = fmt::format_to(out, "&lt;"); break;
            case '>': out = fmt::format_to(out, "&gt;"); break;
            case '"': out = fmt::format_to(out, "&quot;"); break;
            case '\'': out = fmt::format_to(out, "&#39;"); break;
            default: *out++ = c;
        }
    }
    return out;
}

inline std::string xml_escape(std::string_view s) {
    std::string o;
    o.reserve(s.size());
    append_xml_escaped(std::back_inserter(o), s);
    return o;
}

/// One CSV field (RFC 4180): as is, or quoted with "" for " when it holds a comma, a quote or a
/// line break.
inline std::string csv_field(std::string_view s) {
    if (s.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(s);
    std::string q = "\"";
    for (char c : s) {
        if (c == '"') q += '"';
        q += c;
    }
    return q + '"';
}

}  // namespace kneeimu::detail
