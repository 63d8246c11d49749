// The study manifest (one row per trial) and the summary table's columns and text.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/pipeline.hpp"
#include "pipeline/batch_internal.hpp"
#include "util/text.hpp"

namespace fs = std::filesystem;

namespace kneeimu {
namespace {

std::string trim(const std::string& s) {
    const auto a = s.find_first_not_of(" \t\r\n");
    if (a == std::string::npos) return {};
    const auto b = s.find_last_not_of(" \t\r\n");
    return s.substr(a, b - a + 1);
}

std::string lower(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

/// Letters, digits, '.', '-' and '_' are kept; anything else becomes '_' (and a leading '.').
std::string safe_name(const std::string& s) {
    std::string o = s;
    for (auto& c : o) {
        const auto u = static_cast<unsigned char>(c);
        if (!(std::isalnum(u) || c == '.' || c == '-' || c == '_')) c = '_';
    }
    if (!o.empty() && o[0] == '.') o[0] = '_';
    return o;
}

std::string resolve(const fs::path& dir, const std::string& p) {
    if (p.empty()) return {};
    const fs::path x(p);
    return (x.is_absolute() ? x : dir / x).lexically_normal().string();
}

}  // namespace

namespace detail {

std::vector<CsvRecord> parse_csv(std::string text, const std::string& path) {
    if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);
    char delim = ',';
    {
        const std::string first = text.substr(0, text.find('\n'));
        if (first.find(',') == std::string::npos) {
            if (first.find(';') != std::string::npos) delim = ';';
            else if (first.find('\t') != std::string::npos) delim = '\t';
        }
    }
    std::vector<CsvRecord> out;
    std::size_t i = 0, line = 1;
    const std::size_t n = text.size();
    while (i < n) {
        // Skip blank and comment lines.
        std::size_t e = text.find('\n', i);
        if (e == std::string::npos) e = n;
        const std::string raw = trim(text.substr(i, e - i));
        if (raw.empty() || raw[0] == '#') {
            i = e + 1;
            ++line;
            continue;
        }
        CsvRecord rec;
        rec.line = line;
        std::string field;
        bool quoted_field = false;
        while (true) {
            if (i < n && text[i] == '"' && trim(field).empty()) {
                const std::size_t start_line = line;
                field.clear();
                quoted_field = true;
                ++i;
                while (true) {
                    if (i >= n) throw Error(fmt::format("{}:{}", path, start_line), "unterminated quoted field");
                    if (text[i] == '"') {
                        if (i + 1 < n && text[i + 1] == '"') {
                            field += '"';
                            i += 2;
                            continue;
                        }
                        ++i;
                        break;
                    }
                    if (text[i] == '\n') ++line;
                    field += text[i++];
                }
                // Anything between the closing quote and the delimiter is ignored if blank.
                while (i < n && (text[i] == ' ' || text[i] == '\t' || text[i] == '\r')) ++i;
                if (i < n && text[i] != delim && text[i] != '\n')
                    throw Error(fmt::format("{}:{}", path, line), "text after a closing quote");
            }
            if (i >= n || text[i] == '\n') {
                rec.fields.push_back(quoted_field ? field : trim(field));
                if (i < n) ++line;
                ++i;
                break;
            }
            if (text[i] == delim) {
                rec.fields.push_back(quoted_field ? field : trim(field));
                field.clear();
                quoted_field = false;
                ++i;
                continue;
            }
            field += text[i++];
        }
        // A row of empty fields (spreadsheets write them) is blank too.
        if (std::any_of(rec.fields.begin(), rec.fields.end(), [](const std::string& f) { return !f.empty(); }))
            out.push_back(std::move(rec));
    }
    return out;
}

std::string summary_line(const SummaryRow& r) {
    std::string l;
    bool first = true;
    for (const auto& c : summary_columns()) {
        const auto it = r.find(c);
        l += (first ? "" : ",") + csv_field(it == r.end() ? std::string() : it->second);
        first = false;
    }
    return l + "\n";
}

std::string summary_header() {
    std::string h;
    for (const auto& c : summary_columns()) h += (h.empty() ? "" : ",") + c;
    return h + "\n";
}

std::string trial_summary_text(const SummaryRow& row, const std::string& fingerprint) {
    std::string h = summary_header(), l = summary_line(row);
    h.insert(h.size() - 1, ",fingerprint");
    l.insert(l.size() - 1, "," + csv_field(fingerprint));
    return h + l;
}

}  // namespace detail

Manifest read_manifest(const std::string& path) {
    // A manifest: FIFO-safe, bounded.
    return parse_manifest(read_input_file(path, "manifest", std::size_t{64} << 20), path);
}

Manifest parse_manifest(const std::string& text, const std::string& path) {
    Manifest m;
    m.path = path;
    const auto records = detail::parse_csv(text, path);
    if (records.empty()) throw Error(path, "empty manifest: expected a header patient,visit,thigh,shank,calibration");
    std::vector<std::string> names;
    for (const auto& f : records.front().fields) names.push_back(lower(f));
    auto col = [&](const char* n) -> int {
        const auto it = std::find(names.begin(), names.end(), n);
        return it == names.end() ? -1 : static_cast<int>(it - names.begin());
    };
    for (const char* req : {"patient", "visit", "thigh", "shank"})
        if (col(req) < 0)
            throw Error(fmt::format("{}:{}", path, records.front().line),
                        fmt::format("the header has no column '{}' (needed: patient,visit,thigh,shank; optional: side, "
                                    "calibration, or calibration_thigh,calibration_shank)",
                                    req));
    const std::set<std::string> known{"patient", "visit", "side", "thigh", "shank", "calibration", "calibration_thigh",
                                      "calibration_shank"};
    for (const auto& n : names)
        if (!known.count(n)) m.ignored_columns.push_back(n.empty() ? "(unnamed)" : n);
    const int c_p = col("patient"), c_v = col("visit"), c_t = col("thigh"), c_s = col("shank"),
              c_c = col("calibration"), c_ct = col("calibration_thigh"), c_cs = col("calibration_shank"), c_side = col("side");
    if ((c_ct < 0) != (c_cs < 0))
        throw Error(path, "the header has only one of calibration_thigh and calibration_shank: give both");
    const fs::path dir = fs::path(path).parent_path();
    std::map<std::string, std::size_t> seen;  // output name -> row
    for (std::size_t r = 1; r < records.size(); ++r) {
        const auto& rec = records[r];
        BatchTrial t;
        t.row = r;
        t.where = fmt::format("{}:{}", path, rec.line);
        auto get = [&](int c) {
            return c >= 0 && static_cast<std::size_t>(c) < rec.fields.size() ? rec.fields[static_cast<std::size_t>(c)]
                                                                             : std::string();
        };
        t.patient = get(c_p);
        t.visit = get(c_v);
        t.thigh = get(c_t);
        t.shank = get(c_s);
        t.calibration = get(c_c);
        t.cal_thigh = get(c_ct);
        t.cal_shank = get(c_cs);
        t.thigh_path = resolve(dir, t.thigh);
        t.shank_path = resolve(dir, t.shank);
        t.calibration_path = resolve(dir, t.calibration);
        t.cal_thigh_path = resolve(dir, t.cal_thigh);
        t.cal_shank_path = resolve(dir, t.cal_shank);
        const std::string side = lower(trim(get(c_side)));
        t.side = knee_side_from_string(side);
        t.name = safe_name(t.patient) + "_" + safe_name(t.visit);
        if (rec.fields.size() != names.size())
            t.error = fmt::format("{} fields, the header has {}", rec.fields.size(), names.size());
        else if (t.patient.empty() || t.visit.empty())
            t.error = fmt::format("no {}", t.patient.empty() ? "patient" : "visit");
        else if (!side.empty() && !t.side)
            t.error = fmt::format("side '{}' is not left or right (empty: not known)", get(c_side).substr(0, 40));
        else if (t.thigh.empty() || t.shank.empty())
            t.error = fmt::format("no {} file", t.thigh.empty() ? "thigh" : "shank");
        else if (!t.calibration.empty() && (!t.cal_thigh.empty() || !t.cal_shank.empty()))
            t.error = "give either calibration (a calibration.json) or calibration_thigh/calibration_shank (a "
                      "calibration recording), not both";
        else if (t.cal_thigh.empty() != t.cal_shank.empty())
            t.error = fmt::format("calibration_{} is empty: a calibration recording needs both files",
                                  t.cal_thigh.empty() ? "thigh" : "shank");
        // A repeated output folder fails the later row, whatever else is wrong with it.
        if (auto it = seen.find(t.name); it != seen.end()) {
            t.error = fmt::format("patient and visit give the same output folder {} as row {}", t.name, it->second);
            t.owns_folder = false;
        } else {
            seen.emplace(t.name, t.row);
        }
        m.trials.push_back(std::move(t));
    }
    if (m.trials.empty()) throw Error(path, "the manifest has a header but no trials");
    return m;
}

std::string summary_csv(const std::vector<SummaryRow>& rows) {
    std::string text = detail::summary_header();
    for (const auto& r : rows) text += detail::summary_line(r);
    return text;
}

}  // namespace kneeimu
