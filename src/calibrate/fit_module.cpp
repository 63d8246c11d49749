// Calibration stage, module side: the entry point of libkneeimu_fit.so (fit_module.hpp). The module
// holds this folder's fit sources (CMakeLists.txt: KNEEIMU_FIT_SOURCES) and links Ceres.
#include "calibrate/fit_module.hpp"

namespace kneeimu::detail {
namespace {

const FitModule kModule{{KNEEIMU_MODULE_VERSION}, &calibrate,      &fit_level_axes, &hinge_rms_rad_s,
                        &fit_olsson_axes,         &fit_pca_axes,   &fit_joint_axes};

}  // namespace
}  // namespace kneeimu::detail

extern "C" KNEEIMU_MODULE_EXPORT const void* kneeimu_fit_module() { return &kneeimu::detail::kModule; }
