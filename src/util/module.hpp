// Internal: kneeimu's modules, the parts built as shared objects and loaded with dlopen on first
// use, so that a command which does not need HDF5 or Ceres does not load them (issue 16.4).
#pragma once

#include <string>
#include <string_view>

namespace kneeimu::detail {

/// What every module's entry point returns first: the loader refuses a module built from another
/// kneeimu (its C++ types could differ).
/// KNEEIMU_MODULE_VERSION (CMakeLists.txt: the project version, compiler and sanitizers) is compiled
/// into the loader and into every module.
struct ModuleHeader {
    const char* version;  ///< KNEEIMU_MODULE_VERSION of the build that made the module
};

/// The entry point `entry` (an extern "C" function returning a pointer to a struct that starts
/// with a ModuleHeader) of the module `file` ("libkneeimu_NAME.so"), looked for in
/// $KNEEIMU_MODULE_DIR where that is set, else relative to the program (or shared object) this code
/// is part of (module.cpp: module_folders). Loaded once and kept. A module or library that cannot
/// be loaded is an Error(where, "PURPOSE needs kneeimu's module ...").
const void* module_entry(const char* file, const char* entry, const std::string& where, std::string_view purpose);

}  // namespace kneeimu::detail

/// Marks a module's entry point: the one symbol a module exports (it is built with hidden visibility).
#define KNEEIMU_MODULE_EXPORT __attribute__((visibility("default")))
