// The report stage: one self-contained HTML page, SVG figures, numbers equal to gait.json, and
// errors for bad input with no output left behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kneeimu/error.hpp"
#include "kneeimu/html_report.hpp"
#include "report/html_model.hpp"
#include "support/command.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using kneeimu::test::run_cli;
using kneeimu::test::slurp;

void spit(const fs::path& p, const std::string& s) { kneeimu::test::write_file(p, s); }

std::size_t count(const std::string& s, const std::string& what) {
    std::size_t n = 0;
    for (auto k = s.find(what); k != std::string::npos; k = s.find(what, k + 1)) ++n;
    return n;
}

// Minimal XML well-formedness: declaration, balanced and properly nested tags, quoted attributes,
// no stray '<' or '&'.
::testing::AssertionResult well_formed_xml(const std::string& x) {
    std::vector<std::string> stack;
    std::size_t k = 0, roots = 0;
    if (x.rfind("<?xml", 0) == 0) k = x.find("?>") + 2;
    while (k < x.size()) {
        const std::size_t lt = x.find('<', k);
        const std::string text = x.substr(k, lt == std::string::npos ? std::string::npos : lt - k);
        for (std::size_t a = text.find('&'); a != std::string::npos; a = text.find('&', a + 1)) {
            static const std::regex ent("^&(amp|lt|gt|quot|apos|#[0-9]+|#x[0-9a-fA-F]+);");
            if (!std::regex_search(text.substr(a, 12), ent)) return ::testing::AssertionFailure() << "bare & near " << a;
        }
        if (lt == std::string::npos) break;
        const std::size_t gt = x.find('>', lt);
        if (gt == std::string::npos) return ::testing::AssertionFailure() << "unterminated tag at " << lt;
        std::string tag = x.substr(lt + 1, gt - lt - 1);
        if (tag.find('<') != std::string::npos) return ::testing::AssertionFailure() << "'<' inside tag at " << lt;
        if (count(tag, "\"") % 2) return ::testing::AssertionFailure() << "unbalanced quotes: <" << tag << ">";
        if (tag[0] == '/') {
            const std::string name = tag.substr(1);
            if (stack.empty() || stack.back() != name)
                return ::testing::AssertionFailure() << "</" << name << "> closes " << (stack.empty() ? "nothing" : stack.back());
            stack.pop_back();
        } else if (tag.back() != '/') {
            const std::string name = tag.substr(0, tag.find_first_of(" \n\t"));
            if (stack.empty()) ++roots;
            stack.push_back(name);
        } else if (stack.empty()) {
            ++roots;
        }
        k = gt + 1;
    }
    if (!stack.empty()) return ::testing::AssertionFailure() << "<" << stack.back() << "> not closed";
    if (roots != 1) return ::testing::AssertionFailure() << roots << " root elements";
    return ::testing::AssertionSuccess();
}

json at(const json& root, const std::string& path) {
    const json* j = &root;
    std::stringstream ss(path);
    std::string k;
    while (std::getline(ss, k, '.')) {
        if (j->is_array()) {
            const auto i = std::stoul(k);
            if (i >= j->size()) return nullptr;
            j = &(*j)[i];
        } else if (j->is_object() && j->contains(k)) {
            j = &(*j)[k];
        } else {
            return nullptr;
        }
    }
    return *j;
}

std::string unescape(std::string s) {
    for (const auto& [a, b] : std::vector<std::pair<std::string, std::string>>{{"&quot;", "\""}, {"&lt;", "<"}, {"&gt;", ">"}, {"&#39;", "'"}, {"&amp;", "&"}})
        for (auto k = s.find(a); k != std::string::npos; k = s.find(a, k + b.size())) s.replace(k, a.size(), b);
    return s;
}

