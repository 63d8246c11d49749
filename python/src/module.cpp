// The extension module kneeimu._kneeimu: the stages' bindings and kneeimu::Error as a Python
// exception. The public, keyword-argument API is python/kneeimu/__init__.py.
#include <exception>

#include "common.hpp"
#include "kneeimu/error.hpp"

PYBIND11_MODULE(_kneeimu, m) {
    namespace py = pybind11;
    m.doc() = "kneeimu's C++ stages (use the package kneeimu, not this module)";

    // kneeimu.Error: a ValueError (kneeimu reports bad input, not a broken program) carrying the
    // library's one-line message, and its parts as .where and .reason.
    static py::exception<kneeimu::Error> error(m, "Error", PyExc_ValueError);
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const kneeimu::Error& e) {
            py::object exc = py::handle(error.ptr())(e.what());
            exc.attr("where") = e.where();
            exc.attr("reason") = e.reason();
            PyErr_SetObject(error.ptr(), exc.ptr());
        }
    });

    kneeimu::python::init_read(m);
    kneeimu::python::init_calibrate(m);
    kneeimu::python::init_angle(m);
    kneeimu::python::init_gait(m);
    kneeimu::python::init_simulate(m);
}
