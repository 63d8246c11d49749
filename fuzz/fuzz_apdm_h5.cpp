// libFuzzer target: the APDM .h5 reader on arbitrary bytes. Note: malformed HDF5 files can crash
// inside libhdf5 itself (not kneeimu code, and not instrumented); a finding is only ours when the
// top frames are in src/read/apdm_h5.cpp.
#include "fuzz_common.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string& path = kneeimu_fuzz::write_input(data, size, "input.h5");
    try {
        (void)kneeimu::read_imu_all(path);
    } catch (const kneeimu::Error&) {
    }
    return 0;
}
