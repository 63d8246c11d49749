// calibration.json: the calibration and its quality, reused for any number of trials.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <set>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/units.hpp"
#include "util/atomic_write.hpp"

namespace kneeimu {
namespace {

using nlohmann::json;
constexpr std::size_t kMaxCalibrationBytes = 1 << 20;  // a calibration.json is a few kB
constexpr double kMaxJointOffset_m = 1.0;   // a sensor on the thigh or shank is within 1 m of the knee
constexpr double kMinRate_hz = kMinSampleRateHz, kMaxRate_hz = kMaxSampleRateHz;  // as the readers (recording.hpp)

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

// JSON has no infinity: an undetermined unknown is written as null.
json num(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

Eigen::Vector3d get_vec(const json& j, const char* key, const std::string& path) {
    if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
        throw Error(path, fmt::format("field '{}' missing or not an array of 3 numbers", key));
    }
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
        if (!j[key][i].is_number()) throw Error(path, fmt::format("field '{}' holds a non-number", key));
        v[i] = j[key][i].get<double>();
    }
    if (!v.allFinite()) throw Error(path, fmt::format("field '{}' is not finite", key));
    return v;
}

double get_num(const json& j, const char* key, const std::string& path) {
    if (!j.contains(key) || !j[key].is_number()) {
        throw Error(path, fmt::format("field '{}' missing or not a number", key));
    }
    return j[key].get<double>();
}

double opt_num(const json& j, const char* key) {
    return j.contains(key) && j[key].is_number() ? j[key].get<double>()
                                                 : std::numeric_limits<double>::infinity();
}

json sensor_json(const SensorSource& s) {
    return {{"file", s.file}, {"device_id", s.device_id}, {"rate_hz", num(s.rate_hz)}};
}

SensorSource get_sensor(const json& j, const char* key, const std::string& path) {
    SensorSource s;
    if (!j.contains(key)) return s;  // files written before provenance was recorded
    const json& o = j[key];
    if (!o.is_object()) throw Error(path, fmt::format("field '{}' is not an object", key));
    auto str = [&](const char* k) {
        if (!o.contains(k) || o[k].is_null()) return std::string();
        if (!o[k].is_string()) throw Error(path, fmt::format("field '{}.{}' is not a string", key, k));
        return o[k].get<std::string>();
    };
    s.file = str("file");
    s.device_id = str("device_id");
    if (o.contains("rate_hz") && !o["rate_hz"].is_null()) {
        if (!o["rate_hz"].is_number()) throw Error(path, fmt::format("field '{}.rate_hz' is not a number", key));
        s.rate_hz = o["rate_hz"].get<double>();
    }
    return s;
}

// Absent or null (files of an unknown side, or written before the side was recorded): unknown.
std::optional<KneeSide> get_side(const json& j, const std::string& path) {
    if (!j.contains("side") || j["side"].is_null()) return std::nullopt;
    const auto side = j["side"].is_string() ? knee_side_from_string(j["side"].get<std::string>()) : std::nullopt;
    if (!side) throw Error(path, fmt::format("field 'side' is {} (\"left\" or \"right\")", j["side"].dump().substr(0, 40)));
    return side;
}

std::string opt_str(const json& q, const char* key, const char* fallback, const std::string& path) {
    if (!q.contains(key) || q[key].is_null()) return fallback;
    if (!q[key].is_string()) throw Error(path, fmt::format("field 'quality.{}' is not a string", key));
    return q[key].get<std::string>();
}

// nlohmann-json keeps the last of two equal keys: a hand-edited file with two "j_thigh" would be
// read as one of them without a word.
json::parser_callback_t reject_duplicate_keys(const std::string& path) {
    auto seen = std::make_shared<std::vector<std::set<std::string>>>();
    return [seen, path](int /*depth*/, json::parse_event_t ev, json& parsed) {
        if (ev == json::parse_event_t::object_start) seen->emplace_back();
        else if (ev == json::parse_event_t::object_end && !seen->empty()) seen->pop_back();
        else if (ev == json::parse_event_t::key && !seen->empty() && !seen->back().insert(parsed.get<std::string>()).second)
            throw Error(path, fmt::format("key '{}' appears twice in one object", parsed.get<std::string>()));
        return true;
    };
}

}  // namespace

