// Gait stage: arrays of angles.csv's columns in, gait.json's text out (the dict is made from it in
// Python, so it holds exactly what `kneeimu gait` writes).
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "common.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/gait_files.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::python {
namespace {

/// One leg's columns, checked as load_angles_csv checks angles.csv (finite, increasing time), then split
/// into tracks (one per aligned segment) by the gait stage's own gait_inputs, as for the file.
std::vector<GaitInput> gait_tracks(py::handle time_s, py::handle flexion_deg, py::handle rate_deg_s, py::handle flags) {
    const Array t = as_n(time_s, "time_s");
    const auto n = static_cast<std::size_t>(t.shape(0));
    const Array fl = as_n(flexion_deg, "knee_flexion_deg", t.shape(0));
    const Array rt = as_n(rate_deg_s, "shank_rate_deg_s", t.shape(0));
    AnglesCsv csv;
    csv.path = "time_s";
    csv.flags = to_flags(flags, n, "flags");
    csv.has_flags = true;
    if (n < 2) throw Error("time_s", fmt::format("{} samples; at least 2 needed", n));
    for (std::size_t k = 0; k < n; ++k) {
        for (const auto& [a, name] : {std::pair{&t, "time_s"}, std::pair{&fl, "knee_flexion_deg"}, std::pair{&rt, "shank_rate_deg_s"}})
            if (!std::isfinite(a->data()[k])) throw Error(name, fmt::format("value {} at index {} is not finite", a->data()[k], k));
        if (k > 0 && !(t.data()[k] > t.data()[k - 1]))
            throw Error("time_s", fmt::format("{} at index {} does not increase (previous {})", t.data()[k], k, t.data()[k - 1]));
    }
    csv.time_s.assign(t.data(), t.data() + n);
    csv.knee_flexion_deg.assign(fl.data(), fl.data() + n);
    csv.shank_rate_deg_s.assign(rt.data(), rt.data() + n);
    return gait_inputs(std::move(csv));
}

GaitSide analyse(py::handle t, py::handle fl, py::handle rt, py::handle flags, const std::string& source,
                 const GaitParams& p, const SitToStandParams& sts) {
    const auto tracks = gait_tracks(t, fl, rt, flags);
    py::gil_scoped_release nogil;
    GaitSide s = analyse_gait(tracks, p, sts);
    s.source = source;
    return s;
}

std::string text_of(const detail::OutputFile& f) {
    std::ostringstream out;
    f.write(out);
    return out.str();
}

}  // namespace

