// Internal to the read stage: the interface of the module libkneeimu_apdm_h5.so (apdm_h5.cpp),
// which apdm_h5_loader.cpp loads on the first .h5 file.
#pragma once

#include <string>

#include "kneeimu/read.hpp"
#include "read/readers.hpp"
#include "util/module.hpp"

namespace kneeimu::detail {

/// What kneeimu_apdm_h5_module() returns.
struct ApdmH5Module {
    ModuleHeader header;
    MultiRead (*read_devices)(const std::string& path, const ReadOptions& o);
};

inline constexpr const char* kApdmH5ModuleFile = "libkneeimu_apdm_h5.so";
inline constexpr const char* kApdmH5ModuleEntry = "kneeimu_apdm_h5_module";

}  // namespace kneeimu::detail
