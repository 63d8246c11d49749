// Test helper: simulated recordings run through align -> calibrate (-> angle) in memory.
#pragma once

#include <cmath>
#include <numbers>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/sim_cases.hpp"

namespace kneeimu::test {

constexpr double kDeg = kneeimu::kDegPerRad;

inline AlignedSegment aligned(const SimResult& sim) {
    auto segs = align(sim.thigh, sim.shank);
    EXPECT_EQ(segs.size(), 1u);
    return segs.front();
}

/// Angle between two axes, sign included [deg].
inline double axis_error_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDeg;
}

/// Part of a position perpendicular to the axis: the only observable part.
inline Eigen::Vector3d perpendicular(const Eigen::Vector3d& o, const Eigen::Vector3d& j) {
    return o - o.dot(j) * j;
}

}  // namespace kneeimu::test
