// Calibrate stage: the joint-centre acceleration of each sensor, |a - Gamma o| (Seel et al.: both
// sensors feel the same one when o is right), sample by sample from the last five samples (a
// centred five-point derivative of the rates), for the checks that judge a trial against its
// calibration's positions (RoleCheck, TimingCheck).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "kneeimu/align.hpp"

namespace kneeimu {

/// |a - Gamma(g, dg) o|: the sensor's acceleration less the rotation's share at o, which is the
/// joint centre's acceleration when o is right [m/s^2].
inline double joint_centre_acc(const Eigen::Vector3d& a, const Eigen::Vector3d& g, const Eigen::Vector3d& dg,
                               const Eigen::Vector3d& o) {
    return (a - (g.cross(g.cross(o)) + dg.cross(o))).norm();
}

/// The last five samples of both sensors; the centre one with its rates' derivatives.
class FivePointWindow {
public:
    struct Sample {
        Eigen::Vector3d g1, g2, a1, a2;
        bool repaired;
    };
    explicit FivePointWindow(double rate_hz) : k_(rate_hz / 12.0) {}
    /// Adds a sample (restart: a new segment starts here); true when five are held.
    bool push(const Eigen::Vector3d& g1, const Eigen::Vector3d& g2, const Eigen::Vector3d& a1,
              const Eigen::Vector3d& a2, std::uint8_t flags, bool restart) {
        if (restart) filled_ = 0;
        std::rotate(w_.begin(), w_.begin() + 1, w_.end());
        w_.back() = {g1, g2, a1, a2, (flags & kFlagsRepaired) != 0};
        filled_ = std::min<std::size_t>(filled_ + 1, w_.size());
        return filled_ == w_.size();
    }
    const Sample& centre() const { return w_[2]; }
    /// Interpolated samples in the window: no evidence.
    bool any_repaired() const {
        return std::any_of(w_.begin(), w_.end(), [](const Sample& s) { return s.repaired; });
    }
    Eigen::Vector3d dg1() const { return k_ * (w_[0].g1 - 8.0 * w_[1].g1 + 8.0 * w_[3].g1 - w_[4].g1); }
    Eigen::Vector3d dg2() const { return k_ * (w_[0].g2 - 8.0 * w_[1].g2 + 8.0 * w_[3].g2 - w_[4].g2); }

private:
    double k_;
    std::array<Sample, 5> w_{};
    std::size_t filled_ = 0;
};

}  // namespace kneeimu
