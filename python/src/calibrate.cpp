// Calibration stage: options, quality, the calibration and calibration.json.
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "common.hpp"
#include "kneeimu/calibration.hpp"

namespace kneeimu::python {
namespace {

// A 3-vector field as a property: a small copy out, any 3 numbers in.
template <class C>
void vec3_property(py::class_<C>& c, const char* name, Eigen::Vector3d C::*field, bool writable) {
    auto get = [field](const C& o) { return from_vec3(o.*field); };
    if (writable)
        c.def_property(name, get, [field, name](C& o, py::handle v) { o.*field = to_vec3(v, name); });
    else
        c.def_property_readonly(name, get);
}

}  // namespace

void init_calibrate(py::module_& m) {
    py::class_<CalibrationOptions> opt(m, "CalibrationOptions",
        "Settings and refusal thresholds of calibrate() (units in the names; C++ defaults)");
    opt.def(py::init<>())
        .def_readwrite("max_fit_samples", &CalibrationOptions::max_fit_samples)
        .def_readwrite("axis_start_directions", &CalibrationOptions::axis_start_directions)
        .def_readwrite("min_motion_s", &CalibrationOptions::min_motion_s)
        .def_readwrite("zero_s", &CalibrationOptions::zero_s)
        .def_readwrite("min_still_s", &CalibrationOptions::min_still_s)
        .def_readwrite("zero_search_s", &CalibrationOptions::zero_search_s)
        .def_readwrite("still_gyr_rad_s", &CalibrationOptions::still_gyr_rad_s)
        .def_readwrite("still_acc_dev_m_s2", &CalibrationOptions::still_acc_dev_m_s2)
        .def_property("method", [](const CalibrationOptions& o) { return axis_method_name(o.axis_method); },
                      [](CalibrationOptions& o, const std::string& s) { o.axis_method = axis_method_from(s); })
        .def_readwrite("position_huber_m_s2", &CalibrationOptions::position_huber_m_s2)
        .def_readwrite("max_level_tilt_deg", &CalibrationOptions::max_level_tilt_deg)
        .def_readwrite("min_segment_motion_rad_s", &CalibrationOptions::min_segment_motion_rad_s)
        .def_readwrite("min_relative_motion_rad_s", &CalibrationOptions::min_relative_motion_rad_s)
        .def_readwrite("min_knee_range_deg", &CalibrationOptions::min_knee_range_deg)
        .def_readwrite("max_axis_sd_deg", &CalibrationOptions::max_axis_sd_deg)
        .def_readwrite("max_position_sd_m", &CalibrationOptions::max_position_sd_m)
        .def_readwrite("max_residual_ratio", &CalibrationOptions::max_residual_ratio)
        .def_readwrite("min_sign_agreement", &CalibrationOptions::min_sign_agreement)
        .def_readwrite("sign_lowpass_s", &CalibrationOptions::sign_lowpass_s)
        .def_readwrite("max_split_axis_deg", &CalibrationOptions::max_split_axis_deg)
        .def_readwrite("max_split_position_m", &CalibrationOptions::max_split_position_m)
        .def_readwrite("min_zero_still_fraction", &CalibrationOptions::min_zero_still_fraction)
        .def_readwrite("max_hyperextension_deg", &CalibrationOptions::max_hyperextension_deg)
        .def_readwrite("range_smoothing_s", &CalibrationOptions::range_smoothing_s)
        .def_readwrite("swap_geometry_cos", &CalibrationOptions::swap_geometry_cos)
        .def_readwrite("min_geometry_offset_m", &CalibrationOptions::min_geometry_offset_m)
        .def_readwrite("min_upright_offset_m", &CalibrationOptions::min_upright_offset_m)
        .def_readwrite("min_upright_cos", &CalibrationOptions::min_upright_cos)
        .def_readwrite("max_zero_pose_flexion_deg", &CalibrationOptions::max_zero_pose_flexion_deg)
        .def_readwrite("force", &CalibrationOptions::force);

    py::class_<CalibrationQuality> q(m, "CalibrationQuality", "How well a calibration is determined (read-only)");
    q.def_readonly("axis_rms_rad_s", &CalibrationQuality::axis_rms_rad_s)
        .def_readonly("motion_rms_rad_s", &CalibrationQuality::motion_rms_rad_s)
        .def_readonly("position_rms_m_s2", &CalibrationQuality::position_rms_m_s2)
        .def_readonly("j_thigh_sd_deg", &CalibrationQuality::j_thigh_sd_deg)
        .def_readonly("j_shank_sd_deg", &CalibrationQuality::j_shank_sd_deg)
        .def_readonly("o_thigh_sd_m", &CalibrationQuality::o_thigh_sd_m)
        .def_readonly("o_shank_sd_m", &CalibrationQuality::o_shank_sd_m)
        .def_readonly("sign_agreement", &CalibrationQuality::sign_agreement)
        .def_readonly("thigh_motion_rms_rad_s", &CalibrationQuality::thigh_motion_rms_rad_s)
        .def_readonly("shank_motion_rms_rad_s", &CalibrationQuality::shank_motion_rms_rad_s)
        .def_readonly("relative_motion_rms_rad_s", &CalibrationQuality::relative_motion_rms_rad_s)
        .def_property_readonly("axis_method", &quality_axis_method_name)
        .def_readonly("hinge_tilt_deg", &CalibrationQuality::hinge_tilt_deg)
        .def_property_readonly("verdict", &verdict_name)
        .def_readonly("problems", &CalibrationQuality::problems)
        .def_readonly("samples_total", &CalibrationQuality::samples_total)
        .def_readonly("samples_used", &CalibrationQuality::samples_used)
        .def_readonly("zero_start_s", &CalibrationQuality::zero_start_s)
        .def_readonly("zero_end_s", &CalibrationQuality::zero_end_s)
        .def_readonly("residual_ratio", &CalibrationQuality::residual_ratio)
        .def_readonly("split_axis_deg", &CalibrationQuality::split_axis_deg)
        .def_readonly("split_position_m", &CalibrationQuality::split_position_m)
        .def_readonly("zero_still_fraction", &CalibrationQuality::zero_still_fraction)
        .def_readonly("flexion_p02_deg", &CalibrationQuality::flexion_p02_deg)
        .def_readonly("flexion_p98_deg", &CalibrationQuality::flexion_p98_deg)
        .def_readonly("thigh_sensor_above_knee", &CalibrationQuality::thigh_sensor_above_knee)
        .def_readonly("shank_sensor_below_knee", &CalibrationQuality::shank_sensor_below_knee)
        .def_readonly("zero_pose_flexion_deg", &CalibrationQuality::zero_pose_flexion_deg)
        .def_readonly("thigh_offset_m", &CalibrationQuality::thigh_offset_m)
        .def_readonly("shank_offset_m", &CalibrationQuality::shank_offset_m)
        .def_readonly("relative_sign_confirmed", &CalibrationQuality::relative_sign_confirmed)
        .def_readonly("relative_sign_from_range", &CalibrationQuality::relative_sign_from_range);
    vec3_property(q, "thigh_gyr_bias_rad_s", &CalibrationQuality::thigh_gyr_bias_rad_s, false);
    vec3_property(q, "shank_gyr_bias_rad_s", &CalibrationQuality::shank_gyr_bias_rad_s, false);

    py::class_<Calibration> cal(m, "Calibration",
        "Hinge axes and joint centre in each sensor's frame, the zero, and the quality (calibration.json)");
    cal.def(py::init<>())
        .def_readwrite("zero_offset_rad", &Calibration::zero_offset_rad)
        .def_readwrite("rate_hz", &Calibration::rate_hz)
        .def_readwrite("sources", &Calibration::sources)
        .def_readonly("thigh_sensor", &Calibration::thigh_sensor)
        .def_readonly("shank_sensor", &Calibration::shank_sensor)
        .def_readonly("quality", &Calibration::quality)
        .def_property("side", [](const Calibration& c) { return knee_side_name(c.side); },
                      [](Calibration& c, const std::optional<std::string>& s) { c.side = knee_side_from(s); },
                      "The leg: \"left\", \"right\" or None (unknown), as calibration.json records it")
        .def("save", [](const Calibration& c, py::handle path) { save_calibration(fspath(path), c); }, py::arg("path"),
             "Writes calibration.json (atomic), as `kneeimu calibrate -o`")
        .def_static("load", [](py::handle path) { return load_calibration(fspath(path)); }, py::arg("path"),
                    "Reads calibration.json; errors name the field")
        .def("__repr__", [](const Calibration& c) {
            return fmt::format("<kneeimu.Calibration {} ({}), j_thigh [{:+.3f} {:+.3f} {:+.3f}], "
                               "j_shank [{:+.3f} {:+.3f} {:+.3f}]>",
                               verdict_name(c.quality), quality_axis_method_name(c.quality), c.j_thigh.x(),
                               c.j_thigh.y(), c.j_thigh.z(), c.j_shank.x(), c.j_shank.y(), c.j_shank.z());
        });
    vec3_property(cal, "j_thigh", &Calibration::j_thigh, true);
    vec3_property(cal, "j_shank", &Calibration::j_shank, true);
    vec3_property(cal, "o_thigh_m", &Calibration::o_thigh_m, true);
    vec3_property(cal, "o_shank_m", &Calibration::o_shank_m, true);

    m.def("_calibrate",
          [](const AlignedSegment& seg, const CalibrationOptions& options, std::vector<std::string> sources) {
              py::gil_scoped_release nogil;
              return calibrate(seg, options, std::move(sources));
          });
    // The side's name checked (kneeimu.Error for any other text), for a call that checks before it computes.
    m.def("_knee_side", [](const std::optional<std::string>& s) { return knee_side_name(knee_side_from(s)); });
    m.def("_calibration_mismatch", [](const Calibration& c, const AlignedSegment& seg) {
        return calibration_mismatch(c, seg.thigh_sensor, seg.shank_sensor);
    });
    m.def("_check_calibration_matches",
          [](const Calibration& c, const AlignedSegment& seg, const std::string& where, bool force) {
              check_calibration_matches(c, seg.thigh_sensor, seg.shank_sensor, where, force);
          });
}

}  // namespace kneeimu::python
