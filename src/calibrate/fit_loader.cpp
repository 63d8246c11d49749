// Calibration stage: the fit functions of calibration.hpp through the module libkneeimu_fit.so
// (fit_module.hpp), loaded on the first call; their code is in the module's sources.
#include "calibrate/fit_module.hpp"

namespace kneeimu {
namespace {

const detail::FitModule& fits(const std::string& where) {
    return *static_cast<const detail::FitModule*>(
        detail::module_entry(detail::kFitModuleFile, detail::kFitModuleEntry, where, "calibrating"));
}
const detail::FitModule& fits() { return fits("calibration"); }

}  // namespace

Calibration calibrate(const AlignedSegment& seg, const CalibrationOptions& options, std::vector<std::string> sources) {
    const auto& m = fits(sources.empty() ? std::string("calibration") : sources.front());
    return m.calibrate(seg, options, std::move(sources));
}

AxisFit fit_level_axes(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s,
                       const Eigen::Vector3d& up1, const Eigen::Vector3d& up2) {
    return fits().fit_level_axes(gyr1_rad_s, gyr2_rad_s, up1, up2);
}

double hinge_rms_rad_s(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s,
                       const Eigen::Vector3d& j1, const Eigen::Vector3d& j2) {
    return fits().hinge_rms_rad_s(gyr1_rad_s, gyr2_rad_s, j1, j2);
}

AxisFit fit_olsson_axes(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s,
                        std::span<const Eigen::Vector3d> acc1_m_s2, std::span<const Eigen::Vector3d> acc2_m_s2,
                        double rate_hz, const AxisFit& start, const OlssonParams& params) {
    return fits().fit_olsson_axes(gyr1_rad_s, gyr2_rad_s, acc1_m_s2, acc2_m_s2, rate_hz, start, params);
}

AxisFit fit_pca_axes(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s) {
    return fits().fit_pca_axes(gyr1_rad_s, gyr2_rad_s);
}

AxisFit fit_joint_axes(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s,
                       int start_directions) {
    return fits().fit_joint_axes(gyr1_rad_s, gyr2_rad_s, start_directions);
}

}  // namespace kneeimu