// One simulated trial through the whole command line, shared by the tests.
class Report : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        tmp_ = std::make_unique<kneeimu::test::TempDir>("report");
        dir_ = tmp_->dir;
        const auto r = run_cli("demo -o " + dir_.string());
        ASSERT_EQ(r.status, 0) << r.out;
        // Both knees (the same leg twice: the structure is what is tested).
        const auto g = run_cli("gait --angles " + p("angles.csv") + " --angles-right " + p("angles.csv") + " -o " +
                           p("gait2.json") + " --report " + p("both.html"));
        ASSERT_EQ(g.status, 0) << g.out;
        // A sit-to-stand trial (same mounting as the demo's calibration).
        for (const std::string& args :
             {"simulate --motion sit-to-stand --duration 25 --mounting random --mounting-seed 7 -o " + p("sts"),
              "angle --calibration " + p("calibration.json") + " --thigh " + p("sts_thigh.txt") + " --shank " +
                  p("sts_shank.txt") + " -o " + p("sts.csv"),
              "gait --angles " + p("sts.csv") + " -o " + p("sts.json") + " --report " + p("sts.html")}) {
            const auto r = run_cli(args);
            ASSERT_EQ(r.status, 0) << args << "\n" << r.out;
        }
    }
    static void TearDownTestSuite() { tmp_.reset(); }
    static std::string p(const std::string& n) { return (dir_ / n).string(); }
    static fs::path dir_;
    static std::unique_ptr<kneeimu::test::TempDir> tmp_;
};
fs::path Report::dir_;
std::unique_ptr<kneeimu::test::TempDir> Report::tmp_;

TEST_F(Report, DemoWritesTheReportAndFigures) {
    for (const char* f : {"report.html", "report_angle.svg", "report_cycle.svg", "gait.json"})
        EXPECT_TRUE(fs::exists(p(f))) << f;
}

TEST_F(Report, HtmlIsSelfContained) {
    const std::string h = slurp(p("report.html"));
    static const std::regex remote(R"re((src|href)\s*=\s*["']?\s*(https?:)?//)re", std::regex::icase);
    EXPECT_FALSE(std::regex_search(h, remote)) << "a remote src/href";
    EXPECT_EQ(count(h, "<script src"), 0u);
    EXPECT_EQ(count(h, "rel=\"stylesheet\""), 0u);
    EXPECT_EQ(count(h, "@import"), 0u);
    // uPlot inlined, byte for byte (apart from the </ escape).
    const std::string js(kneeimu::detail::uplot_js());
    ASSERT_GT(js.size(), 20000u);
    EXPECT_NE(h.find(js.substr(0, 2000)), std::string::npos);
    EXPECT_NE(h.find(js.substr(js.size() - 2000)), std::string::npos);
    EXPECT_NE(h.find(std::string(kneeimu::detail::uplot_css()).substr(0, 200)), std::string::npos);
    EXPECT_NE(h.find("@media print"), std::string::npos);
    EXPECT_NE(h.find("Kadaba"), std::string::npos);
    EXPECT_NE(h.find("J Orthop Res 1990"), std::string::npos);
    for (const char* id : {"id=\"chart-angle\"", "id=\"chart-cycle-knee\"", "id=\"calibration\"", "id=\"gait\""})
        EXPECT_NE(h.find(id), std::string::npos) << id;
    EXPECT_EQ(count(h, "</html>"), 1u);
}

// Every number with a data-key equals gait.json: the value exactly, the text as formatted.
std::map<std::string, int> expect_numbers_equal(const std::string& h, const json& g, std::size_t& n) {
    static const std::regex cell(R"re(data-key="([^"]+)" data-value="([^"]*)" data-decimals="([0-9]+)">([^<]*)<)re");
    std::map<std::string, int> seen;
    for (std::sregex_iterator it(h.begin(), h.end(), cell), end; it != end; ++it) {
        const std::string key = (*it)[1], value = unescape((*it)[2]), text = unescape((*it)[4]);
        const int dec = std::stoi((*it)[3]);
        const json v = at(g, key);
        EXPECT_EQ(json::parse(value), v) << key;
        if (v.is_number()) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.*f", dec, v.get<double>());
            EXPECT_EQ(text, buf) << key;
        }
        ++seen[key];
        ++n;
    }
    return seen;
}