void save_calibration(const std::string& path, const Calibration& c) {
    const auto& q = c.quality;
    json j;
    j["format"] = "kneeimu-calibration";
    j["version"] = 1;
    j["j_thigh"] = vec(c.j_thigh);
    j["j_shank"] = vec(c.j_shank);
    j["o_thigh_m"] = vec(c.o_thigh_m);
    j["o_shank_m"] = vec(c.o_shank_m);
    j["zero_offset_deg"] = c.zero_offset_rad * kDegPerRad;
    j["rate_hz"] = c.rate_hz;
    j["sources"] = c.sources;
    j["thigh_sensor"] = sensor_json(c.thigh_sensor);
    j["shank_sensor"] = sensor_json(c.shank_sensor);
    if (c.side) j["side"] = std::string(to_string(*c.side));  // only when known
    j["quality"] = {
        {"axis_rms_rad_s", num(q.axis_rms_rad_s)},
        {"motion_rms_rad_s", num(q.motion_rms_rad_s)},
        {"position_rms_m_s2", num(q.position_rms_m_s2)},
        {"j_thigh_sd_deg", num(q.j_thigh_sd_deg)},
        {"j_shank_sd_deg", num(q.j_shank_sd_deg)},
        {"o_thigh_sd_m", num(q.o_thigh_sd_m)},
        {"o_shank_sd_m", num(q.o_shank_sd_m)},
        {"sign_agreement", num(q.sign_agreement)},
        {"thigh_motion_rms_rad_s", num(q.thigh_motion_rms_rad_s)},
        {"shank_motion_rms_rad_s", num(q.shank_motion_rms_rad_s)},
        {"relative_motion_rms_rad_s", num(q.relative_motion_rms_rad_s)},
        {"axis_method", std::string(to_string(q.axis_method))},
        {"hinge_tilt_deg", num(q.hinge_tilt_deg)},
        {"thigh_gyr_bias_rad_s", vec(q.thigh_gyr_bias_rad_s)},
        {"shank_gyr_bias_rad_s", vec(q.shank_gyr_bias_rad_s)},
        {"verdict", std::string(to_string(q.verdict))},
        {"problems", q.problems},
        {"samples_total", q.samples_total},
        {"samples_used", q.samples_used},
        {"zero_start_s", q.zero_start_s},
        {"zero_end_s", q.zero_end_s},
        {"residual_ratio", num(q.residual_ratio)},
        {"split_axis_deg", num(q.split_axis_deg)},
        {"split_position_m", num(q.split_position_m)},
        {"zero_still_fraction", num(q.zero_still_fraction)},
        {"flexion_p02_deg", num(q.flexion_p02_deg)},
        {"flexion_p98_deg", num(q.flexion_p98_deg)},
        {"thigh_sensor_above_knee", num(q.thigh_sensor_above_knee)},
        {"shank_sensor_below_knee", num(q.shank_sensor_below_knee)},
        {"thigh_offset_m", num(q.thigh_offset_m)},
        {"zero_pose_flexion_deg", num(q.zero_pose_flexion_deg)},
        {"shank_offset_m", num(q.shank_offset_m)},
        {"relative_sign_confirmed", q.relative_sign_confirmed},
        {"relative_sign_from_range", q.relative_sign_from_range},
    };
    detail::write_atomically(path, [&](std::ostream& out) { out << j.dump(2) << '\n'; });
}

namespace {
Calibration load_calibration_json(const std::string& path);
}  // namespace

Calibration load_calibration(const std::string& path) {
    try {
        return load_calibration_json(path);
    } catch (const json::exception& e) {  // a number out of range (1e400), a field of the wrong type, ...
        throw Error(path, fmt::format("malformed calibration file: {}", e.what()));
    }
}

