// Internal to the calibration stage: the interface of the module libkneeimu_fit.so, the calibration
// fit (calibrate() and the axis fits, with Ceres). fit_loader.cpp loads it on the first fit, so a
// command that only reads, or applies a saved calibration, does not load Ceres, SuiteSparse, BLAS.
#pragma once

#include "kneeimu/calibration.hpp"
#include "util/module.hpp"

namespace kneeimu::detail {

/// What kneeimu_fit_module() returns: the public fit functions of calibration.hpp.
struct FitModule {
    ModuleHeader header;
    decltype(&kneeimu::calibrate) calibrate;
    decltype(&kneeimu::fit_level_axes) fit_level_axes;
    decltype(&kneeimu::hinge_rms_rad_s) hinge_rms_rad_s;
    decltype(&kneeimu::fit_olsson_axes) fit_olsson_axes;
    decltype(&kneeimu::fit_pca_axes) fit_pca_axes;
    decltype(&kneeimu::fit_joint_axes) fit_joint_axes;
};

inline constexpr const char* kFitModuleFile = "libkneeimu_fit.so";
inline constexpr const char* kFitModuleEntry = "kneeimu_fit_module";

}  // namespace kneeimu::detail
