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
#include "kneeimu/calibration.hpp"
#include "kneeimu/gait.hpp"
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
    // The accelerometer-only estimate is not drawn (issue 15.6: AngleFigureDrawsNoAccelerometerTrace...).
    for (const char* s : {"id=\"fused\"", "id=\"gyr-only\"", "class=\"flag-repaired\"", "class=\"flag-gyro-only\""})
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
    EXPECT_EQ(r3.out, "kneeimu: error: " + (d / "nofolder" / "r.html").string() + ": its folder " + (d / "nofolder").string() +
                          " does not exist\n");
    std::size_t tmp = 0;
    for (const auto& e : fs::recursive_directory_iterator(d)) tmp += e.path().string().find(".tmp-") != std::string::npos;
    EXPECT_EQ(tmp, 0u);
}


// ---- Issue 15.6: what the report says must match its inputs ----

// Every <text> of an SVG (x, y, anchor, font size inherited from its <g>, rotation) lies inside
// the viewBox by a conservative width estimate: 0.62 em per character (Helvetica/Arial glyphs
// are at most about 0.6 em wide except W and M); entities count as one character.
::testing::AssertionResult texts_fit(const std::string& svg) {
    std::smatch m;
    if (!std::regex_search(svg, m, std::regex(R"RE(viewBox="0 0 ([0-9.]+) ([0-9.]+)")RE")))
        return ::testing::AssertionFailure() << "no viewBox";
    const double W = std::stod(m[1]), H = std::stod(m[2]);
    std::vector<double> sizes{16};  // the browser default
    static const std::regex tag(R"(<(/?)(g|text)\b([^>]*)>)");
    std::size_t n = 0;
    for (auto it = std::sregex_iterator(svg.begin(), svg.end(), tag); it != std::sregex_iterator(); ++it) {
        const std::string attrs = (*it)[3];
        auto attr = [&](const char* name) -> std::string {
            std::smatch a;
            return std::regex_search(attrs, a, std::regex(std::string(" ") + name + R"RE(="([^"]*)")RE")) ? a[1].str() : "";
        };
        if ((*it)[2] == "g") {
            if ((*it)[1] == "/") sizes.pop_back();
            else if (attrs.empty() || attrs.back() != '/') sizes.push_back(attr("font-size").empty() ? sizes.back() : std::stod(attr("font-size")));
            continue;
        }
        if ((*it)[1] == "/") continue;
        const double fs = attr("font-size").empty() ? sizes.back() : std::stod(attr("font-size"));
        const std::size_t from = static_cast<std::size_t>(it->position(0) + it->length(0));
        std::string content = svg.substr(from, svg.find("</text>", from) - from);
        content = std::regex_replace(content, std::regex("&[#a-zA-Z0-9]+;"), "e");
        std::size_t chars = 0;
        for (unsigned char c : content) chars += (c & 0xC0) != 0x80;
        const double w = 0.62 * fs * static_cast<double>(chars) * (attr("font-weight") == "bold" ? 1.0 : 1.0);
        double x, y;
        const std::string tr = attr("transform");
        const bool rotated = tr.find("rotate(-90)") != std::string::npos;
        if (rotated) {
            std::smatch t;
            std::regex_search(tr, t, std::regex(R"(translate\(([-0-9.]+),([-0-9.]+)\))"));
            x = std::stod(t[1]), y = std::stod(t[2]);
        } else {
            x = std::stod(attr("x")), y = std::stod(attr("y"));
        }
        const std::string anchor = attr("text-anchor");
        const double a = anchor == "middle" ? w / 2 : anchor == "end" ? w : 0.0;  // extent before the anchor point
        const double lo = (rotated ? y - (w - a) : x - a), hi = lo + w;         // along the text
        const double extent = rotated ? H : W;
        if (lo < 0 || hi > extent || (rotated ? (x - fs < 0 || x > W) : (y - fs < 0 || y > H)))
            return ::testing::AssertionFailure() << "text '" << content << "' at (" << x << ", " << y << "), " << w
                                                 << " px wide, outside the " << W << " x " << H << " viewBox";
        ++n;
    }
    if (n == 0) return ::testing::AssertionFailure() << "no text";
    return ::testing::AssertionSuccess();
}

std::string h1_of(const std::string& html) {
    std::smatch m;
    return std::regex_search(html, m, std::regex("<h1>([^<]*)</h1>")) ? m[1].str() : "";
}

TEST_F(Report, EveryTextOfTheFiguresFitsInItsViewBox) {
    const std::string long_title(300, 'W');
    ASSERT_EQ(run_cli("report --angles " + p("angles.csv") + " --gait " + p("gait.json") + " --title " + long_title + " -o " +
                      p("long.html")).status, 0);
    for (const char* f : {"report_cycle.svg", "report_angle.svg", "both_cycle.svg", "both_angle.svg", "sts_angle.svg",
                          "long_cycle.svg", "long_angle.svg"}) {
        const std::string svg = slurp(dir_ / f);
        EXPECT_TRUE(texts_fit(svg)) << f;
        EXPECT_TRUE(well_formed_xml(svg)) << f;
    }
    // The legend's reference is there whole, on its own row if need be.
    EXPECT_NE(slurp(dir_ / "report_cycle.svg").find(">(Kadaba et al. 1990; Perry &amp; Burnfield 2010)</text>"), std::string::npos);
    // The check itself fails for a text past the edge.
    EXPECT_FALSE(texts_fit(R"(<svg viewBox="0 0 100 50"><text x="60" y="20" font-size="11">healthy adults</text></svg>)"));
}

TEST_F(Report, AngleFigureDrawsNoAccelerometerTraceAndItsRangeIsTheFusedAngles) {
    const std::string svg = slurp(dir_ / "report_angle.svg");
    EXPECT_EQ(svg.find("acc-only"), std::string::npos);
    EXPECT_NE(svg.find(R"RE(id="gyr-only" class="series" clip-path="url(#plot-area)")RE"), std::string::npos);
    // The y ticks span the fused angle with little more: the largest tick within one tick step above its peak.
    const auto a = kneeimu::load_angles_csv(p("angles.csv"));
    const double peak = *std::max_element(a.knee_flexion_deg.begin(), a.knee_flexion_deg.end());
    double top = -1e9;
    static const std::regex tick(R"(<text x="[0-9.]+" y="[0-9.]+" text-anchor="end">(-?[0-9.]+)</text>)");
    for (auto it = std::sregex_iterator(svg.begin(), svg.end(), tick); it != std::sregex_iterator(); ++it)
        top = std::max(top, std::stod((*it)[1]));
    EXPECT_GE(top, peak);
    EXPECT_LE(top, peak + 20.0);
}

TEST_F(Report, TitleIsTheRecordingsNameOrTheGivenOne) {
    using kneeimu::default_report_title;
    using kneeimu::recording_title;
    EXPECT_EQ(recording_title({"/d/S02-Trial-Walk-1-000_00B40C45.txt", "/d/S02-Trial-Walk-1-000_00B40C44.txt"}), "S02-Trial-Walk-1");
    EXPECT_EQ(recording_title({"", "/d/visit3_thigh.csv", "/d/visit3_shank.csv"}), "visit3");
    EXPECT_EQ(recording_title({"/d/thigh.csv", "/d/shank.csv"}), "");
    EXPECT_EQ(default_report_title("/out/P8_v1/angles.csv"), "P8_v1");
    EXPECT_EQ(default_report_title("/out/walk.csv"), "walk");
    // Without a title: the folder's name, not "angles".
    ASSERT_EQ(run_cli("report --angles " + p("angles.csv") + " -o " + p("untitled.html")).status, 0);
    EXPECT_EQ(h1_of(slurp(dir_ / "untitled.html")), "Knee flexion report (side unknown): " + dir_.filename().string());
    const auto r = run_cli("report --angles " + p("angles.csv") + " --title 'Patient 7, visit 2' -o " + p("titled.html"));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_EQ(h1_of(slurp(dir_ / "titled.html")), "Knee flexion report (side unknown): Patient 7, visit 2");
    EXPECT_NE(slurp(dir_ / "titled_angle.svg").find("Patient 7, visit 2"), std::string::npos);
}

TEST_F(Report, HeadingNamesTheSide) {
    for (const std::string side : {"left", "right"}) {
        const auto r = run_cli("report --angles " + p("angles.csv") + " --side " + side + " -o " + p(side + ".html"));
        ASSERT_EQ(r.status, 0) << r.out;
        EXPECT_EQ(h1_of(slurp(dir_ / (side + ".html"))).find("Knee flexion report (" + side + " knee): "), 0u);
        EXPECT_NE(slurp(dir_ / (side + "_angle.svg")).find("(" + side + " knee)"), std::string::npos);
    }
    EXPECT_NE(h1_of(slurp(dir_ / "both.html")).find("(left and right knee)"), std::string::npos);
    const auto bad = run_cli("report --angles " + p("angles.csv") + " --side Left -o " + p("x.html"));
    EXPECT_NE(bad.status, 0);
    EXPECT_FALSE(fs::exists(dir_ / "x.html"));
}

TEST_F(Report, WalkOverTimeWindowsLieWithinTheTrial) {
    // The demo's walk is 30 s and the window 60 s: the one window ends with the trial.
    const auto a = kneeimu::load_angles_csv(p("angles.csv"));
    const json g = json::parse(slurp(dir_ / "gait.json"));
    ASSERT_GT(g["walk_over_time"]["windows"][0]["end_s"].get<double>(), a.time_s.back());  // the case of the issue
    const std::string html = slurp(dir_ / "report.html");
    static const std::regex row(R"(<tr><td>([0-9.]+) \xE2\x80\x93 ([0-9.]+)( \(trial end; a 60 s window\))?</td>)");
    std::size_t n = 0;
    for (auto it = std::sregex_iterator(html.begin(), html.end(), row); it != std::sregex_iterator(); ++it, ++n) {
        EXPECT_GE(std::stod((*it)[1]), a.time_s.front());
        EXPECT_LE(std::stod((*it)[2]), a.time_s.back() + 0.05);
        EXPECT_TRUE((*it)[3].matched);
    }
    EXPECT_EQ(n, g["walk_over_time"]["windows"].size());
}

// A copy of the demo's calibration.json with quality figures replaced.
std::string calibration_with(const fs::path& from, const fs::path& to, const json& quality) {
    json c = json::parse(slurp(from));
    for (const auto& [k, v] : quality.items()) c["quality"][k] = v;
    spit(to, c.dump(2));
    return to.string();
}

std::string verdict_badge(const std::string& html) {
    std::smatch m;
    return std::regex_search(html, m, std::regex(R"(<span class="verdict [^"]*" data-key="calibration.quality.verdict" data-value="[^"]*">[^<]*</span>)"))
               ? m[0].str() : "";
}

TEST_F(Report, GoodBadgeOnlyWithMarginsToTheLimits) {
    // The demo's simulated calibration is far within every limit.
    const auto clear = kneeimu::detail::calibration_margins(kneeimu::load_calibration(p("calibration.json")).quality);
    for (const auto& m : clear) EXPECT_EQ(m.state, kneeimu::detail::MarginState::Clear) << m.name << " " << m.used;
    EXPECT_EQ(verdict_badge(slurp(dir_ / "report.html")),
              R"(<span class="verdict good" data-key="calibration.quality.verdict" data-value="good">good</span>)");
    // The real walk's figures (issue 15: residual 1.02 of 2.22 rad/s, 46 % of 60 %): accepted by
    // calibrate (verdict good), shown as near a limit.
    const std::string near = calibration_with(p("calibration.json"), dir_ / "near.json",
                                              {{"axis_rms_rad_s", 1.02}, {"motion_rms_rad_s", 2.22}, {"residual_ratio", 1.02 / 2.22}});
    ASSERT_EQ(run_cli("report --angles " + p("angles.csv") + " --calibration " + near + " -o " + p("near.html")).status, 0);
    const std::string html = slurp(dir_ / "near.html");
    EXPECT_EQ(verdict_badge(html),
              R"(<span class="verdict marginal" data-key="calibration.quality.verdict" data-value="good">good, near a limit</span>)");
    EXPECT_NE(html.find(R"(<tr class="near"><td>gyroscope residual / motion (hinge fit)</td><td class="num">0.46</td><td class="num">at most 0.60</td><td class="num">77 %</td>)"),
              std::string::npos);
    // Poor (kept with --force) stays poor.
    const std::string poor = calibration_with(p("calibration.json"), dir_ / "poor.json",
                                              {{"verdict", "poor"}, {"problems", {"the knee hardly bent"}}});
    ASSERT_EQ(run_cli("report --angles " + p("angles.csv") + " --calibration " + poor + " -o " + p("poor.html")).status, 0);
    EXPECT_EQ(verdict_badge(slurp(dir_ / "poor.html")),
              R"(<span class="verdict poor" data-key="calibration.quality.verdict" data-value="poor">poor</span>)");
    // A lower limit: the thigh's motion at 0.4 rad/s of at least 0.3 is 75 % of its allowance.
    kneeimu::CalibrationQuality q = kneeimu::load_calibration(p("calibration.json")).quality;
    q.thigh_motion_rms_rad_s = 0.4;
    for (const auto& m : kneeimu::detail::calibration_margins(q))
        if (std::string(m.name).find("thigh motion") == 0) EXPECT_EQ(m.state, kneeimu::detail::MarginState::Near);
}

TEST_F(Report, GaitJsonOfAnotherTrialIsRefused) {
    // The sit-to-stand trial's angles with the demo's walk gait.json.
    const auto r = run_cli("report --angles " + p("sts.csv") + " --gait " + p("gait.json") + " -o " + p("mix.html"));
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.out.rfind("kneeimu: error: " + p("gait.json") + ": does not belong to " + p("sts.csv") + ": the gait analysis read ", 0), 0u) << r.out;
    EXPECT_EQ(count(r.out, "\n"), 1u) << r.out;
    EXPECT_FALSE(fs::exists(dir_ / "mix.html"));
    EXPECT_FALSE(fs::exists(dir_ / "mix_angle.svg"));
    // The other leg of a two-sided gait.json: its angles are checked too.
    const auto r2 = run_cli("report --angles " + p("angles.csv") + " --angles-right " + p("sts.csv") + " --gait " + p("gait2.json") +
                            " -o " + p("mix.html"));
    EXPECT_EQ(r2.status, 1);
    EXPECT_NE(r2.out.find("(right leg)"), std::string::npos) << r2.out;
    // gait.json records what it read; load_gait_json reads it back.
    const auto g = kneeimu::load_gait_json(p("gait.json"));
    const auto a = kneeimu::load_angles_csv(p("angles.csv"));
    EXPECT_EQ(g.side.angles.samples, a.size());
    EXPECT_DOUBLE_EQ(g.side.angles.end_s, a.time_s.back());
    // A file from before the identity: accepted where its strides lie in the angles, refused where not.
    json old = json::parse(slurp(dir_ / "gait.json"));
    old.erase("angles");
    spit(dir_ / "old.json", old.dump());
    EXPECT_EQ(run_cli("report --angles " + p("angles.csv") + " --gait " + p("old.json") + " -o " + p("old.html")).status, 0);
    for (auto& st : old["strides"]) st["start_s"] = st["start_s"].get<double>() + 100, st["end_s"] = st["end_s"].get<double>() + 100;
    spit(dir_ / "old2.json", old.dump());
    const auto r3 = run_cli("report --angles " + p("angles.csv") + " --gait " + p("old2.json") + " -o " + p("old2.html"));
    EXPECT_EQ(r3.status, 1);
    EXPECT_NE(r3.out.find("does not belong to"), std::string::npos) << r3.out;
}

TEST_F(Report, AMissingFolderIsNamedAsGivenAndNothingIsWritten) {
    const fs::path cwd = fs::current_path();
    fs::current_path(dir_);
    const auto r = run_cli("report --angles angles.csv --gait gait.json -o nodir/r.html");
    const auto a = run_cli("angle --calibration calibration.json --thigh walk_thigh.txt --shank walk_shank.txt -o nd.csv --report nodir/r.html");
    const auto g = run_cli("gait --angles angles.csv -o nd.json --report nodir/r.html");
    fs::current_path(cwd);
    for (const auto& x : {r, a, g}) {
        EXPECT_EQ(x.status, 1);
        EXPECT_EQ(x.out, "kneeimu: error: nodir/r.html: its folder nodir does not exist\n");
    }
    EXPECT_FALSE(fs::exists(dir_ / "nd.csv"));   // angle --report: the angles are not written either
    EXPECT_FALSE(fs::exists(dir_ / "nd.json"));  // gait --report: nor gait.json
}

TEST_F(Report, APageSaysWhichSectionsItLacks) {
    ASSERT_EQ(run_cli("angle --calibration " + p("calibration.json") + " --thigh " + p("walk_thigh.txt") + " --shank " + p("walk_shank.txt") +
                      " -o " + p("a2.csv") + " --report " + p("a2.html")).status, 0);
    const std::string angle_page = slurp(dir_ / "a2.html");
    EXPECT_NE(angle_page.find("Not in this report: the gait analysis"), std::string::npos);
    EXPECT_NE(angle_page.find("id=\"calibration\""), std::string::npos);
    const std::string gait_page = slurp(dir_ / "sts.html");
    EXPECT_NE(gait_page.find("Not in this report: the calibration"), std::string::npos);
    EXPECT_NE(gait_page.find("id=\"gait\""), std::string::npos);
    EXPECT_EQ(slurp(dir_ / "report.html").find("Not in this report"), std::string::npos);  // the demo's: all three
}

}  // namespace
