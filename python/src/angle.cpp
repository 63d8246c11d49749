// Angle stage: the per-sample estimator, the batch call, and the result as NumPy views.
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "common.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::python {
namespace {

/// The angle stage's output of one or more segments, with each sample's time (angles.csv's rows).
struct Angles {
    std::vector<KneeAngleSample> samples;
    std::vector<double> time_s;
    std::optional<KneeSide> side;  ///< the leg (angles()' side, else the calibration's): gait()'s default
};

// A KneeAngleSample field of every sample: a strided view (no copy).
template <class T>
py::array sample_view(py::object self, const T KneeAngleSample::*field) {
    const auto& s = self.cast<const Angles&>().samples;
    const T* p = s.empty() ? nullptr : &(s.front().*field);
    return view(p, {static_cast<py::ssize_t>(s.size())}, {sizeof(KneeAngleSample)}, self);
}
// The same in degrees (a new array: angles.csv's columns).
py::array sample_deg(const Angles& a, const double KneeAngleSample::*field) {
    py::array_t<double> out(static_cast<py::ssize_t>(a.samples.size()));
    double* p = out.mutable_data();
    for (std::size_t k = 0; k < a.samples.size(); ++k) p[k] = a.samples[k].*field * kDegPerRad;
    return out;
}

// estimate_angles(seg, est, out) written straight into the result (no second copy of a long trial).
void append_segment_angles(Angles& out, const AlignedSegment& seg, KneeAngleEstimator& est) {
    const std::size_t n0 = out.samples.size();
    out.samples.resize(n0 + seg.size());
    out.time_s.resize(n0 + seg.size());
    for (std::size_t k = 0; k < seg.size(); ++k) {
        out.samples[n0 + k] = est.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k],
                                         seg.shank_gyr_rad_s[k], seg.flags[k]);
        out.time_s[n0 + k] = seg.time_s(k);
    }
}

// The batch call on arrays: the buffers are read in place, sample by sample, as from a segment.
std::shared_ptr<Angles> estimate_arrays(KneeAngleEstimator& est, double rate_hz, py::handle ta, py::handle tg,
                                        py::handle sa, py::handle sg, py::handle flags, double t0_s) {
    const Array a1 = as_n3(ta, "thigh_acc_m_s2"), g1 = as_n3(tg, "thigh_gyr_rad_s");
    const Array a2 = as_n3(sa, "shank_acc_m_s2"), g2 = as_n3(sg, "shank_gyr_rad_s");
    const auto n = static_cast<std::size_t>(a1.shape(0));
    for (const Array* x : {&g1, &a2, &g2})
        if (static_cast<std::size_t>(x->shape(0)) != n)
            throw Error("estimate", fmt::format("arrays of {} and {} rows", n, x->shape(0)));
    const std::vector<std::uint8_t> f = to_flags(flags, n, "flags");
    auto out = std::make_shared<Angles>();
    out->samples.resize(n);
    out->time_s.resize(n);
    py::gil_scoped_release nogil;
    using M = Eigen::Map<const Eigen::Vector3d>;
    const double *p1 = a1.data(), *q1 = g1.data(), *p2 = a2.data(), *q2 = g2.data();
    for (std::size_t k = 0; k < n; ++k) {
        out->samples[k] = est.update(M(p1 + 3 * k), M(q1 + 3 * k), M(p2 + 3 * k), M(q2 + 3 * k), f[k]);
        out->time_s[k] = t0_s + static_cast<double>(k) / rate_hz;
    }
    return out;
}

}  // namespace

