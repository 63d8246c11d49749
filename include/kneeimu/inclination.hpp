// Each segment's inclination (the direction of "up" in its sensor frame), drift-free from the
// gyroscope and accelerometer alone, in the style of VQF (Laidig & Seel 2023): the gyroscope
// carries the direction from sample to sample; it is pulled towards the accelerometer's direction
// with a time constant long enough that the segment's own accelerations average out. No heading
// (no magnetometer): a hinge's angle needs none (KneeAngleParams::correction).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace kneeimu {

struct InclinationParams {
    /// Time constant with which the inclination follows the accelerometer's direction (VQF's
    /// tauAcc; its default) [s]. Per-sample gain dt/(tau+dt): the same at any rate.
    double acc_time_constant_s = 3.0;
    /// Accelerometer samples whose norm is further than this from gravity are not used for the
    /// correction (impacts, hard accelerations) [m/s^2].
    double max_acc_dev_m_s2 = 4.0;
};

struct InclinationState {
    Eigen::Vector3d up = Eigen::Vector3d::Zero();  ///< unit "up" in the sensor frame (0 before the first sample)
    std::uint64_t acc_samples = 0;                 ///< accelerometer samples that corrected it
};

class InclinationFilter {
public:
    InclinationFilter(double rate_hz, const InclinationParams& params = {});
    /// One sample: turns "up" by the gyroscope's rotation over dt, then pulls it towards the
    /// accelerometer's direction; returns the new "up" (unit, sensor frame).
    const Eigen::Vector3d& update(const Eigen::Vector3d& gyr_rad_s, const Eigen::Vector3d& acc_m_s2);
    const InclinationState& state() const { return state_; }
    void reset() { state_ = {}; }
    void set_state(const InclinationState& s) { state_ = s; }

private:
    InclinationParams params_;
    double dt_s_, gain_;
    InclinationState state_;
};

/// The batch path: a fresh filter over every sample; "up" per sample.
std::vector<Eigen::Vector3d> estimate_inclination(const std::vector<Eigen::Vector3d>& gyr_rad_s,
                                                  const std::vector<Eigen::Vector3d>& acc_m_s2, double rate_hz,
                                                  const InclinationParams& params = {});

}  // namespace kneeimu
