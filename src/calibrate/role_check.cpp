// Calibrate stage: thigh and shank roles against the calibration's joint centre (role_check.hpp).
#include "kneeimu/role_check.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "kneeimu/error.hpp"

namespace kneeimu {

using Eigen::Vector3d;

namespace {

// In `scratch`, reserved as large as `v` can grow, so a live stream allocates nothing per judgement.
double median(const std::vector<double>& v, std::vector<double>& scratch) {
    if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
    scratch.assign(v.begin(), v.end());
    const auto mid = scratch.begin() + static_cast<std::ptrdiff_t>(scratch.size() / 2);
    std::nth_element(scratch.begin(), mid, scratch.end());
    return *mid;
}

}  // namespace

RoleCheck::RoleCheck(const Calibration& c, double rate_hz, const RoleCheckLimits& limits)
    : o_thigh_m_(c.o_thigh_m),
      o_shank_m_(c.o_shank_m),
      limits_(limits),
      rate_hz_(rate_hz),
      max_samples_(static_cast<std::size_t>(std::max(0.0, limits.max_seconds * rate_hz))),
      window_(rate_hz) {
    // All memory up front: no allocation per sample (the stream's rule).
    given_.reserve(max_samples_);
    exchanged_.reserve(max_samples_);
    scratch_.reserve(max_samples_);
}

void RoleCheck::add(const AlignedSegment& seg, bool continues) {
    for (std::size_t k = 0; k < seg.size() && !full(); ++k)
        add(seg.thigh_gyr_rad_s[k], seg.shank_gyr_rad_s[k], seg.thigh_acc_m_s2[k], seg.shank_acc_m_s2[k],
            seg.flags[k], k == 0 && !continues);
}

void RoleCheck::add(const Vector3d& g1, const Vector3d& g2, const Vector3d& a1, const Vector3d& a2,
                    std::uint8_t flags, bool restart) {
    if (full()) return;
    if (window_.push(g1, g2, a1, a2, flags, restart)) judge();
}

// The centre of the window, with its five-point derivative; interpolated samples are no evidence.
void RoleCheck::judge() {
    if (window_.any_repaired()) return;
    const auto& c = window_.centre();
    if (std::max(c.g1.norm(), c.g2.norm()) <= limits_.min_rate_rad_s) return;
    const Vector3d dg1 = window_.dg1(), dg2 = window_.dg2();
    const double given = joint_centre_acc(c.a1, c.g1, dg1, o_thigh_m_) - joint_centre_acc(c.a2, c.g2, dg2, o_shank_m_);
    const double exchanged =
        joint_centre_acc(c.a2, c.g2, dg2, o_thigh_m_) - joint_centre_acc(c.a1, c.g1, dg1, o_shank_m_);
    if (!std::isfinite(given) || !std::isfinite(exchanged)) return;
    given_.push_back(std::abs(given));
    exchanged_.push_back(std::abs(exchanged));
}

std::array<double, 2> RoleCheck::medians() const {
    const double given = median(given_, scratch_);
    return {given, median(exchanged_, scratch_)};
}

void RoleCheck::check(const std::string& where) const {
    if (!(rate_hz_ > 0.0) || static_cast<double>(given_.size()) < limits_.min_seconds * rate_hz_) return;
    const auto [given, exchanged] = medians();
    if (!(given >= limits_.max_ratio * exchanged)) return;
    throw Error(where,
                fmt::format("thigh and shank appear exchanged: the calibration's joint centre fits this trial {:.1f}x "
                            "better with the two files the other way round (median residual {:.2f} against {:.2f} "
                            "m/s^2 over {:.0f} s of motion; no device ids confirm the roles): exchange --thigh "
                            "and --shank (--force keeps them as given)",
                            given / exchanged, given, exchanged, static_cast<double>(given_.size()) / rate_hz_));
}

}  // namespace kneeimu
