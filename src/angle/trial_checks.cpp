// Angle stage: a trial's physics as its angles pass (trial_checks.hpp).
#include "kneeimu/trial_checks.hpp"

#include <cmath>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

TrialChecks::TrialChecks(const Calibration& calibration, double rate_hz, bool check_roles, bool check_timing)
    : rate_hz_(rate_hz) {
    if (check_roles) roles_.emplace(calibration, rate_hz);
    if (check_timing) {
        timing_.emplace(calibration, rate_hz);
        gyr_scale_.emplace(rate_hz);
    }
}

void TrialChecks::extremes(double fused_rad, double time_s) {
    if (fused_rad < lowest_rad_) lowest_rad_ = fused_rad, lowest_t_s_ = time_s;
    if (fused_rad > highest_rad_) highest_rad_ = fused_rad, highest_t_s_ = time_s;
    const double bin = std::floor((fused_rad * kDegPerRad - kMinPlausibleFlexion_deg) / kHistogramStep_deg);
    if (bin >= 0.0 && bin < static_cast<double>(kHistogramBins)) {
        ++histogram_[static_cast<std::size_t>(bin)];
        ++histogram_samples_;
    }
}

std::vector<std::string> TrialChecks::warnings() const {
    std::vector<std::string> out;
    if (histogram_samples_ == 0) return out;
    // The 2nd percentile, to a bin's upper edge: the flexion 2 % of the samples are below.
    const auto below = static_cast<std::uint64_t>(std::ceil(0.02 * static_cast<double>(histogram_samples_)));
    std::uint64_t seen = 0;
    std::size_t bin = 0;
    while (bin + 1 < kHistogramBins && (seen += histogram_[bin]) < below) ++bin;
    const double p02_deg = kMinPlausibleFlexion_deg + static_cast<double>(bin + 1) * kHistogramStep_deg;
    if (p02_deg < kTrialHyperextensionWarning_deg)
        out.push_back(fmt::format("{}: the knee reads beyond straight for more than 2 % of the trial (2nd percentile "
                                  "{:.1f} deg, lowest {:.1f} deg at {:.2f} s): a sensor turned on its segment since "
                                  "the calibration (re-strapped, slipped) shifts every angle so; if the knee does "
                                  "not hyperextend that far, calibrate again with the sensors as they are",
                                  thigh_file_.empty() ? std::string("angle") : thigh_file_, p02_deg,
                                  lowest_rad_ * kDegPerRad, lowest_t_s_));
    return out;
}

void TrialChecks::sources(const SensorSource& thigh, const SensorSource& shank) {
    acc_scale_.sources(thigh, shank, rate_hz_);
    if (thigh_file_.empty()) thigh_file_ = thigh.file;
}

void TrialChecks::add(const AlignedSegment& seg, bool continues, std::span<const KneeAngleSample> angles) {
    acc_scale_.add(seg);
    if (roles_) roles_->add(seg, continues);
    if (timing_) timing_->add(seg, continues);
    if (gyr_scale_) gyr_scale_->add(angles, !continues);
    for (std::size_t k = 0; k < angles.size(); ++k) extremes(angles[k].fused_rad, seg.time_s(k));
    if (thigh_file_.empty()) thigh_file_ = seg.thigh_sensor.file;
}

bool TrialChecks::add(double time_s, const Eigen::Vector3d& thigh_acc_m_s2, const Eigen::Vector3d& thigh_gyr_rad_s,
                      const Eigen::Vector3d& shank_acc_m_s2, const Eigen::Vector3d& shank_gyr_rad_s,
                      std::uint8_t flags, bool restart, const KneeAngleSample& angle) {
    acc_scale_.add(thigh_acc_m_s2, shank_acc_m_s2);
    if (roles_) roles_->add(thigh_gyr_rad_s, shank_gyr_rad_s, thigh_acc_m_s2, shank_acc_m_s2, flags, restart);
    if (timing_) timing_->add(thigh_gyr_rad_s, shank_gyr_rad_s, thigh_acc_m_s2, shank_acc_m_s2, flags, restart);
    if (gyr_scale_) gyr_scale_->add(angle, restart);
    extremes(angle.fused_rad, time_s);
    const double deg = angle.fused_rad * kDegPerRad;
    if (static_cast<double>(++since_judged_) >= kLiveCheckInterval_s * rate_hz_ || deg < kMinPlausibleFlexion_deg ||
        deg > kMaxPlausibleFlexion_deg) {
        since_judged_ = 0;
        return true;
    }
    return false;
}

bool TrialChecks::instants_explain_better() const {
    if (!timing_ || !roles_) return false;
    const auto t = timing_->judge();
    return t && t->best_m_s2 < roles_->medians()[1];
}

void TrialChecks::check() const {
    acc_scale_.check();  // the more specific causes first
    const std::string where = thigh_file_.empty() ? std::string("angle") : thigh_file_;
    if (gyr_scale_) gyr_scale_->check(where);
    const double low = lowest_rad_ * kDegPerRad, high = highest_rad_ * kDegPerRad;
    if (low >= kMinPlausibleFlexion_deg && high <= kMaxPlausibleFlexion_deg) {
        // Exchanged files fit a shifted pairing better too, and offset files can fit the roles
        // exchanged better: the explanation whose residual is lower speaks first.
        if (instants_explain_better()) timing_->check(where);
        if (roles_) roles_->check(where);
        if (timing_) timing_->check(where);
        return;
    }
    const bool over = high > kMaxPlausibleFlexion_deg;
    throw Error(where,
                fmt::format("the knee flexion reaches {:.0f} deg at {:.2f} s, where no knee goes ({:g} to {:g} deg): "
                            "the data does not fit the calibration (a gyroscope in deg/s read as rad/s, a time "
                            "column in ms read as s, thigh and shank exchanged, or other sensors than the "
                            "calibration's?), so no angle of this trial can be trusted",
                            over ? high : low, over ? highest_t_s_ : lowest_t_s_, kMinPlausibleFlexion_deg,
                            kMaxPlausibleFlexion_deg));
}

}  // namespace kneeimu
