// Offline zero-phase fusion: the causal complementary filter forwards, the same filter backwards
// in time, averaged; in blocks so that memory does not grow with the recording.
#include <algorithm>
#include <cmath>

#include "kneeimu/angle.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu {

ZeroPhaseKneeAngleEstimator::ZeroPhaseKneeAngleEstimator(const Calibration& calibration, double rate_hz,
                                                         const KneeAngleParams& params)
    : forward_(calibration, rate_hz, params) {
    if (!(params.zero_phase_block_s > 0) || !(params.zero_phase_overlap_tau >= 0)) {
        throw Error("", "zero-phase fusion needs a positive block length and a non-negative overlap");
    }
    const double dt_s = 1.0 / rate_hz;
    gain_ = dt_s / (params.fusion_time_constant_s + dt_s);
    block_ = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(params.zero_phase_block_s * rate_hz)));
    overlap_ = static_cast<std::size_t>(std::ceil(params.zero_phase_overlap_tau * params.fusion_time_constant_s * rate_hz));
}

void ZeroPhaseKneeAngleEstimator::update(const Eigen::Vector3d& acc1, const Eigen::Vector3d& gyr1,
                                         const Eigen::Vector3d& acc2, const Eigen::Vector3d& gyr2,
                                         std::uint8_t flags_in, std::vector<KneeAngleSample>& out) {
    // The forward filter's increment, from its own state: trapezoid of the flexion rate minus the
    // bias it holds after this sample (as KneeAngleEstimator::update applies it).
    const KneeAngleState before = forward_.state();
    Held h;
    h.forward = forward_.update(acc1, gyr1, acc2, gyr2, flags_in);
    const KneeAngleState& after = forward_.state();
    if (before.samples > 0) {
        const double dt_s = 1.0 / forward_.rate_hz();
        h.step_rad = 0.5 * (after.last_rate_rad_s.z() + before.last_rate_rad_s.z()) * dt_s - after.flex_bias_rad_s * dt_s;
    }
    held_.push_back(h);
    if (held_.size() >= block_ + overlap_) backward_pass(block_, out);
}

void ZeroPhaseKneeAngleEstimator::finish(std::vector<KneeAngleSample>& out) { backward_pass(held_.size(), out); }

void ZeroPhaseKneeAngleEstimator::backward_pass(std::size_t emit, std::vector<KneeAngleSample>& out) {
    if (held_.empty()) return;
    // Started from the forward estimate at the newest sample held; by the time it reaches the
    // samples handed out, its start value has decayed (overlap).
    const std::size_t n = held_.size();
    std::vector<double> combined(emit);
    double x = held_[n - 1].forward.fused_rad;
    for (std::size_t k = n; k-- > 0;) {
        if (k + 1 < n) x -= held_[k + 1].step_rad;
        const double acc = held_[k].forward.target_rad;
        if (std::isfinite(acc)) x += gain_ * wrap_pi(acc - x);
        if (k < emit) {
            const double f = held_[k].forward.fused_rad;
            combined[k] = f + 0.5 * wrap_pi(x - f);
        }
    }
    for (std::size_t k = 0; k < emit; ++k) {
        KneeAngleSample s = held_.front().forward;
        s.fused_rad = combined[k];
        out.push_back(s);
        held_.pop_front();
    }
}

std::vector<KneeAngleSample> estimate_angles_zero_phase(const AlignedSegment& seg, const Calibration& calibration,
                                                        const KneeAngleParams& params) {
    ZeroPhaseKneeAngleEstimator est(calibration, seg.rate_hz, params);
    std::vector<KneeAngleSample> out;
    out.reserve(seg.size());
    for (std::size_t k = 0; k < seg.size(); ++k) {
        est.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k], seg.shank_gyr_rad_s[k],
                   seg.flags[k], out);
    }
    est.finish(out);
    return out;
}

}  // namespace kneeimu
