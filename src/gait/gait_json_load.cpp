// Gait stage: gait.json read back, typed (include/kneeimu/gait.hpp load_gait_json; the writer is
// gait_io.cpp). Every field is checked for the type the writer gives it, so that a hand-edited or
// hostile file gives one line naming the field instead of a JSON library exception.
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "gait/gait_json.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/gait_parameters.hpp"
#include "kneeimu/read.hpp"

namespace kneeimu {
namespace {

using nlohmann::json;

// What a pipe or FIFO may deliver (a regular file is read as it is, any size).
constexpr std::size_t kMaxPipedBytes = std::size_t{2} << 30;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One JSON object of the file and its name in errors ("", "right", "strides[3]", ...).
class Obj {
public:
    Obj(const json& j, std::string field, const std::string& path) : j_(j), field_(std::move(field)), path_(path) {}

    std::string name(const std::string& key) const { return field_.empty() ? key : field_ + "." + key; }
    [[noreturn]] void fail(const std::string& field, const std::string& why) const {
        throw Error(path_, fmt::format("{}: {}", field, why));
    }
    const json* find(const char* key) const {
        const auto it = j_.find(key);
        return it == j_.end() ? nullptr : &*it;
    }
    void require(const char* key, const char* what) const {
        if (!find(key)) fail(name(key), fmt::format("missing (expected {})", what));
    }

    /// A number; null (undetermined) or absent: NaN.
    double real(const char* key) const { return real_value(find(key), name(key)); }
    double real_value(const json* v, const std::string& field) const {
        if (!v || v->is_null()) return kNaN;
        if (!v->is_number()) fail(field, "expected a number");
        return v->get<double>();
    }
    /// A whole number; absent: 0.
    long long whole(const char* key) const {
        const json* v = find(key);
        if (!v) return 0;
        if (!v->is_number()) fail(name(key), "expected a number");
        const double d = v->get<double>();
        if (!v->is_number_integer() && !(d == std::floor(d) && std::abs(d) < 1e15)) fail(name(key), "expected a whole number");
        return v->is_number_integer() ? v->get<long long>() : static_cast<long long>(d);
    }
    int count(const char* key) const { return static_cast<int>(whole(key)); }
    /// Text; absent: "".
    std::string text(const char* key) const {
        const json* v = find(key);
        if (!v) return {};
        if (!v->is_string()) fail(name(key), "expected a string");
        return v->get<std::string>();
    }
    /// One of an enum's words (from_string); absent: `fallback`.
    template <class E>
    E word(const char* key, E fallback) const {
        const json* v = find(key);
        if (!v) return fallback;
        if (!v->is_string()) fail(name(key), "expected a string");
        E e = fallback;
        if (!from_string(v->get<std::string>(), e)) fail(name(key), fmt::format("unknown word '{}'", v->get<std::string>()));
        return e;
    }
    /// An object; absent: an empty one.
    Obj object(const char* key) const {
        static const json kEmpty = json::object();
        const json* v = find(key);
        if (v && !v->is_object()) fail(name(key), "expected an object");
        return {v ? *v : kEmpty, name(key), path_};
    }
    /// Each element of an array of objects (absent: none).
    template <class F>
    void each(const char* key, F&& f) const {
        for_array(key, [&](const json& x, const std::string& field) {
            if (!x.is_object()) fail(field, "expected an object");
            f(Obj(x, field, path_));
        });
    }
    /// An array of numbers (null: NaN; absent: empty).
    std::vector<double> reals(const char* key) const {
        std::vector<double> out;
        for_array(key, [&](const json& x, const std::string& field) { out.push_back(real_value(&x, field)); });
        return out;
    }
    MeanSd mean_sd(const char* key) const {
        const Obj o = object(key);
        return {o.real("mean"), o.real("sd")};
    }
    /// `key` (a count, if present) must equal the length of the list it counts.
    void check_count(const char* key, std::size_t n, const char* list) const {
        if (!find(key)) return;
        const long long c = whole(key);
        if (c != static_cast<long long>(n)) fail(name(key), fmt::format("{}, but {} has {} entries", c, list, n));
    }

private:
    template <class F>
    void for_array(const char* key, F&& f) const {
        const json* v = find(key);
        if (!v) return;
        if (!v->is_array()) fail(name(key), "expected an array");
        for (std::size_t i = 0; i < v->size(); ++i) f((*v)[i], fmt::format("{}[{}]", name(key), i));
    }

