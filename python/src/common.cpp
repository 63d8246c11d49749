// Arrays in and out, and the enum names (common.hpp).
#include "common.hpp"

#include <cstring>
#include <utility>

#include <fmt/format.h>

#include "kneeimu/error.hpp"

namespace kneeimu::python {

std::string fspath(py::handle p) { return py::module_::import("os").attr("fspath")(p).cast<std::string>(); }

Array as_n3(py::handle a, const char* name) {
    Array arr = Array::ensure(a);
    if (!arr) {
        PyErr_Clear();
        throw Error(name, "expected an array of numbers of shape (n, 3)");
    }
    if (arr.ndim() != 2 || arr.shape(1) != 3)
        throw Error(name, fmt::format("expected shape (n, 3), got {} dimension(s){}", arr.ndim(),
                                      arr.ndim() == 2 ? fmt::format(" ({}, {})", arr.shape(0), arr.shape(1)) : ""));
    return arr;
}

Array as_n(py::handle a, const char* name, py::ssize_t n) {
    Array arr = Array::ensure(a);
    if (!arr) {
        PyErr_Clear();
        throw Error(name, "expected a 1-D array of numbers");
    }
    if (arr.ndim() != 1) throw Error(name, fmt::format("expected a 1-D array, got {} dimensions", arr.ndim()));
    if (n >= 0 && arr.shape(0) != n)
        throw Error(name, fmt::format("{} values, expected {}", arr.shape(0), n));
    return arr;
}

Vec3s to_vec3s(py::handle a, const char* name) {
    const Array arr = as_n3(a, name);
    const double* p = arr.data();
    Vec3s v(static_cast<std::size_t>(arr.shape(0)));
    for (std::size_t k = 0; k < v.size(); ++k) v[k] = Eigen::Vector3d(p[3 * k], p[3 * k + 1], p[3 * k + 2]);
    return v;
}

Eigen::Vector3d to_vec3(py::handle a, const char* name) {
    // Lists and tuples without creating an array: update() is called per sample.
    if (PyList_Check(a.ptr()) || PyTuple_Check(a.ptr())) {
        PyObject* seq = a.ptr();
        if (PySequence_Fast_GET_SIZE(seq) == 3) {
            PyObject** items = PySequence_Fast_ITEMS(seq);
            Eigen::Vector3d v(PyFloat_AsDouble(items[0]), PyFloat_AsDouble(items[1]), PyFloat_AsDouble(items[2]));
            if (!PyErr_Occurred()) return v;
            PyErr_Clear();
        }
        throw Error(name, "expected three numbers");
    }
    // A float64 array of three: read in place (no new array object per call).
    if (py::detail::npy_api::get().PyArray_Check_(a.ptr())) {
        const auto* arr = py::detail::array_proxy(a.ptr());
        const auto* d = py::detail::array_descriptor_proxy(arr->descr);
        if (arr->nd == 1 && arr->dimensions[0] == 3 && d->type_num == py::detail::npy_api::NPY_DOUBLE_ &&
            d->byteorder != '>') {
            Eigen::Vector3d v;
            for (int i = 0; i < 3; ++i) std::memcpy(&v[i], arr->data + i * arr->strides[0], sizeof(double));
            return v;
        }
    }
    const Array arr = as_n(a, name, 3);
    const double* p = arr.data();
    return {p[0], p[1], p[2]};
}

py::array_t<double> from_vec3(const Eigen::Vector3d& v) {
    py::array_t<double> a(3);
    for (int i = 0; i < 3; ++i) a.mutable_at(i) = v[i];
    return a;
}

std::vector<std::uint8_t> to_flags(py::handle a, std::size_t n, const char* name) {
    if (a.is_none()) return std::vector<std::uint8_t>(n, 0);
    const Array arr = as_n(a, name, static_cast<py::ssize_t>(n));
    std::vector<std::uint8_t> f(n);
    for (std::size_t k = 0; k < n; ++k) {
        const double v = arr.data()[k];
        if (!(v >= 0 && v <= 255 && v == static_cast<double>(static_cast<int>(v))))
            throw Error(name, fmt::format("value {} at index {} is not a flag byte (0..255)", v, k));
        f[k] = static_cast<std::uint8_t>(v);
    }
    return f;
}

namespace {

/// The enum value among `values` whose library name (to_string) is `s`, else kneeimu::Error naming
/// `what` and the choices. The words are the library's: no list of names is kept here.
template <class E>
E from_name(const std::string& s, std::initializer_list<E> values, const char* what) {
    std::string list;
    for (const E e : values) {
        const std::string name(to_string(e));
        if (s == name) return e;
        list += (list.empty() ? "" : ", ") + name;
    }
    throw Error(what, fmt::format("'{}' is not allowed: use one of {}", s, list));
}

}  // namespace

AxisMethod axis_method_from(const std::string& s) {
    return from_name(s, {AxisMethod::Auto, AxisMethod::Hinge, AxisMethod::Level, AxisMethod::Olsson, AxisMethod::Pca},
                     "method");
}
std::string axis_method_name(AxisMethod m) { return std::string(to_string(m)); }
SwingPolarity polarity_from(const std::string& s) {
    return from_name(s, {SwingPolarity::Auto, SwingPolarity::Positive, SwingPolarity::Negative}, "polarity");
}
std::string polarity_name(SwingPolarity p) { return to_string(p); }
HeelStrikeRule heel_strike_rule_from(const std::string& s) {
    return from_name(s, {HeelStrikeRule::ZeroCrossing, HeelStrikeRule::FirstMinimum}, "heel_strike_rule");
}
std::string heel_strike_rule_name(HeelStrikeRule r) { return to_string(r); }
SimMotion motion_from(const std::string& s) {
    return from_name(s, {SimMotion::Calibration, SimMotion::Walking, SimMotion::SitToStand, SimMotion::StaticHold,
                         SimMotion::Stairs}, "motion");
}
std::string motion_name(SimMotion m) { return to_string(m); }
SimMounting mounting_from(const std::string& s) {
    return from_name(s, {SimMounting::Upright, SimMounting::UpsideDown, SimMounting::Random}, "mounting");
}
std::string mounting_name(SimMounting m) { return to_string(m); }
SimSide side_from(const std::string& s) { return from_name(s, {SimSide::Left, SimSide::Right}, "side"); }
std::optional<KneeSide> knee_side_from(const std::optional<std::string>& s) {
    if (!s) return std::nullopt;
    return from_name(*s, {KneeSide::left, KneeSide::right}, "side");
}
std::optional<std::string> knee_side_name(const std::optional<KneeSide>& s) {
    if (!s) return std::nullopt;
    return std::string(to_string(*s));
}

ImuFormat format_from(const std::string& s) {
    std::string list;
    for (ImuFormat f : {ImuFormat::xsens_text, ImuFormat::xsens_mtb, ImuFormat::movella_dot_csv, ImuFormat::apdm_csv,
                        ImuFormat::apdm_h5, ImuFormat::generic_csv}) {
        if (s == format_name(f)) return f;
        list += (list.empty() ? "" : ", ") + std::string(format_name(f));
    }
    throw Error("format", fmt::format("'{}' is not allowed: use one of {}", s, list));
}

std::string verdict_name(const CalibrationQuality& q) { return std::string(to_string(q.verdict)); }
std::string quality_axis_method_name(const CalibrationQuality& q) { return std::string(to_string(q.axis_method)); }

}  // namespace kneeimu::python