void init_angle(py::module_& m) {
    py::class_<KneeAngleParams>(m, "KneeAngleParams", "Fusion settings of the angle stage (C++ defaults)")
        .def(py::init<>())
        .def_readwrite("fusion_time_constant_s", &KneeAngleParams::fusion_time_constant_s)
        .def_readwrite("min_plane_fraction", &KneeAngleParams::min_plane_fraction)
        .def_readwrite("estimate_bias", &KneeAngleParams::estimate_bias)
        .def_readwrite("still_gyr_rad_s", &KneeAngleParams::still_gyr_rad_s)
        .def_readwrite("still_acc_dev_m_s2", &KneeAngleParams::still_acc_dev_m_s2)
        .def_readwrite("still_min_s", &KneeAngleParams::still_min_s)
        .def_readwrite("bias_time_constant_s", &KneeAngleParams::bias_time_constant_s);

    py::class_<KneeAngleSample>(m, "KneeAngleSample", "One output sample of update() [rad, rad/s]")
        .def_readonly("fused_rad", &KneeAngleSample::fused_rad)
        .def_readonly("gyr_rad", &KneeAngleSample::gyr_rad)
        .def_readonly("acc_rad", &KneeAngleSample::acc_rad)
        .def_readonly("shank_rate_rad_s", &KneeAngleSample::shank_rate_rad_s)
        .def_readonly("flags", &KneeAngleSample::flags)
        .def("__repr__", [](const KneeAngleSample& s) {
            return fmt::format("KneeAngleSample(fused_rad={}, gyr_rad={}, acc_rad={}, shank_rate_rad_s={}, flags={})",
                               s.fused_rad, s.gyr_rad, s.acc_rad, s.shank_rate_rad_s, s.flags);
        });

    py::class_<KneeAngleState>(m, "KneeAngleState", "What the estimator carries from sample to sample")
        .def_readonly("fused_rad", &KneeAngleState::fused_rad)
        .def_readonly("gyr_rad", &KneeAngleState::gyr_rad)
        .def_readonly("samples", &KneeAngleState::samples)
        .def_readonly("acc_samples", &KneeAngleState::acc_samples)
        .def_readonly("still_samples", &KneeAngleState::still_samples)
        .def_readonly("bias_samples", &KneeAngleState::bias_samples)
        .def_readonly("flex_bias_rad_s", &KneeAngleState::flex_bias_rad_s);

    py::class_<Angles, std::shared_ptr<Angles>>(m, "Angles",
        "The angle stage's output: one value per aligned sample (angles.csv's rows)")
        .def_property_readonly("time_s", [](py::object self) { return view1(self.cast<const Angles&>().time_s, self); })
        .def_property("side", [](const Angles& a) { return knee_side_name(a.side); },
                      [](Angles& a, const std::optional<std::string>& s) { a.side = knee_side_from(s); },
                      "The leg: \"left\", \"right\" or None (unknown); gait() of these angles records it")
        .def_property_readonly("fused_rad", [](py::object self) { return sample_view(self, &KneeAngleSample::fused_rad); })
        .def_property_readonly("gyr_rad", [](py::object self) { return sample_view(self, &KneeAngleSample::gyr_rad); })
        .def_property_readonly("acc_rad", [](py::object self) { return sample_view(self, &KneeAngleSample::acc_rad); })
        .def_property_readonly("shank_rate_rad_s",
                               [](py::object self) { return sample_view(self, &KneeAngleSample::shank_rate_rad_s); })
        .def_property_readonly("flags", [](py::object self) { return sample_view(self, &KneeAngleSample::flags); })
        .def_property_readonly("knee_flexion_deg", [](const Angles& a) { return sample_deg(a, &KneeAngleSample::fused_rad); })
        .def_property_readonly("gyr_only_deg", [](const Angles& a) { return sample_deg(a, &KneeAngleSample::gyr_rad); })
        .def_property_readonly("acc_only_deg", [](const Angles& a) { return sample_deg(a, &KneeAngleSample::acc_rad); })
        .def_property_readonly("shank_rate_deg_s",
                               [](const Angles& a) { return sample_deg(a, &KneeAngleSample::shank_rate_rad_s); })
        .def("__len__", [](const Angles& a) { return a.samples.size(); });

    py::class_<KneeAngleEstimator>(m, "_KneeAngleEstimator")
        .def(py::init<const Calibration&, double, const KneeAngleParams&>(), py::arg("calibration"),
             py::arg("rate_hz"), py::arg("params"))
        .def(
            "update",
            [](KneeAngleEstimator& e, py::handle ta, py::handle tg, py::handle sa, py::handle sg, std::uint8_t flags) {
                return e.update(to_vec3(ta, "thigh_acc_m_s2"), to_vec3(tg, "thigh_gyr_rad_s"),
                                to_vec3(sa, "shank_acc_m_s2"), to_vec3(sg, "shank_gyr_rad_s"), flags);
            },
            py::arg("thigh_acc_m_s2"), py::arg("thigh_gyr_rad_s"), py::arg("shank_acc_m_s2"),
            py::arg("shank_gyr_rad_s"), py::arg("flags") = 0,
            "One aligned sample of both sensors [m/s^2, rad/s] -> KneeAngleSample [rad]")
        .def("_estimate_segment",
             [](KneeAngleEstimator& e, const AlignedSegment& seg) {
                 auto out = std::make_shared<Angles>();
                 py::gil_scoped_release nogil;
                 append_segment_angles(*out, seg, e);
                 return out;
             })
        .def("_estimate_arrays", &estimate_arrays)
        .def("reset", &KneeAngleEstimator::reset, "Forget the past: the next sample starts from its accelerometer angle")
        // Copies: a state kept by the caller does not change as the estimator goes on.
        .def_property("state", [](const KneeAngleEstimator& e) { return e.state(); }, &KneeAngleEstimator::set_state)
        .def_property_readonly("params", [](const KneeAngleEstimator& e) { return e.params(); });

    // The `kneeimu angle` path: every segment afresh, one result in time order.
    m.def("_angles", [](const std::vector<std::shared_ptr<AlignedSegment>>& segs, const Calibration& cal,
                        const KneeAngleParams& params) {
        auto out = std::make_shared<Angles>();
        py::gil_scoped_release nogil;
        for (const auto& s : segs) {
            KneeAngleEstimator est(cal, s->rate_hz, params);
            append_segment_angles(*out, *s, est);
        }
        return out;
    });
    // The C++ batch call alone, timed in C++ (bench/bench_python.py compares against it) [s].
    m.def("_time_cpp_batch", [](const AlignedSegment& seg, const Calibration& cal, const KneeAngleParams& params) {
        py::gil_scoped_release nogil;
        const auto t0 = std::chrono::steady_clock::now();
        const auto out = estimate_angles(seg, cal, params);
        const auto t1 = std::chrono::steady_clock::now();
        if (out.size() != seg.size()) throw Error("bench", "wrong sample count");
        return std::chrono::duration<double>(t1 - t0).count();
    });
}

}  // namespace kneeimu::python
