// Test helper: simulated recordings run through align -> calibrate (-> angle) in memory.
#pragma once

#include <cmath>
#include <numbers>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/sim_cases.hpp"

namespace kneeimu::test {

inline AlignedSegment aligned(const SimResult& sim) {
    auto segs = align(sim.thigh, sim.shank);
    EXPECT_EQ(segs.size(), 1u);
    return segs.front();
}

/// Angle between two axes, sign included [deg].
inline double axis_error_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDegPerRad;
}

/// Largest sign-free angle between a calibration's axes and the simulator's true ones [deg].
inline double sign_free_axis_error_deg(const Calibration& c, const SimResult& s) {
    auto one = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        const double e = axis_error_deg(a, b);
        return std::min(e, 180.0 - e);
    };
    return std::max(one(c.j_thigh, s.truth.j_thigh), one(c.j_shank, s.truth.j_shank));
}

/// Root mean square of errors about their mean (offset-removed RMSE) [their unit].
inline double offset_removed_rms(const std::vector<double>& e) {
    double mean = 0, se = 0;
    for (double x : e) mean += x / static_cast<double>(e.size());
    for (double x : e) se += (x - mean) * (x - mean);
    return std::sqrt(se / static_cast<double>(e.size()));
}

/// Part of a position perpendicular to the axis: the only observable part.
inline Eigen::Vector3d perpendicular(const Eigen::Vector3d& o, const Eigen::Vector3d& j) {
    return o - o.dot(j) * j;
}

}  // namespace kneeimu::test
