// libFuzzer target: calibrate + estimate_angles on a short aligned segment made of the fuzz bytes.
// Layout: byte 0 = options (rate, axis method, zero period, force), then 12 floats per sample
// (thigh acc, thigh gyr, shank acc, shank gyr), at most 600 samples. `calibrate` may refuse the
// data with kneeimu::Error; it must not crash, hang or trip a sanitizer. The angles are computed
// with the calibration found, or (when refused) with a fuzzed calibration from the first floats.
#include <cstring>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"

namespace {
float take(const std::uint8_t*& p) {
    float f;
    std::memcpy(&f, p, sizeof f);
    p += sizeof f;
    return f;
}
Eigen::Vector3d vec(const std::uint8_t*& p) {
    const double x = take(p), y = take(p), z = take(p);
    return {x, y, z};
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const std::uint8_t sel = data[0];
    const std::uint8_t* p = data + 1;
    const std::size_t n = std::min<std::size_t>((size - 1) / 48, 600);
    if (n < 2) return 0;
    kneeimu::AlignedSegment seg;
    static const double rates[] = {100.0, 60.0, 1000.0, 1.0};
    seg.rate_hz = rates[sel & 3];
    for (std::size_t k = 0; k < n; ++k) {
        seg.thigh_acc_m_s2.push_back(vec(p));
        seg.thigh_gyr_rad_s.push_back(vec(p));
        seg.shank_acc_m_s2.push_back(vec(p));
        seg.shank_gyr_rad_s.push_back(vec(p));
        seg.flags.push_back(0);
    }
    kneeimu::CalibrationOptions co;
    co.axis_method = (sel & 4) ? kneeimu::AxisMethod::Hinge : (sel & 8) ? kneeimu::AxisMethod::Level : kneeimu::AxisMethod::Auto;
    co.force = (sel & 16) != 0;
    co.min_motion_s = 0.5;
    co.min_still_s = 0.2;
    co.max_fit_samples = 400;
    if (sel & 32) co.zero_s = std::make_pair(0.0, 0.5);
    kneeimu::Calibration cal;
    try {
        cal = kneeimu::calibrate(seg, co, {"fuzz"});
    } catch (const kneeimu::Error&) {
        const std::uint8_t* q = data + 1;
        cal.j_thigh = vec(q);
        cal.j_shank = vec(q);
        cal.o_thigh_m = vec(q);
        cal.o_shank_m = vec(q);
        cal.zero_offset_rad = 0.1;
        cal.rate_hz = seg.rate_hz;
        if (!(sel & 64)) {  // usually a well-formed one (unit axes), sometimes the raw floats
            if (!(cal.j_thigh.norm() > 1e-6) || !std::isfinite(cal.j_thigh.norm())) cal.j_thigh = Eigen::Vector3d::UnitZ();
            if (!(cal.j_shank.norm() > 1e-6) || !std::isfinite(cal.j_shank.norm())) cal.j_shank = Eigen::Vector3d::UnitZ();
            cal.j_thigh.normalize();
            cal.j_shank.normalize();
        }
    }
    try {
        kneeimu::KneeAngleParams kp;
        (void)kneeimu::estimate_angles(seg, cal, kp);
    } catch (const kneeimu::Error&) {
    }
    return 0;
}