TEST_F(Report, NumbersShownEqualGaitJson) {
    std::size_t n = 0;
    auto seen = expect_numbers_equal(slurp(p("report.html")), json::parse(slurp(p("gait.json"))), n);
    EXPECT_GT(n, 40u);
    for (const char* k : {"stride_count", "cadence_steps_per_min", "stride_time_s.mean", "peak_swing_flexion_deg.sd",
                          "strides.0.stance_percent"})
        EXPECT_EQ(seen[k], 1) << k;
}

TEST_F(Report, BothKneesSideBySideWithSymmetry) {
    const std::string h = slurp(p("both.html"));
    EXPECT_NE(h.find("id=\"chart-cycle-left\""), std::string::npos);
    EXPECT_NE(h.find("id=\"chart-cycle-right\""), std::string::npos);
    EXPECT_NE(h.find("data-key=\"symmetry_index_percent.stride_time\""), std::string::npos);
    EXPECT_NE(h.find("data-key=\"right.peak_swing_flexion_deg.mean\""), std::string::npos);
    const std::string svg = slurp(p("both_cycle.svg"));
    EXPECT_TRUE(well_formed_xml(svg));
    EXPECT_EQ(count(svg, "class=\"mean\""), 2u);
}

TEST_F(Report, SitToStandHasItsOwnSection) {
    const std::string h = slurp(p("sts.html"));
    const json g = json::parse(slurp(p("sts.json")));
    ASSERT_GE(g["sit_to_stand"]["repetition_count"].get<int>(), 3);
    EXPECT_NE(h.find("id=\"sit-to-stand\""), std::string::npos);
    std::size_t n = 0;
    auto seen = expect_numbers_equal(h, g, n);
    EXPECT_EQ(seen["sit_to_stand.repetition_count"], 1);
    EXPECT_EQ(seen["sit_to_stand.repetitions.0.duration_s"], 1);
    EXPECT_TRUE(well_formed_xml(slurp(p("sts_cycle.svg"))));  // no strides: says so
    EXPECT_NE(slurp(p("sts_cycle.svg")).find("no accepted strides"), std::string::npos);
}

TEST_F(Report, SvgFiguresAreWellFormedWithTheirSeries) {
    const std::string a = slurp(p("report_angle.svg")), c = slurp(p("report_cycle.svg"));
    EXPECT_TRUE(well_formed_xml(a));
    EXPECT_TRUE(well_formed_xml(c));
    for (const char* s : {"id=\"fused\"", "id=\"gyr-only\"", "id=\"acc-only\"", "class=\"flag-repaired\"", "class=\"flag-gyro-only\""})
        EXPECT_NE(a.find(s), std::string::npos) << s;
    // The demo has 1 % packet loss: repaired gaps are marked.
    EXPECT_GT(count(a, "<rect x="), 10u);
    const json g = json::parse(slurp(p("gait.json")));
    for (const char* s : {"class=\"mean\"", "class=\"sd-band\"", "class=\"normative-band\"", "class=\"normative-mean\""})
        EXPECT_EQ(count(c, s), 1u) << s;
    EXPECT_EQ(count(c, "class=\"stride\""), g["strides"].size());
    EXPECT_GT(g["strides"].size(), 10u);
}

TEST_F(Report, NormativeBandFollowsTheNormalPattern) {
    using kneeimu::normative_at;
    EXPECT_LE(normative_at(0).mean_deg, 5);
    EXPECT_GE(normative_at(12).mean_deg, 15);
    EXPECT_LE(normative_at(40).mean_deg, 5);
    EXPECT_NEAR(normative_at(60).mean_deg, 37.5, 2.5);
    double peak = 0, at_pct = 0;
    for (int i = 0; i <= 100; ++i)
        if (normative_at(i).mean_deg > peak) peak = normative_at(i).mean_deg, at_pct = i;
    EXPECT_GE(peak, 60);
    EXPECT_LE(peak, 65);
    EXPECT_GE(at_pct, 70);
    EXPECT_LE(at_pct, 75);
}