namespace {
Calibration load_calibration_json(const std::string& path) {
    // A calibration is a few kB: a bound keeps a junk file of any size from being parsed (and a
    // FIFO from hanging: read_input_file reads it once, with a timeout).
    const std::string text = read_input_file(path, "a calibration file", kMaxCalibrationBytes);
    json j;
    try {
        j = json::parse(text, reject_duplicate_keys(path));
    } catch (const json::parse_error& e) {
        throw Error(path, fmt::format("not valid JSON (byte {}): {}", e.byte, e.what()));
    }
    if (!j.is_object() || j.value("format", "") != "kneeimu-calibration") {
        throw Error(path, "not a kneeimu calibration file (no \"format\": \"kneeimu-calibration\")");
    }
    if (!j.contains("version") || !j["version"].is_number_integer())
        throw Error(path, "field 'version' missing or not an integer");
    if (j["version"].get<long long>() != 1)
        throw Error(path, fmt::format("version {} (this kneeimu reads version 1: written by another kneeimu?)",
                                      j["version"].dump()));
    Calibration c;
    auto axis = [&](const char* key) {
        const Eigen::Vector3d v = get_vec(j, key, path);
        if (!std::isfinite(v.norm()) || !(v.norm() > 1e-9))
            throw Error(path, fmt::format("field '{}' is not a direction (length {})", key, v.norm()));
        return Eigen::Vector3d(v.normalized());
    };
    c.j_thigh = axis("j_thigh");
    c.j_shank = axis("j_shank");
    c.o_thigh_m = get_vec(j, "o_thigh_m", path);
    c.o_shank_m = get_vec(j, "o_shank_m", path);
    for (const auto& [key, o] : {std::pair{"o_thigh_m", c.o_thigh_m}, std::pair{"o_shank_m", c.o_shank_m}}) {
        if (!(o.cwiseAbs().maxCoeff() <= kMaxJointOffset_m))
            throw Error(path, fmt::format("field '{}' puts the joint centre {:.3g} m from the sensor (at most {} m)",
                                          key, o.norm(), kMaxJointOffset_m));
    }
    const double zero_deg = get_num(j, "zero_offset_deg", path);
    if (!(std::abs(zero_deg) <= 360.0))
        throw Error(path, fmt::format("field 'zero_offset_deg' is {} (an angle within +-360 deg)", zero_deg));
    c.zero_offset_rad = zero_deg * kRadPerDeg;
    c.rate_hz = get_num(j, "rate_hz", path);
    if (!(c.rate_hz == 0 || (c.rate_hz >= kMinRate_hz && c.rate_hz <= kMaxRate_hz)))  // 0: not known
        throw Error(path, fmt::format("field 'rate_hz' is {} (0 = unknown, or {}-{} Hz)", c.rate_hz, kMinRate_hz,
                                      kMaxRate_hz));
    if (j.contains("sources") && j["sources"].is_array()) {
        for (const auto& s : j["sources"]) {
            if (s.is_string()) c.sources.push_back(s.get<std::string>());
        }
    }
    c.thigh_sensor = get_sensor(j, "thigh_sensor", path);
    c.shank_sensor = get_sensor(j, "shank_sensor", path);
    c.side = get_side(j, path);
    if (j.contains("quality") && j["quality"].is_object()) {
        const json& q = j["quality"];
        auto& o = c.quality;
        o.axis_rms_rad_s = opt_num(q, "axis_rms_rad_s");
        o.motion_rms_rad_s = opt_num(q, "motion_rms_rad_s");
        o.position_rms_m_s2 = opt_num(q, "position_rms_m_s2");
        o.j_thigh_sd_deg = opt_num(q, "j_thigh_sd_deg");
        o.j_shank_sd_deg = opt_num(q, "j_shank_sd_deg");
        o.o_thigh_sd_m = opt_num(q, "o_thigh_sd_m");
        o.o_shank_sd_m = opt_num(q, "o_shank_sd_m");
        o.sign_agreement = opt_num(q, "sign_agreement");
        o.thigh_motion_rms_rad_s = opt_num(q, "thigh_motion_rms_rad_s");
        o.shank_motion_rms_rad_s = opt_num(q, "shank_motion_rms_rad_s");
        o.relative_motion_rms_rad_s = opt_num(q, "relative_motion_rms_rad_s");
        // Not recorded, or a name this kneeimu does not know: shown as "auto" (unknown).
        o.axis_method = axis_method_from_string(opt_str(q, "axis_method", "", path)).value_or(AxisMethod::Auto);
        o.hinge_tilt_deg = opt_num(q, "hinge_tilt_deg");
        if (q.contains("thigh_gyr_bias_rad_s")) o.thigh_gyr_bias_rad_s = get_vec(q, "thigh_gyr_bias_rad_s", path);
        if (q.contains("shank_gyr_bias_rad_s")) o.shank_gyr_bias_rad_s = get_vec(q, "shank_gyr_bias_rad_s", path);
        // Anything but "good" is not good.
        o.verdict = verdict_from_string(opt_str(q, "verdict", "good", path)).value_or(CalibrationVerdict::Poor);
        if (q.contains("problems") && q["problems"].is_array()) {
            for (const auto& p : q["problems"]) {
                if (p.is_string()) o.problems.push_back(p.get<std::string>());
            }
        }
        o.samples_total = q.value("samples_total", std::size_t{0});
        o.samples_used = q.value("samples_used", std::size_t{0});
        o.zero_start_s = q.value("zero_start_s", 0.0);
        o.zero_end_s = q.value("zero_end_s", 0.0);
        o.residual_ratio = opt_num(q, "residual_ratio");
        o.split_axis_deg = opt_num(q, "split_axis_deg");
        o.split_position_m = opt_num(q, "split_position_m");
        o.zero_still_fraction = opt_num(q, "zero_still_fraction");
        o.flexion_p02_deg = opt_num(q, "flexion_p02_deg");
        o.flexion_p98_deg = opt_num(q, "flexion_p98_deg");
        o.thigh_sensor_above_knee = opt_num(q, "thigh_sensor_above_knee");
        o.shank_sensor_below_knee = opt_num(q, "shank_sensor_below_knee");
        o.thigh_offset_m = opt_num(q, "thigh_offset_m");
        o.zero_pose_flexion_deg = opt_num(q, "zero_pose_flexion_deg");
        o.shank_offset_m = opt_num(q, "shank_offset_m");
        o.relative_sign_confirmed = q.value("relative_sign_confirmed", true);
        o.relative_sign_from_range = q.value("relative_sign_from_range", false);
    }
    return c;
}
}  // namespace

}  // namespace kneeimu
