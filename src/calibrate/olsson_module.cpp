// Calibration stage, module side: the entry point of libkneeimu_olsson.so (olsson_module.hpp). The
// module holds axis_olsson.cpp (CMakeLists.txt: KNEEIMU_OLSSON_SOURCES) and links Ceres.
#include "calibrate/olsson_module.hpp"

namespace kneeimu::detail {
namespace {

const OlssonModule kModule{{KNEEIMU_MODULE_VERSION}, &fit_olsson_axes};

}  // namespace
}  // namespace kneeimu::detail

extern "C" KNEEIMU_MODULE_EXPORT const void* kneeimu_olsson_module() { return &kneeimu::detail::kModule; }