// Bad inputs: an error naming the file and the reason, and no output (an existing one untouched).
TEST_F(Report, BadInputsGiveErrorsAndNoOutput) {
    const fs::path bad = dir_ / "bad";
    fs::create_directories(bad);
    const std::string out = (bad / "r.html").string();
    auto expect_error = [&](const kneeimu::ReportInputs& in, const std::string& where, const std::string& what) {
        try {
            kneeimu::write_report(in, out);
            ADD_FAILURE() << "no error for " << where;
        } catch (const kneeimu::Error& e) {
            EXPECT_NE(e.where().find(where), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
        }
        EXPECT_FALSE(fs::exists(out));
        EXPECT_FALSE(fs::exists(bad / "r_angle.svg"));
        EXPECT_FALSE(fs::exists(bad / "r_cycle.svg"));
        for (const auto& e : fs::directory_iterator(bad))
            EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
    };
    const std::string angles = p("angles.csv"), gait = p("gait.json");
    expect_error({.angles_csv = (bad / "none.csv").string()}, "none.csv", "no such file");
    spit(bad / "nonum.csv", "time_s,knee_flexion_deg,flags\n0.00,1.0,0\n0.01,abc,0\n");
    expect_error({.angles_csv = (bad / "nonum.csv").string()}, "nonum.csv:3", "not a number");
    spit(bad / "nocol.csv", "time,angle\n0,1\n1,2\n");
    expect_error({.angles_csv = (bad / "nocol.csv").string()}, "nocol.csv", "missing column 'time_s'");
    spit(bad / "back.csv", "time_s,knee_flexion_deg\n0.02,1\n0.01,2\n");
    expect_error({.angles_csv = (bad / "back.csv").string()}, "back.csv:3", "does not increase");
    spit(bad / "trunc.json", slurp(gait).substr(0, 500));
    expect_error({.angles_csv = angles, .gait_json = (bad / "trunc.json").string()}, "trunc.json", "not valid JSON");
    spit(bad / "other.json", "{\"a\": 1}");
    expect_error({.angles_csv = angles, .gait_json = (bad / "other.json").string()}, "other.json", "not a kneeimu gait file");
    json g = json::parse(slurp(gait));
    g["mean_curve_deg"] = json::array({1, 2, 3});
    spit(bad / "short.json", g.dump());
    expect_error({.angles_csv = angles, .gait_json = (bad / "short.json").string()}, "short.json", "101 points");
    expect_error({.angles_csv = angles, .gait_json = gait, .calibration_json = (bad / "none.json").string()}, "none.json",
                 "no such file");
    // An existing report stays as it was.
    spit(out, "old");
    EXPECT_THROW(kneeimu::write_report({.angles_csv = (bad / "nonum.csv").string()}, out), kneeimu::Error);
    EXPECT_EQ(slurp(out), "old");
    fs::remove(out);
}

TEST_F(Report, CommandLineErrorsExitOneWithoutOutput) {
    const fs::path bad = dir_ / "cli";
    fs::create_directories(bad);
    spit(bad / "nonum.csv", "time_s,knee_flexion_deg\n0.00,1.0\n0.01,x\n");
    const std::string out = (bad / "r.html").string();
    auto r = run_cli("report --angles " + (bad / "nonum.csv").string() + " -o " + out);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("kneeimu: error: " + (bad / "nonum.csv").string() + ":3:"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(out));
    r = run_cli("report --angles " + p("angles.csv") + " --gait " + (bad / "missing.json").string() + " -o " + out);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("missing.json"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(out));
    // The output never overwrites an input.
    r = run_cli("report --angles " + p("angles.csv") + " -o " + p("angles.csv"));
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(slurp(p("angles.csv")).find("time_s"), std::string::npos);
    // angle --report: the same report from the angles just written.
    r = run_cli("angle --calibration " + p("calibration.json") + " --thigh " + p("walk_thigh.txt") + " --shank " +
            p("walk_shank.txt") + " -o " + (bad / "a.csv").string() + " --report " + (bad / "a.html").string());
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(fs::exists(bad / "a.html"));
    EXPECT_TRUE(fs::exists(bad / "a_angle.svg"));
    EXPECT_FALSE(fs::exists(bad / "a_cycle.svg"));
    EXPECT_NE(slurp(bad / "a.html").find("id=\"calibration\""), std::string::npos);
}


// `root` with the value at `field` (named as load_gait_json names it: "a.b[2].c") set to `v`.
json with_field(json root, const std::string& field, const json& v) {
    json* at = &root;
    std::string dotted = field;
    for (auto& c : dotted) c = (c == '[' || c == ']') ? '.' : c;
    std::stringstream ss(dotted);
    for (std::string k; std::getline(ss, k, '.');)
        if (!k.empty()) at = at->is_array() ? &(*at)[std::stoul(k)] : &(*at)[k];
    *at = v;
    return root;
}

// The report of `angles` with gait.json `g` (written to d/g.json) into d/r.html: the error's
// message ("" when written).
std::string report_error(const json& g, const fs::path& d, const std::string& angles) {
    spit(d / "g.json", g.dump());
    try {
        kneeimu::write_report({.angles_csv = angles, .gait_json = (d / "g.json").string()}, (d / "r.html").string());
    } catch (const kneeimu::Error& e) {
        EXPECT_EQ(e.where(), (d / "g.json").string());
        return e.what();
    }
    return "";
}

// ---- Hostile input (issue 18): nothing from an input file reaches the page as markup. ----

namespace hostile {

const std::vector<std::string> kPayloads = {
    "<script>window.__pwned=1</script>", "<img src=x onerror=\"window.__pwned=2\">", "\"><img src=x onerror=alert(3)>",
    "'><svg onload=alert(4)>", "</script><script>alert(5)</script><!--", "<!--<script>alert(6)</script>-->"};

// Every string of a JSON value (and a new key in every object) replaced by a payload.
json poison(const json& v, std::size_t& n) {
    if (v.is_string()) return kPayloads[n++ % kPayloads.size()];
    if (v.is_array()) {
        json a = json::array();
        for (const auto& x : v) a.push_back(poison(x, n));
        return a;
    }
    if (v.is_object()) {
        json o = json::object();
        for (const auto& [k, x] : v.items()) o[k] = poison(x, n);
        o[kPayloads[n % kPayloads.size()]] = kPayloads[(n + 1) % kPayloads.size()];
        n += 2;
        return o;
    }
    return v;
}

// gait.json's words (its enums) are read as enum values: a poisoned one is refused at load (see
// AWordGaitJsonDoesNotKnowIsAnErrorNamingTheField). Here they get their original word back, so
// that every other string stays poisoned.
const std::vector<std::string> kWordFields = {"swing_polarity", "activity", "reason", "type", "heel_strike_rule", "side"};
void restore_words(json& hostile, const json& original) {
    if (original.is_array()) {
        for (std::size_t i = 0; i < original.size() && i < hostile.size(); ++i) restore_words(hostile[i], original[i]);
    } else if (original.is_object()) {
        for (const auto& [k, v] : original.items()) {
            if (!hostile.contains(k)) continue;
            if (v.is_string() && std::find(kWordFields.begin(), kWordFields.end(), k) != kWordFields.end()) hostile[k] = v;
            else restore_words(hostile[k], v);
        }
    }
}

}  // namespace hostile

template <class T>
concept HtmlArgument = requires(const T& t) { kneeimu::detail::html_arg(t); };

TEST(ReportHtml, TheFormatterEscapesStringsAndOnlyMarkupIsRaw) {
    using kneeimu::detail::html;
    using kneeimu::detail::Html;
    EXPECT_EQ(html("<td>{}</td>", std::string("<a href='x'>\"&")).s, "<td>&lt;a href=&#39;x&#39;&gt;&quot;&amp;</td>");
    EXPECT_EQ(html("{}|{}", std::string_view("<b>"), "<i>").s, "&lt;b&gt;|&lt;i&gt;");
    EXPECT_EQ(html("{:.2f} {}", 3.14159, std::size_t{7}).s, "3.14 7");
    EXPECT_EQ(html("<p>{}</p>", Html{"<b>own</b>"}).s, "<p><b>own</b></p>");
    EXPECT_EQ(html("<p>{}</p>", kneeimu::detail::markup("<i>x</i>")).s, "<p><i>x</i></p>");
    // A JSON value must be type-checked first: passing one does not compile.
    static_assert(!HtmlArgument<json>);
    static_assert(HtmlArgument<std::string> && HtmlArgument<double> && HtmlArgument<kneeimu::detail::Html>);
    // A number cell: fixed decimals, "–" when undetermined (null in data-value).
    EXPECT_EQ(kneeimu::detail::cell("a.b", 1.25, 1).s, R"(<td class="num" data-key="a.b" data-value="1.25" data-decimals="1">1.2</td>)");
    EXPECT_EQ(kneeimu::detail::cell("n", NAN, 2).s, "<td class=\"num\" data-key=\"n\" data-value=\"null\" data-decimals=\"2\">\xE2\x80\x93</td>");
    EXPECT_EQ(kneeimu::detail::cell("c", std::size_t{12}, 0).s, R"(<td class="num" data-key="c" data-value="12" data-decimals="0">12</td>)");
}

TEST(ReportHtml, ScriptJsonHasNoMarkupAndParsesBack) {
    const json j = {{"a", "</script><script>alert(1)</script><!-- & >"}, {"b", json::array({1.5, nullptr})}};
    const std::string s = kneeimu::detail::script_json(j);
    EXPECT_EQ(s.find('<'), std::string::npos) << s;
    EXPECT_EQ(s.find('>'), std::string::npos) << s;
    EXPECT_EQ(s.find('&'), std::string::npos) << s;
    EXPECT_EQ(json::parse(s), j);
}

TEST_F(Report, HostileStringsInEveryInputAreShownAsText) {
    const fs::path d = dir_ / "hostile";
    fs::create_directories(d);
    std::size_t n = 0;
    json g = json::parse(slurp(p("gait.json")));
    g["excluded_strides"] = json::array({{{"bout", 0}, {"start_s", 10.0}, {"end_s", 10.4}, {"reason", "stride_time_too_short"}}});
    g["excluded_stride_count"] = 1;
    g["stair_bouts"] = json::array({{{"type", "stair_descent"}, {"start_s", 20}, {"end_s", 25}, {"stride_count", 4}}});
    json hg = hostile::poison(g, n);
    hg["kneeimu_gait_version"] = 1;
    hostile::restore_words(hg, g);
    const json c = json::parse(slurp(p("calibration.json")));
    json hc = hostile::poison(c, n);
    hc["format"] = "kneeimu-calibration";
    if (c.contains("side")) hc["side"] = c["side"];  // a word, checked at load like gait.json's
    hc["quality"]["problems"] = json::array({hostile::kPayloads[0], hostile::kPayloads[4]});
    // File names with markup too (no '/' possible), and an angles.csv column named with markup.
    const std::string name = "x\"'><img src=x onerror=alert(9)>";
    spit(d / ("g" + name + ".json"), hg.dump());
    spit(d / ("c" + name + ".json"), hc.dump());
    std::string angles = slurp(p("angles.csv"));
    angles.replace(angles.find('\n'), 1, ",<script>alert(7)</script>\n");
    for (std::size_t k = angles.find('\n') + 1; (k = angles.find('\n', k)) != std::string::npos; k += 3) angles.replace(k, 1, ",0\n");
    spit(d / ("a" + name + ".csv"), angles);
    const std::string out = (d / "r.html").string();
    kneeimu::write_report({.angles_csv = (d / ("a" + name + ".csv")).string(),
                           .gait_json = (d / ("g" + name + ".json")).string(),
                           .calibration_json = (d / ("c" + name + ".json")).string(),
                           .title = hostile::kPayloads[4] + hostile::kPayloads[1]},
                          out);
    const std::string h = slurp(out);
    // Only the page's own markup: its 3 script elements, no img/svg, no event-handler attribute.
    EXPECT_EQ(count(h, "<script"), 3u);
    EXPECT_EQ(count(h, "<img"), 0u);
    EXPECT_EQ(count(h, "<svg"), 0u);
    static const std::regex handler(R"re(<[a-zA-Z][^>]*\son[a-z]+\s*=)re");
    EXPECT_FALSE(std::regex_search(h, handler)) << "an event-handler attribute in a tag";
    EXPECT_NE(h.find("stride shorter than 0.60 s"), std::string::npos);  // the reason, in words
    EXPECT_EQ(count(h, "</script>"), 3u);
    EXPECT_EQ(count(h, "<!--"), 0u);
    // The hostile text is on the page, escaped (calibration problems, reasons, title, file names).
    EXPECT_NE(h.find("&lt;script&gt;window.__pwned=1&lt;/script&gt;"), std::string::npos);
    EXPECT_NE(h.find("x&quot;&#39;&gt;&lt;img src=x onerror=alert(9)&gt;"), std::string::npos);
    EXPECT_GT(count(h, "&lt;img src=x onerror=&quot;window.__pwned=2&quot;&gt;"), 1u);
    for (const char* svg : {"r_angle.svg", "r_cycle.svg"}) {
        const std::string s = slurp(d / svg);
        EXPECT_TRUE(well_formed_xml(s)) << svg;
        EXPECT_EQ(count(s, "<script"), 0u) << svg;
        EXPECT_EQ(count(s, "<img"), 0u) << svg;
    }
}

TEST_F(Report, AStringWhereGaitJsonHasANumberIsAnErrorNamingTheField) {
    const fs::path d = dir_ / "wrongtype";
    fs::create_directories(d);
    const json good = json::parse(slurp(p("gait.json")));
    ASSERT_FALSE(good["walk_over_time"]["windows"].empty());
    // Fields named as load_gait_json names them (array elements in brackets, as test_filesystem asserts).
    for (const std::string key : {"excluded_stride_count", "walk_over_time.windows[0].end_s", "stride_time_s.mean",
                                  "cadence_steps_per_min", "strides[1].stance_percent", "parameters.min_stride_s",
                                  "mean_curve_deg[7]", "strides[2].end_s", "sit_to_stand.repetition_count"}) {
        json g = good;
        if (key == "parameters.min_stride_s") {  // shown in an exclusion reason
            g["excluded_strides"] = json::array({{{"bout", 0}, {"start_s", 1.0}, {"end_s", 1.2}, {"reason", "stride_time_too_short"}}});
            g["excluded_stride_count"] = 1;
        }
        const std::string gp = (d / "g.json").string();
        EXPECT_EQ(report_error(with_field(g, key, "<img src=x onerror=alert(1)>"), d, p("angles.csv")),
                  gp + ": " + key + ": expected a number");
        EXPECT_FALSE(fs::exists(d / "r.html")) << key;
        EXPECT_FALSE(fs::exists(d / "r_angle.svg")) << key;
    }
    // An object where the report descends into one: named too.
    json g = good;
    g["walk_over_time"]["windows"][0] = "<script>alert(1)</script>";
    spit(d / "g.json", g.dump());
    const auto r = run_cli("report --angles " + p("angles.csv") + " --gait " + (d / "g.json").string() + " -o " + (d / "r.html").string());
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.out, "kneeimu: error: " + (d / "g.json").string() + ": walk_over_time.windows[0]: expected an object\n");
}

