// libFuzzer target: the format-detecting path (read_imu / read_imu_all / probe_imu) on arbitrary
// bytes in a .csv file: Movella DOT CSV, APDM CSV, Xsens text without `//` header, .mtb bytes, ...
// The first byte picks the file name's extension and a few options (generic CSV column mapping,
// units, --rate), the rest is the file.
#include "fuzz_common.hpp"
#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const std::uint8_t sel = data[0];
    static const char* names[] = {"input.csv", "input_00B421E6.txt", "input.dat", "input.csv"};
    const std::string& path = kneeimu_fuzz::write_input(data + 1, size - 1, names[sel & 3]);
    kneeimu::ReadOptions o;
    if (sel & 4) o.rate_hz = 100.0;
    if (sel & 8) {
        o.columns = (sel & 16) ? "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz,counter=n"
                               : "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
        o.time_unit = (sel & 32) ? "ms" : "s";
    }
    if (sel & 64) o.gyr_unit = "deg/s";
    if (sel & 128) o.acc_unit = "g";
    try {
        (void)kneeimu::detect_format(path);
    } catch (const kneeimu::Error&) {
    }
    try {
        (void)kneeimu::probe_imu(path, o);
    } catch (const kneeimu::Error&) {
    }
    try {
        auto all = kneeimu::read_imu_all(path, o);
        if (!all.empty()) {
            kneeimu::AlignOptions ao;
            ao.split = (sel & 1) != 0;
            (void)kneeimu::align(all.front(), all.back(), ao);
        }
    } catch (const kneeimu::Error&) {
    }
    return 0;
}
