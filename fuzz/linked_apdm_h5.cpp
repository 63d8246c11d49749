// fuzz_apdm_h5 and fuzz_read_imu hold the .h5 reader's code itself (fuzz/CMakeLists.txt): this replaces the read
// stage's loader (apdm_h5_loader.cpp), so the reader runs from the program, not from the module
// libkneeimu_apdm_h5.so that dlopen would load after libFuzzer has taken stock of its coverage.
#include "read/apdm_h5_module.hpp"

extern "C" const void* kneeimu_apdm_h5_module();

namespace kneeimu::detail {

MultiRead read_apdm_h5_devices(const std::string& path, const ReadOptions& o) {
    return static_cast<const ApdmH5Module*>(kneeimu_apdm_h5_module())->read_devices(path, o);
}

}  // namespace kneeimu::detail
