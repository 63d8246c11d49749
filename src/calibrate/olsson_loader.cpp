// Calibration stage: Olsson's axis fit through the module libkneeimu_olsson.so (olsson_module.hpp),
// loaded on the first call; its code is axis_olsson.cpp, in the module.
#include "calibrate/olsson_module.hpp"

namespace kneeimu {

const detail::OlssonModule& detail::olsson_module(const std::string& where) {
    return *static_cast<const OlssonModule*>(
        module_entry(kOlssonModuleFile, kOlssonModuleEntry, where, "Olsson's axis fit"));
}

AxisFit fit_olsson_axes(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s,
                        std::span<const Eigen::Vector3d> acc1_m_s2, std::span<const Eigen::Vector3d> acc2_m_s2,
                        double rate_hz, const AxisFit& start, const OlssonParams& params) {
    return detail::olsson_module("calibration")
        .fit_olsson_axes(gyr1_rad_s, gyr2_rad_s, acc1_m_s2, acc2_m_s2, rate_hz, start, params);
}

}  // namespace kneeimu
