// Align stage: the accelerometers' scale against gravity (acc_scale.hpp).
#include "kneeimu/acc_scale.hpp"

#include <cmath>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

void AccScaleCheck::add(const AlignedSegment& seg) {
    for (std::size_t k = 0; k < seg.size(); ++k) add(seg.thigh_acc_m_s2[k], seg.shank_acc_m_s2[k]);
    if (seg.size() > 0) sources(seg.thigh_sensor, seg.shank_sensor, seg.rate_hz);
}

void AccScaleCheck::sources(const SensorSource& thigh, const SensorSource& shank, double rate_hz) {
    // Once per source, not per chunk: two strings each.
    if (rate_hz_ == rate_hz && thigh_.file == thigh.file && shank_.file == shank.file) return;
    rate_hz_ = rate_hz;
    thigh_ = thigh;
    shank_ = shank;
}

void AccScaleCheck::check(const AccScaleLimits& limits) const {
    if (samples_ == 0 || !(rate_hz_ > 0.0) || static_cast<double>(samples_) < limits.min_seconds * rate_hz_) return;
    auto one = [&](const SensorSource& s, double sum, const char* role) {
        const double rms_g = std::sqrt(sum / static_cast<double>(samples_)) / kStandardGravity_m_s2;
        if (rms_g >= limits.min_rms_g && rms_g <= limits.max_rms_g) return;
        throw Error(s.file.empty() ? std::string(role) : s.file,
                    fmt::format("the {} accelerometer's magnitude has an RMS of {:.3g} m/s^2 over the trial, where "
                                "gravity alone gives {:.2f}: its values are not in m/s^2 ({}), so no angle from it "
                                "can be trusted",
                                role, rms_g * kStandardGravity_m_s2, kStandardGravity_m_s2,
                                rms_g < limits.min_rms_g ? "in g? a generic CSV takes --acc-unit g"
                                                         : "in mg, or m/s^2 declared as g?"));
    };
    one(thigh_, thigh_sum_, "thigh");
    one(shank_, shank_sum_, "shank");
}

}  // namespace kneeimu
