// The simulator: a two-segment hinge with known truth, for examples and tests.
#include <memory>
#include <string>

#include <fmt/format.h>

#include "common.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/simulate.hpp"

namespace kneeimu::python {
namespace {

/// simulate()'s result: the recordings as Recording objects (shared, so that their arrays are
/// views) and the truth.
struct Simulation {
    std::shared_ptr<ImuRecording> thigh, shank;
    std::shared_ptr<SimTruth> truth;
};

}  // namespace

void init_simulate(py::module_& m) {
    py::class_<SimRealism>(m, "SimRealism", "Sensor errors, soft tissue, jitter, gait variability (all off by default)")
        .def(py::init<>())
        .def_static("mtw", &SimRealism::mtw)
        .def_readwrite("gyr_noise_density_rad_s_sqrt_hz", &SimRealism::gyr_noise_density_rad_s_sqrt_hz)
        .def_readwrite("acc_noise_density_m_s2_sqrt_hz", &SimRealism::acc_noise_density_m_s2_sqrt_hz)
        .def_readwrite("gyr_bias_instability_rad_s", &SimRealism::gyr_bias_instability_rad_s)
        .def_readwrite("acc_bias_m_s2", &SimRealism::acc_bias_m_s2)
        .def_readwrite("acc_bias_instability_m_s2", &SimRealism::acc_bias_instability_m_s2)
        .def_readwrite("bias_correlation_s", &SimRealism::bias_correlation_s)
        .def_readwrite("gyr_scale_error", &SimRealism::gyr_scale_error)
        .def_readwrite("acc_scale_error", &SimRealism::acc_scale_error)
        .def_readwrite("axis_misalignment_rad", &SimRealism::axis_misalignment_rad)
        .def_readwrite("tissue_displacement_m", &SimRealism::tissue_displacement_m)
        .def_readwrite("tissue_rotation_rad", &SimRealism::tissue_rotation_rad)
        .def_readwrite("tissue_freq_lo_hz", &SimRealism::tissue_freq_lo_hz)
        .def_readwrite("tissue_freq_hi_hz", &SimRealism::tissue_freq_hi_hz)
        .def_readwrite("tissue_decay_s", &SimRealism::tissue_decay_s)
        .def_readwrite("sample_jitter_s", &SimRealism::sample_jitter_s)
        .def_readwrite("stride_time_cv", &SimRealism::stride_time_cv)
        .def_readwrite("knee_amplitude_cv", &SimRealism::knee_amplitude_cv);

    py::class_<SimConfig>(m, "SimConfig", "What simulate() makes (C++ defaults)")
        .def(py::init<>())
        .def_static("realistic", &SimConfig::realistic)
        .def_property("motion", [](const SimConfig& c) { return motion_name(c.motion); },
                      [](SimConfig& c, const std::string& s) { c.motion = motion_from(s); })
        .def_readwrite("duration_s", &SimConfig::duration_s)
        .def_readwrite("rate_hz", &SimConfig::rate_hz)
        .def_property("mounting", [](const SimConfig& c) { return mounting_name(c.mounting); },
                      [](SimConfig& c, const std::string& s) { c.mounting = mounting_from(s); })
        .def_readwrite("mounting_seed", &SimConfig::mounting_seed)
        .def_readwrite("noise_seed", &SimConfig::noise_seed)
        .def_readwrite("gyr_noise_rad_s", &SimConfig::gyr_noise_rad_s)
        .def_readwrite("gyr_bias_rad_s", &SimConfig::gyr_bias_rad_s)
        .def_readwrite("gyr_bias_walk_rad_s2", &SimConfig::gyr_bias_walk_rad_s2)
        .def_readwrite("acc_noise_m_s2", &SimConfig::acc_noise_m_s2)
        .def_readwrite("packet_loss", &SimConfig::packet_loss)
        .def_readwrite("start_flexion_deg", &SimConfig::start_flexion_deg)
        .def_readwrite("hold_flexion_deg", &SimConfig::hold_flexion_deg)
        .def_readwrite("stride_time_s", &SimConfig::stride_time_s)
        .def_readwrite("thigh_motion_scale", &SimConfig::thigh_motion_scale)
        .def_readwrite("knee_motion_scale", &SimConfig::knee_motion_scale)
        .def_readwrite("first_counter", &SimConfig::first_counter)
        .def_property("side", [](const SimConfig& c) { return std::string(to_string(c.side)); },
                      [](SimConfig& c, const std::string& s) { c.side = side_from(s); })
        .def_readwrite("realism", &SimConfig::realism);

    py::class_<SimTruth, std::shared_ptr<SimTruth>>(m, "SimTruth", "What the simulated recordings really hold")
        .def_property_readonly("j_thigh", [](const SimTruth& t) { return from_vec3(t.j_thigh); })
        .def_property_readonly("j_shank", [](const SimTruth& t) { return from_vec3(t.j_shank); })
        .def_property_readonly("o_thigh_m", [](const SimTruth& t) { return from_vec3(t.o_thigh_m); })
        .def_property_readonly("o_shank_m", [](const SimTruth& t) { return from_vec3(t.o_shank_m); })
        .def_property_readonly("time_s", [](py::object self) { return view1(self.cast<const SimTruth&>().time_s, self); })
        .def_property_readonly("knee_flexion_rad",
                               [](py::object self) { return view1(self.cast<const SimTruth&>().knee_flexion_rad, self); })
        .def_property_readonly("heel_strike_s",
                               [](py::object self) { return view1(self.cast<const SimTruth&>().heel_strike_s, self); })
        .def_property_readonly("stand_up_s",
                               [](py::object self) { return view1(self.cast<const SimTruth&>().stand_up_s, self); })
        .def_readonly("config", &SimTruth::config);

    py::class_<Simulation>(m, "Simulation", "simulate()'s recordings and truth")
        .def_readonly("thigh", &Simulation::thigh)
        .def_readonly("shank", &Simulation::shank)
        .def_readonly("truth", &Simulation::truth)
        .def(
            "save",
            [](const Simulation& s, py::handle prefix) {
                write_simulation(SimResult{*s.thigh, *s.shank, *s.truth}, fspath(prefix));
            },
            py::arg("prefix"),
            "Writes PREFIX_thigh.txt, PREFIX_shank.txt, PREFIX_truth.csv, PREFIX_truth.json, as `kneeimu simulate -o`");

    m.def("_simulate", [](const SimConfig& c) {
        // As the command line: the whole recording is held in memory, so at most 10^7 samples.
        if (!(c.duration_s > 0 && c.duration_s <= 86400))
            throw Error("duration_s", fmt::format("{} s is not in 0..86400", c.duration_s));
        if (!(c.rate_hz >= 1 && c.rate_hz <= 2000)) throw Error("rate_hz", fmt::format("{} Hz is not in 1..2000", c.rate_hz));
        if (c.duration_s * c.rate_hz > 1e7)
            throw Error("duration_s", fmt::format("{} s at {} Hz is {:.3g} samples; at most 1e7 are simulated",
                                                  c.duration_s, c.rate_hz, c.duration_s * c.rate_hz));
        py::gil_scoped_release nogil;
        SimResult r = simulate(c);
        return Simulation{std::make_shared<ImuRecording>(std::move(r.thigh)),
                          std::make_shared<ImuRecording>(std::move(r.shank)),
                          std::make_shared<SimTruth>(std::move(r.truth))};
    });
}

}  // namespace kneeimu::python
