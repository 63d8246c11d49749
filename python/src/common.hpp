// Shared by the binding files: NumPy views of the library's vectors (no copy), arrays in, and
// the names of the library's enums (one place to adapt when strings become enums).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "kneeimu/calibration.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"

namespace kneeimu::python {

namespace py = pybind11;
using Vec3s = std::vector<Eigen::Vector3d>;

/// A read-only NumPy array over memory that `owner` (a Python object) keeps alive: no copy.
/// `strides` in bytes; `shape` of one or two dimensions.
template <class T>
py::array view(const T* data, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides, py::handle owner) {
    py::array a(py::dtype::of<T>(), std::move(shape), std::move(strides), data, owner);
    py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
    return a;
}
/// (n, 3) float64 view of a vector of Eigen 3-vectors (contiguous: 3 doubles each).
inline py::array view3(const Vec3s& v, py::handle owner) {
    static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double));
    return view(v.empty() ? nullptr : v.front().data(), {static_cast<py::ssize_t>(v.size()), 3},
                {static_cast<py::ssize_t>(sizeof(Eigen::Vector3d)), sizeof(double)}, owner);
}
template <class T>
py::array view1(const std::vector<T>& v, py::handle owner) {
    return view(v.data(), {static_cast<py::ssize_t>(v.size())}, {sizeof(T)}, owner);
}

/// A path argument: str or os.PathLike (pathlib.Path), as os.fspath gives it.
std::string fspath(py::handle p);

/// float64 C-ordered arrays as the bindings take them (converted only when they are not).
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using FlagArray = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;

/// `a` as an (n, 3) array; throws kneeimu::Error naming `name` otherwise.
Array as_n3(py::handle a, const char* name);
/// `a` as a 1-D array of n values (n = -1: any).
Array as_n(py::handle a, const char* name, py::ssize_t n = -1);
Vec3s to_vec3s(py::handle a, const char* name);
/// One 3-vector from a NumPy array, list or tuple of three numbers (the per-sample path: fast).
Eigen::Vector3d to_vec3(py::handle a, const char* name);
/// A copy of a 3-vector (small values are returned as new arrays).
py::array_t<double> from_vec3(const Eigen::Vector3d& v);
std::vector<std::uint8_t> to_flags(py::handle a, std::size_t n, const char* name);

// ---- Names of the library's enums and word-valued fields ----------------------------------
// The Python API takes and gives these words; every conversion is here.
AxisMethod axis_method_from(const std::string& s);
std::string axis_method_name(AxisMethod m);
SwingPolarity polarity_from(const std::string& s);
std::string polarity_name(SwingPolarity p);
HeelStrikeRule heel_strike_rule_from(const std::string& s);
std::string heel_strike_rule_name(HeelStrikeRule r);
SimMotion motion_from(const std::string& s);
std::string motion_name(SimMotion m);
SimMounting mounting_from(const std::string& s);
std::string mounting_name(SimMounting m);
SimSide side_from(const std::string& s);
/// The leg of a name ("left", "right") or None: a Calibration's, Angles' or gait's side.
std::optional<KneeSide> knee_side_from(const std::optional<std::string>& s);
std::optional<std::string> knee_side_name(const std::optional<KneeSide>& s);
ImuFormat format_from(const std::string& s);
/// CalibrationQuality::verdict and ::axis_method as words (strings in the library today).
std::string verdict_name(const CalibrationQuality& q);
std::string quality_axis_method_name(const CalibrationQuality& q);

// ---- Registration, one per stage file -----------------------------------------------------
void init_read(py::module_& m);
void init_calibrate(py::module_& m);
void init_angle(py::module_& m);
void init_gait(py::module_& m);
void init_simulate(py::module_& m);

}  // namespace kneeimu::python
