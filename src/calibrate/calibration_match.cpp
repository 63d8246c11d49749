// Whether a trial's sensors are the calibration's (device ids, roles).
#include <fmt/format.h>

#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu {

std::vector<std::string> calibration_mismatch(const Calibration& c, const SensorSource& thigh,
                                              const SensorSource& shank) {
    std::vector<std::string> p;
    const auto& ct = c.thigh_sensor.device_id;
    const auto& cs = c.shank_sensor.device_id;
    if (!ct.empty() && !cs.empty() && ct == shank.device_id && cs == thigh.device_id) {
        p.push_back(fmt::format("thigh and shank are exchanged: the calibration's thigh is device {} and its shank "
                                "device {}, this trial gives {} as thigh and {} as shank; exchange --thigh and "
                                "--shank",
                                ct, cs, thigh.device_id, shank.device_id));
        return p;
    }
    auto one = [&](const char* role, const std::string& cal_id, const SensorSource& trial) {
        if (cal_id.empty() || trial.device_id.empty() || cal_id == trial.device_id) return;
        p.push_back(fmt::format("the {} sensor is device {} ({}), the calibration's {} was device {}", role,
                                trial.device_id, trial.file, role, cal_id));
    };
    one("thigh", ct, thigh);
    one("shank", cs, shank);
    return p;
}

bool roles_confirmed_by_device_ids(const Calibration& c, const SensorSource& thigh, const SensorSource& shank) {
    const auto& ct = c.thigh_sensor.device_id;
    const auto& cs = c.shank_sensor.device_id;
    return !ct.empty() && !cs.empty() && ct == thigh.device_id && cs == shank.device_id;
}

void check_calibration_matches(const Calibration& c, const SensorSource& thigh, const SensorSource& shank,
                               const std::string& calibration_path, bool force) {
    const auto p = calibration_mismatch(c, thigh, shank);
    if (p.empty() || force) return;
    std::string all;
    for (const auto& x : p) all += (all.empty() ? "" : "; ") + x;
    throw Error(calibration_path, "calibration does not belong to this recording: " + all +
                                      " (calibrate with this trial's sensors, or --force to use it anyway)");
}

}  // namespace kneeimu