// gait.json's words are enum values: one no enum has is refused at load, naming the field, and
// nothing is written (before: shown escaped; now it cannot reach the page at all).
TEST_F(Report, AWordGaitJsonDoesNotKnowIsAnErrorNamingTheField) {
    const fs::path d = dir_ / "wrongword";
    fs::create_directories(d);
    json good = json::parse(slurp(p("gait.json")));
    good["excluded_strides"] = json::array({{{"bout", 0}, {"start_s", 1.0}, {"end_s", 1.2}, {"reason", "missing_toe_off"}}});
    good["excluded_stride_count"] = 1;
    good["stair_bouts"] = json::array({{{"type", "stair_ascent"}, {"start_s", 20}, {"end_s", 25}, {"stride_count", 4}}});
    ASSERT_FALSE(good["strides"].empty());
    ASSERT_FALSE(good["events"].empty());
    const std::string payload = hostile::kPayloads[1];
    for (const std::string key : {"excluded_strides[0].reason", "strides[0].activity", "stair_bouts[0].type", "events[0].type",
                                  "swing_polarity", "parameters.heel_strike_rule"}) {
        EXPECT_EQ(report_error(with_field(good, key, payload), d, p("angles.csv")),
                  (d / "g.json").string() + ": " + key + ": unknown word '" + payload + "'");
        EXPECT_FALSE(fs::exists(d / "r.html")) << key;
    }
    EXPECT_EQ(report_error(good, d, p("angles.csv")), "");
    EXPECT_NE(slurp(d / "r.html").find("no toe-off found in the stride"), std::string::npos);
}

