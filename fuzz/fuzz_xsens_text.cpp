// libFuzzer target: read_xsens_text on arbitrary bytes (a .txt file), then align the recording
// with itself. kneeimu::Error is the expected answer to bad input; any other exception, crash,
// hang or sanitizer report is a finding.
#include "fuzz_common.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string& path = kneeimu_fuzz::write_input(data, size, "input_00B421E6.txt");
    kneeimu::ImuRecording rec;
    try {
        rec = kneeimu::read_xsens_text(path);
    } catch (const kneeimu::Error&) {
        try {  // a rate that had to come from the caller
            kneeimu::XsensReadOptions o;
            o.rate_hz = 100.0;
            rec = kneeimu::read_xsens_text(path, o);
        } catch (const kneeimu::Error&) {
            return 0;
        }
    }
    try {
        kneeimu::AlignOptions ao;
        ao.split = size % 2 == 0;
        (void)kneeimu::align(rec, rec, ao);
    } catch (const kneeimu::Error&) {
    }
    return 0;
}
