// fuzz_calibrate_angle and fuzz_stream hold Olsson's fit itself (KNEEIMU_OLSSON_SOURCES, fuzz/CMakeLists.txt):
// this replaces the calibrate stage's loader (olsson_loader.cpp), so the fit runs from the program, not
// from the module libkneeimu_olsson.so that dlopen would load after libFuzzer has taken stock of its coverage.
#include "calibrate/olsson_module.hpp"

extern "C" const void* kneeimu_olsson_module();

namespace kneeimu::detail {

const OlssonModule& olsson_module(const std::string&) {
    return *static_cast<const OlssonModule*>(kneeimu_olsson_module());
}

}  // namespace kneeimu::detail
