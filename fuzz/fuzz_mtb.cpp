// libFuzzer target: the Xsens .mtb reader (Xbus messages) and its probe on arbitrary bytes.
#include "fuzz_common.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string& path = kneeimu_fuzz::write_input(data, size, "input.mtb");
    try {
        (void)kneeimu::probe_imu(path);
    } catch (const kneeimu::Error&) {
    }
    try {
        auto all = kneeimu::read_imu_all(path);  // read_xsens_mtb is declared in read.hpp but not defined
        if (all.size() >= 2) (void)kneeimu::align(all[0], all[1]);
    } catch (const kneeimu::Error&) {
    }
    return 0;
}