void init_gait(py::module_& m) {
    py::class_<GaitParams>(m, "GaitParams", "Gait detector and stride analysis settings (C++ defaults)")
        .def(py::init<>())
        .def_readwrite("smoothing_window_s", &GaitParams::smoothing_window_s)
        .def_readwrite("min_swing_peak_deg_s", &GaitParams::min_swing_peak_deg_s)
        .def_readwrite("relative_swing_peak", &GaitParams::relative_swing_peak)
        .def_readwrite("peak_half_window_s", &GaitParams::peak_half_window_s)
        .def_readwrite("heel_strike_window_s", &GaitParams::heel_strike_window_s)
        .def_property("heel_strike_rule", [](const GaitParams& p) { return heel_strike_rule_name(p.heel_strike_rule); },
                      [](GaitParams& p, const std::string& s) { p.heel_strike_rule = heel_strike_rule_from(s); })
        .def_readwrite("toe_off_window_s", &GaitParams::toe_off_window_s)
        .def_readwrite("toe_off_stride_share", &GaitParams::toe_off_stride_share)
        .def_readwrite("min_half_window_s", &GaitParams::min_half_window_s)
        .def_readwrite("min_stride_s", &GaitParams::min_stride_s)
        .def_readwrite("max_stride_s", &GaitParams::max_stride_s)
        .def_readwrite("min_bout_strides", &GaitParams::min_bout_strides)
        .def_readwrite("min_swing_flexion_deg", &GaitParams::min_swing_flexion_deg)
        .def_readwrite("relative_swing_flexion", &GaitParams::relative_swing_flexion)
        .def_readwrite("swing_history", &GaitParams::swing_history)
        .def_readwrite("bridge_min_stride_ratio", &GaitParams::bridge_min_stride_ratio)
        .def_readwrite("bridge_max_stride_ratio", &GaitParams::bridge_max_stride_ratio)
        .def_property("polarity", [](const GaitParams& p) { return polarity_name(p.polarity); },
                      [](GaitParams& p, const std::string& s) { p.polarity = polarity_from(s); })
        .def_readwrite("min_stance_percent", &GaitParams::min_stance_percent)
        .def_readwrite("max_stance_percent", &GaitParams::max_stance_percent)
        .def_readwrite("loading_response_percent", &GaitParams::loading_response_percent)
        .def_readwrite("trend_window_s", &GaitParams::trend_window_s)
        .def_readwrite("stair_ascent_min_contact_deg", &GaitParams::stair_ascent_min_contact_deg)
        .def_readwrite("stair_ascent_min_extension_deg", &GaitParams::stair_ascent_min_extension_deg)
        .def_readwrite("stair_descent_max_contact_deg", &GaitParams::stair_descent_max_contact_deg)
        .def_readwrite("stair_descent_min_loaded_flexion_deg", &GaitParams::stair_descent_min_loaded_flexion_deg)
        .def_readwrite("stair_descent_window_start_percent", &GaitParams::stair_descent_window_start_percent)
        .def_readwrite("stair_descent_window_end_percent", &GaitParams::stair_descent_window_end_percent)
        .def_readwrite("min_stair_bout_strides", &GaitParams::min_stair_bout_strides);

    py::class_<SitToStandParams>(m, "SitToStandParams", "Sit-to-stand detection settings (C++ defaults)")
        .def(py::init<>())
        .def_readwrite("seated_min_flexion_deg", &SitToStandParams::seated_min_flexion_deg)
        .def_readwrite("standing_max_flexion_deg", &SitToStandParams::standing_max_flexion_deg)
        .def_readwrite("still_rate_deg_s", &SitToStandParams::still_rate_deg_s)
        .def_readwrite("min_transition_s", &SitToStandParams::min_transition_s)
        .def_readwrite("min_seated_s", &SitToStandParams::min_seated_s);

    // (gait.json text, strides CSV text) of one leg (of side `side`, or unknown), or of both with
    // `right` = (time_s, knee_flexion_deg, shank_rate_deg_s, flags, source).
    m.def("_gait", [](py::handle t, py::handle fl, py::handle rt, py::handle flags, const std::string& source,
                      py::object right, const std::optional<std::string>& side, const GaitParams& p,
                      const SitToStandParams& sts) {
        if (!(p.min_stride_s < p.max_stride_s))
            throw Error("min_stride_s", fmt::format("{} s is not below max_stride_s {} s", p.min_stride_s, p.max_stride_s));
        if (side && !right.is_none())  // as `kneeimu gait --side` with --angles-right
            throw Error("side", "not with right: the two legs are the first (left) and right (right)");
        GaitSide left = analyse(t, fl, rt, flags, source, p, sts);
        left.side = knee_side_from(side);
        std::optional<GaitSide> r;
        if (!right.is_none()) {
            const auto x = right.cast<py::tuple>();
            r = analyse(x[0], x[1], x[2], x[3], x[4].cast<std::string>(), p, sts);
            left.side = KneeSide::left;  // as `kneeimu gait --angles-right`
            r->side = KneeSide::right;
        }
        const GaitSide* rp = r ? &*r : nullptr;
        return py::make_tuple(text_of(gait_json_output("", left, rp, p)), text_of(gait_strides_output("", left, rp)));
    });
}

}  // namespace kneeimu::python