TEST_F(Report, ChartDataIsParsedJsonAndThePageHasAContentSecurityPolicy) {
    const std::string h = slurp(p("report.html"));
    const std::string open = "<script type=\"application/json\" id=\"kneeimu-data\">";
    const auto a = h.find(open);
    ASSERT_NE(a, std::string::npos);
    const auto b = h.find("</script>", a);
    const json d = json::parse(h.substr(a + open.size(), b - a - open.size()));
    EXPECT_EQ(d["angles"]["t"].size(), d["angles"]["fused"].size());
    EXPECT_GT(d["angles"]["t"].size(), 1000u);
    EXPECT_EQ(d["sides"].size(), 1u);
    EXPECT_EQ(d["sides"][0]["mean"].size(), 101u);
    EXPECT_NE(h.find("JSON.parse(document.getElementById(\"kneeimu-data\").textContent)"), std::string::npos);
    // CSP: nothing from the network, only the two scripts carrying this page's nonce.
    static const std::regex csp(
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; script-src 'nonce-([0-9a-f]{32})'; "
        "style-src 'unsafe-inline'; img-src data:; base-uri 'none'; form-action 'none'\">");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(h, m, csp));
    EXPECT_EQ(count(h, "<script nonce=\"" + m[1].str() + "\">"), 2u);
    EXPECT_EQ(count(h, "<script"), 3u);
    EXPECT_LT(a, h.find("<script nonce="));
    // A fresh nonce for each page.
    const std::string nonce = m[1].str(), other = slurp(p("both.html"));
    ASSERT_TRUE(std::regex_search(other, m, csp));
    EXPECT_NE(m[1].str(), nonce);
}