    const json& j_;
    std::string field_;
    const std::string& path_;
};

Stride load_stride(const Obj& o) {
    Stride s;
    for (const char* key : {"start_s", "end_s"})
        if (!o.find(key) || !o.find(key)->is_number()) o.fail(o.name(key), "expected a number");
    s.bout = o.count("bout");
    s.start_s = o.real("start_s");
    s.end_s = o.real("end_s");
    s.toe_off_s = o.real("toe_off_s");
    s.stance_time_s = o.real("stance_time_s");
    s.swing_time_s = o.real("swing_time_s");
    for (const auto& g : kGaitParameters) s.*g.stride = o.real(g.name);
    s.loaded_window_flexion_deg = o.real("loaded_window_flexion_deg");
    s.activity = o.word("activity", StrideActivity::Level);
    return s;
}

void load_activity(const Obj& o, ActivitySummary& a) {
    a.stride_count = o.count("stride_count");
    for (const auto& f : detail::kActivityFields) a.*f.value = o.mean_sd(f.name);
    a.mean_curve_deg = o.reals("mean_curve_deg");
    a.sd_curve_deg = o.reals("sd_curve_deg");
}

void load_sit_to_stand(const Obj& o, SitToStandResult& r) {
    o.each("repetitions", [&](const Obj& x) {
        SitToStandRep rep;
        for (const auto& f : detail::kRepetitionFields) rep.*f.value = x.real(f.name);
        r.repetitions.push_back(rep);
    });
    o.check_count("repetition_count", r.repetitions.size(), "repetitions");
    r.chair_stand_30s_count = o.count("chair_stand_30s_count");
    r.five_times_sit_to_stand_s = o.real("five_times_sit_to_stand_s");
}

GaitSide load_side(const Obj& o) {
    // What the report cannot do without (older files lack the stair and clinical-test parts).
    o.require("stride_count", "a number");
    o.require("cadence_steps_per_min", "a number");
    o.require("stride_time_s", "an object");
    for (const char* key : {"strides", "excluded_strides", "mean_curve_deg", "sd_curve_deg"}) o.require(key, "an array");
    GaitSide s;
    s.source = o.text("source");
    if (const json* v = o.find("side"); v && !v->is_null()) {  // absent (older files) or null: unknown
        if (!v->is_string() || !knee_side_from_string(v->get<std::string>()))
            o.fail(o.name("side"), fmt::format("expected \"left\", \"right\" or null, found {}", v->dump().substr(0, 40)));
        s.side = knee_side_from_string(v->get<std::string>());
    }
    {  // older files lack it: unknown (samples 0)
        const Obj a = o.object("angles");
        const long long n = a.whole("samples");
        if (n < 0) a.fail(a.name("samples"), "expected a count (0 or more)");
        s.angles = {static_cast<std::size_t>(n), a.real("start_s"), a.real("end_s"), a.real("mean_knee_flexion_deg")};
    }
    s.polarity = o.word("swing_polarity", SwingPolarity::Positive);
    s.bout_count = o.count("bout_count");
    s.close_swing_peaks = o.count("close_swing_peaks");  // older files lack it: 0
    s.cadence_steps_per_min = o.real("cadence_steps_per_min");
    for (const auto& g : kGaitParameters) s.*g.summary = o.mean_sd(g.name);
    o.each("strides", [&](const Obj& x) { s.strides.push_back(load_stride(x)); });
    o.check_count("stride_count", s.strides.size(), "strides");
    o.each("excluded_strides", [&](const Obj& x) {
        s.excluded.push_back({x.count("bout"), x.real("start_s"), x.real("end_s"),
                              x.word("reason", ExclusionReason::MissingToeOff)});
    });
    o.check_count("excluded_stride_count", s.excluded.size(), "excluded_strides");
    s.mean_curve_deg = o.reals("mean_curve_deg");
    s.sd_curve_deg = o.reals("sd_curve_deg");
    if (!s.mean_curve_deg.empty() && (s.mean_curve_deg.size() != 101 || s.sd_curve_deg.size() != 101))
        o.fail(o.name("mean_curve_deg/sd_curve_deg"),
               fmt::format("101 points expected, found {}/{}", s.mean_curve_deg.size(), s.sd_curve_deg.size()));
    o.each("events", [&](const Obj& x) {
        GaitEvent e;
        e.type = x.word("type", GaitEventType::MidSwing);
        e.time_s = x.real("time_s");
        e.bout = x.count("bout");
        s.events.push_back(e);
    });
    load_sit_to_stand(o.object("sit_to_stand"), s.sit_to_stand);
    o.object("walk_over_time").each("windows", [&](const Obj& x) {
        s.walk_over_time.push_back({x.real("start_s"), x.real("end_s"), x.count("stride_count"),
                                    x.real("cadence_steps_per_min"), x.real("mean_peak_swing_flexion_deg")});
    });
    s.level_stride_count = o.object("stride_count_by_activity").count("level");
    const Obj acts = o.object("stair_activities");
    load_activity(acts.object("stair_ascent"), s.stair_ascent);
    load_activity(acts.object("stair_descent"), s.stair_descent);
    o.each("stair_bouts", [&](const Obj& x) {
        s.stair_bouts.push_back({x.word("type", StrideActivity::StairAscent), x.count("bout"), x.real("start_s"),
                                 x.real("end_s"), x.count("stride_count"), x.real("peak_flexion_deg"),
                                 x.mean_sd("peak_swing_flexion_deg")});
    });
    return s;
}

GaitParams load_params(const Obj& o) {
    GaitParams p;
    for (const auto& s : detail::kGaitSettings) {
        if (!o.find(s.name)) continue;  // not recorded: the default
        if (s.real) p.*s.real = o.real(s.name);
        else if (s.whole) p.*s.whole = o.count(s.name);
        else p.heel_strike_rule = o.word(s.name, p.heel_strike_rule);
    }
    return p;
}

}  // namespace

GaitResult load_gait_json(const std::string& path) {
    const auto in = open_input_stream(path, "a gait.json file", kMaxPipedBytes);
    json j;
    try {
        j = json::parse(*in);
    } catch (const json::parse_error& e) {
        throw Error(path, fmt::format("not valid JSON (byte {})", e.byte));
    }
    if (!j.is_object() || !j.contains("kneeimu_gait_version"))
        throw Error(path, "not a kneeimu gait file (no \"kneeimu_gait_version\"; gait.json from 'kneeimu gait' expected)");
    const Obj root(j, "", path);
    GaitResult r;
    r.params = load_params(root.object("parameters"));
    r.side = load_side(root);
    if (root.find("right")) {
        r.right = load_side(root.object("right"));
        const Obj sym = root.object("symmetry_index_percent");
        for (const auto& g : kGaitParameters)
            if (g.symmetry) r.symmetry_index_percent[g.symmetry] = sym.real(g.symmetry);
    }
    return r;
}

}  // namespace kneeimu
