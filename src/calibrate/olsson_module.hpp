// Internal to the calibration stage: the interface of the module libkneeimu_olsson.so, Olsson's axis
// fit (axis_olsson.cpp), the one fit that uses Ceres. olsson_loader.cpp loads it on the first Olsson
// fit, so every other calibration loads neither Ceres nor SuiteSparse, BLAS, glog.
#pragma once

#include <string>

#include "kneeimu/calibration.hpp"
#include "util/module.hpp"

namespace kneeimu::detail {

/// What kneeimu_olsson_module() returns.
struct OlssonModule {
    ModuleHeader header;
    decltype(&kneeimu::fit_olsson_axes) fit_olsson_axes;
};

inline constexpr const char* kOlssonModuleFile = "libkneeimu_olsson.so";
inline constexpr const char* kOlssonModuleEntry = "kneeimu_olsson_module";

/// The module, loaded on the first call; one that cannot be loaded is an Error(where, ...).
const OlssonModule& olsson_module(const std::string& where);

}  // namespace kneeimu::detail