// issue 18 item 5: a failing report changes none of its outputs (checked before anything is written).
TEST_F(Report, AnOutputThatIsADirectoryChangesNothing) {
    const fs::path d = dir_ / "outdir";
    fs::create_directories(d / "r.html");
    spit(d / "r_angle.svg", "old angle");
    spit(d / "r_cycle.svg", "old cycle");
    const auto r = run_cli("report --angles " + p("angles.csv") + " --gait " + p("gait.json") + " -o " + (d / "r.html").string());
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_EQ(r.out, "kneeimu: error: " + (d / "r.html").string() + ": is a directory\n");
    EXPECT_EQ(slurp(d / "r_angle.svg"), "old angle");
    EXPECT_EQ(slurp(d / "r_cycle.svg"), "old cycle");
    EXPECT_TRUE(fs::is_directory(d / "r.html"));
    // The same for a figure path that is a directory: the page is not written either.
    fs::remove_all(d);
    fs::create_directories(d / "r_cycle.svg");
    const auto r2 = run_cli("report --angles " + p("angles.csv") + " --gait " + p("gait.json") + " -o " + (d / "r.html").string());
    EXPECT_EQ(r2.status, 1) << r2.out;
    EXPECT_FALSE(fs::exists(d / "r.html"));
    EXPECT_FALSE(fs::exists(d / "r_angle.svg"));
    // A missing folder: an error before anything.
    const auto r3 = run_cli("report --angles " + p("angles.csv") + " -o " + (d / "nofolder" / "r.html").string());
    EXPECT_EQ(r3.status, 1) << r3.out;
    EXPECT_NE(r3.out.find("its folder does not exist"), std::string::npos) << r3.out;
    std::size_t tmp = 0;
    for (const auto& e : fs::recursive_directory_iterator(d)) tmp += e.path().string().find(".tmp-") != std::string::npos;
    EXPECT_EQ(tmp, 0u);
}

}  // namespace
