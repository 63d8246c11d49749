// Reading stage: APDM .h5 files through the module libkneeimu_apdm_h5.so (apdm_h5.cpp), loaded on
// the first .h5 file: libhdf5 (and the curl, OpenSSL, Kerberos it brings) stays out of every other run.
#include "read/apdm_h5_module.hpp"
#include "read/readers.hpp"

namespace kneeimu::detail {

MultiRead read_apdm_h5_devices(const std::string& path, const ReadOptions& o) {
    const auto* m = static_cast<const ApdmH5Module*>(
        module_entry(kApdmH5ModuleFile, kApdmH5ModuleEntry, path, "reading an APDM .h5 file"));
    return m->read_devices(path, o);
}

}  // namespace kneeimu::detail
