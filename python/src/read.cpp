// Read and align stages: ImuRecording and AlignedSegment with their samples as NumPy views.
#include <cmath>
#include <memory>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "common.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"

namespace kneeimu::python {
namespace {

ReadOptions read_options(double rate_hz, const std::string& device, const std::string& columns,
                         const std::string& gyr_unit, const std::string& acc_unit, const std::string& time_unit) {
    return {.rate_hz = rate_hz, .device = device, .columns = columns, .gyr_unit = gyr_unit, .acc_unit = acc_unit,
            .time_unit = time_unit};
}

// One device of `kneeimu info --json` (the command line's own writer is in apps/).
py::dict device_dict(const DeviceSummary& d) {
    using namespace pybind11::literals;
    return py::dict("device_id"_a = d.device_id, "label"_a = d.label, "rate_hz"_a = d.rate_hz,
                    "rate_origin"_a = d.rate_origin, "channels"_a = d.channels, "samples"_a = d.samples,
                    "duration_s"_a = d.duration_s, "first_counter"_a = d.first_counter, "last_counter"_a = d.last_counter,
                    "lost_packets"_a = d.lost_packets, "bad_values"_a = d.bad_values, "readable"_a = d.readable,
                    "note"_a = d.note);
}

// A recording made in Python: copies the arrays into the library's layout.
std::shared_ptr<ImuRecording> make_recording(py::handle acc, py::handle gyr, double rate_hz, py::handle counter,
                                             const std::string& device_id, const std::string& source) {
    auto r = std::make_shared<ImuRecording>();
    r->acc_m_s2 = to_vec3s(acc, "acc_m_s2");
    r->gyr_rad_s = to_vec3s(gyr, "gyr_rad_s");
    if (r->gyr_rad_s.size() != r->acc_m_s2.size())
        throw Error("gyr_rad_s", fmt::format("{} rows, acc_m_s2 has {}", r->gyr_rad_s.size(), r->acc_m_s2.size()));
    if (!readable_rate(rate_hz))
        throw Error("rate_hz", fmt::format("{} Hz is outside {:g}..{:g} Hz, the rates kneeimu reads", rate_hz,
                                           kMinSampleRateHz, kMaxSampleRateHz));
    r->rate_hz = rate_hz;
    r->device_id = device_id;
    r->source = source;
    const std::size_t n = r->acc_m_s2.size();
    if (counter.is_none()) {
        for (std::size_t k = 0; k < n; ++k) r->counter.push_back(static_cast<std::int64_t>(k));
        r->counter_origin = CounterOrigin::row_number;
    } else {
        const auto c = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(counter);
        if (!c || c.ndim() != 1 || static_cast<std::size_t>(c.shape(0)) != n) {
            PyErr_Clear();
            throw Error("counter", fmt::format("expected {} integers", n));
        }
        r->counter.assign(c.data(), c.data() + n);
        for (std::size_t k = 1; k < n; ++k)
            if (r->counter[k] <= r->counter[k - 1]) throw Error("counter", fmt::format("does not increase at index {}", k));
    }
    // As a reader stores them: impossible values are bad values (NaN), repaired by align.
    for (std::size_t k = 0; k < n; ++k)
        for (int i = 0; i < 3; ++i) {
            if (impossible_acc(r->acc_m_s2[k][i])) r->acc_m_s2[k][i] = std::nan("");
            if (impossible_gyr(r->gyr_rad_s[k][i])) r->gyr_rad_s[k][i] = std::nan("");
        }
    for (std::size_t k = 0; k < n; ++k) r->line.push_back(0);
    return r;
}

std::shared_ptr<AlignedSegment> make_segment(py::handle ta, py::handle tg, py::handle sa, py::handle sg, double rate_hz,
                                             py::handle flags, double t0_s) {
    auto s = std::make_shared<AlignedSegment>();
    s->thigh_acc_m_s2 = to_vec3s(ta, "thigh_acc_m_s2");
    s->thigh_gyr_rad_s = to_vec3s(tg, "thigh_gyr_rad_s");
    s->shank_acc_m_s2 = to_vec3s(sa, "shank_acc_m_s2");
    s->shank_gyr_rad_s = to_vec3s(sg, "shank_gyr_rad_s");
    const std::size_t n = s->thigh_acc_m_s2.size();
    for (const auto* v : {&s->thigh_gyr_rad_s, &s->shank_acc_m_s2, &s->shank_gyr_rad_s})
        if (v->size() != n) throw Error("segment", fmt::format("arrays of {} and {} rows", n, v->size()));
    if (!readable_rate(rate_hz))
        throw Error("rate_hz", fmt::format("{} Hz is outside {:g}..{:g} Hz, the rates kneeimu reads", rate_hz,
                                           kMinSampleRateHz, kMaxSampleRateHz));
    s->rate_hz = rate_hz;
    s->t0_s = t0_s;
    s->flags = to_flags(flags, n, "flags");
    s->thigh_sensor.rate_hz = s->shank_sensor.rate_hz = rate_hz;
    return s;
}

py::array segment_time(const AlignedSegment& s) {
    py::array_t<double> t(static_cast<py::ssize_t>(s.size()));
    double* p = t.mutable_data();
    for (std::size_t k = 0; k < s.size(); ++k) p[k] = s.time_s(k);
    return t;
}

}  // namespace

void init_read(py::module_& m) {
    py::class_<ImuRecording, std::shared_ptr<ImuRecording>>(m, "Recording",
        "One sensor's samples as read (SI units, sensor frame; bad values are NaN)")
        .def(py::init(&make_recording), py::arg("acc_m_s2"), py::arg("gyr_rad_s"), py::arg("rate_hz"),
             py::arg("counter") = py::none(), py::arg("device_id") = "", py::arg("source") = "")
        .def_readonly("source", &ImuRecording::source)
        .def_readonly("device_id", &ImuRecording::device_id)
        .def_readonly("rate_hz", &ImuRecording::rate_hz)
        .def_readonly("clock_start_s", &ImuRecording::clock_start_s,
                      "time of the first row on the file's clock [s] (counters from a time column); NaN otherwise")
        .def_property_readonly(
            "counter_origin",
            [](const ImuRecording& r) {
                return r.counter_origin == CounterOrigin::packet_counter ? "packet_counter"
                       : r.counter_origin == CounterOrigin::time_column  ? "time_column"
                                                                         : "row_number";
            },
            "what the counters count: 'packet_counter', 'time_column' or 'row_number' (two recordings are paired "
            "on their counters only when both are of one kind)")
        .def_property_readonly("counter", [](py::object self) { return view1(self.cast<ImuRecording&>().counter, self); })
        .def_property_readonly("acc_m_s2", [](py::object self) { return view3(self.cast<ImuRecording&>().acc_m_s2, self); })
        .def_property_readonly("gyr_rad_s", [](py::object self) { return view3(self.cast<ImuRecording&>().gyr_rad_s, self); })
        .def_property_readonly("line", [](py::object self) { return view1(self.cast<ImuRecording&>().line, self); })
        .def("__len__", &ImuRecording::size)
        .def("__repr__", [](const ImuRecording& r) {
            return fmt::format("<kneeimu.Recording {} device '{}' {} samples at {:g} Hz>", r.source, r.device_id,
                               r.size(), r.rate_hz);
        });

    py::class_<SensorSource>(m, "SensorSource", "Where one sensor's samples came from")
        .def_readonly("file", &SensorSource::file)
        .def_readonly("device_id", &SensorSource::device_id)
        .def_readonly("rate_hz", &SensorSource::rate_hz)
        .def("__repr__", [](const SensorSource& s) {
            return fmt::format("SensorSource(file='{}', device_id='{}', rate_hz={:g})", s.file, s.device_id, s.rate_hz);
        });

    py::class_<AlignedSegment, std::shared_ptr<AlignedSegment>>(m, "Segment",
        "Thigh and shank on one repaired sample grid (sample k of every array is one instant)")
        .def(py::init(&make_segment), py::arg("thigh_acc_m_s2"), py::arg("thigh_gyr_rad_s"), py::arg("shank_acc_m_s2"),
             py::arg("shank_gyr_rad_s"), py::arg("rate_hz"), py::arg("flags") = py::none(), py::arg("t0_s") = 0.0)
        .def_readonly("rate_hz", &AlignedSegment::rate_hz)
        .def_readonly("t0_s", &AlignedSegment::t0_s)
        .def_readonly("first_counter", &AlignedSegment::first_counter)
        .def_readonly("thigh_sensor", &AlignedSegment::thigh_sensor)
        .def_readonly("shank_sensor", &AlignedSegment::shank_sensor)
        .def_property_readonly("time_s", &segment_time)
        .def_property_readonly("thigh_acc_m_s2", [](py::object self) { return view3(self.cast<AlignedSegment&>().thigh_acc_m_s2, self); })
        .def_property_readonly("thigh_gyr_rad_s", [](py::object self) { return view3(self.cast<AlignedSegment&>().thigh_gyr_rad_s, self); })
        .def_property_readonly("shank_acc_m_s2", [](py::object self) { return view3(self.cast<AlignedSegment&>().shank_acc_m_s2, self); })
        .def_property_readonly("shank_gyr_rad_s", [](py::object self) { return view3(self.cast<AlignedSegment&>().shank_gyr_rad_s, self); })
        .def_property_readonly("flags", [](py::object self) { return view1(self.cast<AlignedSegment&>().flags, self); })
        .def("__len__", &AlignedSegment::size)
        .def("__repr__", [](const AlignedSegment& s) {
            return fmt::format("<kneeimu.Segment {} samples at {:g} Hz from {:g} s>", s.size(), s.rate_hz, s.t0_s);
        });

    m.def("_read",
          [](const std::string& path, const std::string& format, double rate_hz, const std::string& device,
             const std::string& columns, const std::string& gyr_unit, const std::string& acc_unit,
             const std::string& time_unit) {
              const ReadOptions o = read_options(rate_hz, device, columns, gyr_unit, acc_unit, time_unit);
              py::gil_scoped_release nogil;
              return std::make_shared<ImuRecording>(format.empty() ? read_imu(path, o)
                                                                   : read_imu_as(path, format_from(format), o));
          });
    m.def("_read_all",
          [](const std::string& path, double rate_hz, const std::string& columns, const std::string& gyr_unit,
             const std::string& acc_unit, const std::string& time_unit) {
              const ReadOptions o = read_options(rate_hz, "", columns, gyr_unit, acc_unit, time_unit);
              std::vector<std::shared_ptr<ImuRecording>> out;
              py::gil_scoped_release nogil;
              for (auto& r : read_imu_all(path, o)) out.push_back(std::make_shared<ImuRecording>(std::move(r)));
              return out;
          });
    m.def("_info", [](const std::string& path) {
        using namespace pybind11::literals;
        const FileSummary s = probe_imu(path);
        py::list devices;
        for (const auto& d : s.devices) devices.append(device_dict(d));
        return py::dict("path"_a = s.path, "format"_a = format_name(s.format), "notes"_a = s.notes, "devices"_a = devices);
    });
    m.def("_align", [](const ImuRecording& thigh, const ImuRecording& shank, double max_gap_s, bool split) {
        AlignOptions o;
        o.max_gap_s = max_gap_s;
        o.split = split;
        std::vector<std::shared_ptr<AlignedSegment>> out;
        py::gil_scoped_release nogil;
        for (auto& s : align(thigh, shank, o)) out.push_back(std::make_shared<AlignedSegment>(std::move(s)));
        return out;
    });
}

}  // namespace kneeimu::python
