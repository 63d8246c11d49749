// Simulator: a two-segment hinge leg (left leg: thigh, shank) with two IMUs, and its ground truth.
//
// Model (see simulate.hpp): world z up, gravity (0,0,-9.81). Segment frames x forward, y left
// (lateral, the hinge axis), z up along the segment. Knee centre p_knee = p_hip + R_thigh*(0,0,-L_t),
// R_shank = R_thigh * Rot(y, theta). Each motion is a smooth analytic function of time giving
// (p_hip, R_thigh, theta); angular rates come from central differences of the rotations
// (log(R(t-h)^T R(t+h)) / 2h, h = 1e-5 s) and accelerations from a fourth-order central
// difference of the sensor positions (h = 1e-3 s), both far more accurate than any test needs.
// SimRealism (all off by default): with soft tissue or jitter each sensor's signals come from its
// own pose (segment pose times its wobble) at its own sample instant; the right leg is the left's
// mirror image (see SimTruth); sensor errors are applied last, per sensor, from their own streams.
#include "kneeimu/simulate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <tuple>
#include <utility>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "simulate/sim_internal.hpp"


namespace kneeimu {
namespace {

using namespace sim_detail;


// ---------------------------------------------------------------------------------------------
// Mounting.

struct Mounting {
    Matrix3d M1, M2;  // segment from sensor
    Vector3d r1, r2;  // knee centre to sensor, segment frame [m]
};

Mounting draw_mounting(SimMounting kind, std::uint64_t seed) {
    Rng rng(seed, 0);
    Mounting m;
    // Positions first, the same for every kind of mounting.
    m.r1 = Vector3d(rng.uniform(-0.02, 0.02), rng.uniform(0.05, 0.08), rng.uniform(0.15, 0.25));
    m.r2 = Vector3d(rng.uniform(-0.02, 0.02), rng.uniform(0.05, 0.08), -rng.uniform(0.10, 0.20));
    const AngleAxisd mis1(rng.uniform(1.0, 4.0) * kRadPerDeg, rng.unit3());
    const AngleAxisd mis2(rng.uniform(1.0, 4.0) * kRadPerDeg, rng.unit3());
    const Quaterniond rand1 = rng.rotation(), rand2 = rng.rotation();
    // Sensor x = segment z (up), sensor y = segment x (forward), sensor z = segment y (lateral).
    Matrix3d nominal;
    nominal.col(0) = Vector3d::UnitZ();
    nominal.col(1) = Vector3d::UnitX();
    nominal.col(2) = Vector3d::UnitY();
    switch (kind) {
    case SimMounting::Upright:
        m.M1 = nominal * mis1.toRotationMatrix();
        m.M2 = nominal * mis2.toRotationMatrix();
        break;
    case SimMounting::UpsideDown:
        m.M1 = nominal * mis1.toRotationMatrix();
        // The Upright shank sensor (same misalignment) turned 180 deg about its own z.
        m.M2 = nominal * mis2.toRotationMatrix() * AngleAxisd(kPi, Vector3d::UnitZ()).toRotationMatrix();
        break;
    case SimMounting::Random:
        m.M1 = rand1.toRotationMatrix();
        m.M2 = rand2.toRotationMatrix();
        break;
    }
    return m;
}

// ---------------------------------------------------------------------------------------------
// Soft tissue (SimRealism): the sensor's rotation vector and displacement relative to its rest
// mounting, v(t) * (axis, direction), v a sum of damped oscillations, one per heel strike.

class Wobble {
public:
    static constexpr double kOnset_s = 0.015;  // C3 onset (the impact is not a true step) [s]
    Wobble() = default;
    Wobble(Rng rng, const SimRealism& re, const std::vector<double>& heel_strikes_s)
        : events_(heel_strikes_s), decay_s_(re.tissue_decay_s) {
        freq_hz_ = rng.uniform(re.tissue_freq_lo_hz, re.tissue_freq_hi_hz);
        rot_rad_ = re.tissue_rotation_rad * rng.unit3();        // sensor frame (small rotation)
        disp_m_ = re.tissue_displacement_m * rng.unit3();       // segment frame
        for (std::size_t i = 0; i < events_.size(); ++i) scale_.push_back(rng.uniform(0.7, 1.3));
    }
    /// (rotation vector in the sensor frame [rad], displacement in the segment frame [m]).
    std::pair<Vector3d, Vector3d> at(double t) const {
        double v = 0.0;
        auto it = std::lower_bound(events_.begin(), events_.end(), t - 6.0 * decay_s_);
        for (; it != events_.end() && *it <= t; ++it)
            v += scale_[static_cast<std::size_t>(it - events_.begin())] * shape(t - *it);
        return {v * rot_rad_, v * disp_m_};
    }

private:
    // Damped oscillation, faded out smoothly between 4 and 6 decay times (no jump at the cut).
    double shape(double tau) const {
        return step(tau / kOnset_s) * std::exp(-tau / decay_s_) * std::sin(2.0 * kPi * freq_hz_ * tau) *
               (1.0 - step((tau - 4.0 * decay_s_) / (2.0 * decay_s_)));
    }
    std::vector<double> events_, scale_;
    double decay_s_ = 0.05, freq_hz_ = 15.0;
    Vector3d rot_rad_ = Vector3d::Zero(), disp_m_ = Vector3d::Zero();
};

// ---------------------------------------------------------------------------------------------

void check_config(const SimConfig& c) {
    auto bad = [](const std::string& what) { throw Error("simulate", what); };
    if (!(c.rate_hz > 0.0) || !std::isfinite(c.rate_hz)) bad(fmt::format("rate_hz must be > 0 (got {})", c.rate_hz));
    if (!(c.duration_s > 0.0) || !std::isfinite(c.duration_s))
        bad(fmt::format("duration_s must be > 0 (got {})", c.duration_s));
    if (!(c.packet_loss >= 0.0 && c.packet_loss < 1.0))
        bad(fmt::format("packet_loss must be in [0, 1) (got {})", c.packet_loss));
    for (double v : {c.gyr_noise_rad_s, c.gyr_bias_rad_s, c.gyr_bias_walk_rad_s2, c.acc_noise_m_s2})
        if (!(v >= 0.0) || !std::isfinite(v)) bad("noise levels must be finite and >= 0");
    if (!(c.stride_time_s > 0.2 && c.stride_time_s < 10.0))
        bad(fmt::format("stride_time_s must be in (0.2, 10) s (got {})", c.stride_time_s));
    if (!(std::abs(c.start_flexion_deg) <= 120.0)) bad("start_flexion_deg must be within +-120 deg");
    if (!(std::abs(c.hold_flexion_deg) <= 150.0)) bad("hold_flexion_deg must be within +-150 deg");
    if (c.duration_s * c.rate_hz > 1e8) bad("too many samples (duration_s * rate_hz > 1e8)");
    if (std::llround(c.duration_s * c.rate_hz) < 2) bad("fewer than 2 samples");
    const SimRealism& r = c.realism;
    for (double v : {r.gyr_noise_density_rad_s_sqrt_hz, r.acc_noise_density_m_s2_sqrt_hz, r.gyr_bias_instability_rad_s,
                     r.acc_bias_m_s2, r.acc_bias_instability_m_s2, r.gyr_scale_error, r.acc_scale_error,
                     r.axis_misalignment_rad, r.tissue_displacement_m, r.tissue_rotation_rad, r.sample_jitter_s,
                     r.stride_time_cv, r.knee_amplitude_cv})
        if (!(v >= 0.0) || !std::isfinite(v)) bad("realism: error levels must be finite and >= 0");
    if (!(r.bias_correlation_s > 0.0) || !std::isfinite(r.bias_correlation_s)) bad("realism: bias_correlation_s must be > 0");
    if (!(r.tissue_decay_s > 0.0 && r.tissue_decay_s < 1.0)) bad("realism: tissue_decay_s must be in (0, 1) s");
    if (!(r.tissue_freq_lo_hz > 0.0 && r.tissue_freq_lo_hz <= r.tissue_freq_hi_hz && r.tissue_freq_hi_hz < 100.0))
        bad("realism: need 0 < tissue_freq_lo_hz <= tissue_freq_hi_hz < 100 Hz");
    if (!(r.tissue_displacement_m < 0.05 && r.tissue_rotation_rad < 0.5))
        bad("realism: soft tissue beyond 5 cm or 0.5 rad is not a wobble");
    if (!(r.stride_time_cv < 0.2 && r.knee_amplitude_cv < 0.3))
        bad("realism: stride_time_cv must be < 0.2 and knee_amplitude_cv < 0.3");
    if (!(r.gyr_scale_error < 0.1 && r.acc_scale_error < 0.1 && r.axis_misalignment_rad < 0.1))
        bad("realism: scale and axis errors must be < 0.1");
}

// ---------------------------------------------------------------------------------------------
// The steps of simulate().

/// Each sensor's sample instants' offsets from the nominal grid (SimRealism::sample_jitter_s) [s].
std::vector<double> sample_jitter(const SimConfig& config, std::size_t n, double dt, std::uint64_t stream) {
    std::vector<double> d(n, 0.0);
    if (!(config.realism.sample_jitter_s > 0.0)) return d;
    Rng rng(config.noise_seed, stream);
    const double lim = 0.4 * dt;
    for (auto& x : d) x = std::clamp(config.realism.sample_jitter_s * rng.normal(), -lim, lim);
    return d;
}

/// Both sensors' error-free signals, in their own frames.
struct IdealSignals {
    std::vector<Vector3d> gyr1, gyr2, acc1, acc2;  // [rad/s], [m/s^2]
    explicit IdealSignals(std::size_t n) : gyr1(n), gyr2(n), acc1(n), acc2(n) {}
};

/// Samples the leg: each sensor's pose, rate and specific force at a time, from the motion, the
/// mounting and (in the general path) the soft tissue's wobble.
class LegSampler {
public:
    LegSampler(const Motion& motion, const Mounting& mnt, const Wobble& wob1, const Wobble& wob2)
        : motion_(motion), mnt_(mnt), wob1_(wob1), wob2_(wob2) {}

    /// Rigid sensors at the nominal instant t (no wobble, no jitter): sample k of truth and signals.
    void sample_rigid(double t, std::size_t k, SimTruth& truth, IdealSignals& s) const {
        const Pose p0 = motion_.at(t);
        const Pose pm = motion_.at(t - kRotStep_s), pp = motion_.at(t + kRotStep_s);
        const Vector3d w_thigh = body_rate(pm.thigh, pp.thigh, 2.0 * kRotStep_s);
        const Vector3d w_shank = body_rate(pm.thigh * rot_y(pm.theta), pp.thigh * rot_y(pp.theta), 2.0 * kRotStep_s);
        const double h = kPosStep_s, c = 1.0 / (12.0 * h * h);
        const auto [x0a, x0b] = positions(p0);
        const auto [x1a, x1b] = positions(motion_.at(t + h));
        const auto [xm1a, xm1b] = positions(motion_.at(t - h));
        const auto [x2a, x2b] = positions(motion_.at(t + 2 * h));
        const auto [xm2a, xm2b] = positions(motion_.at(t - 2 * h));
        const Vector3d a_thigh = c * (-x2a + 16.0 * x1a - 30.0 * x0a + 16.0 * xm1a - xm2a);
        const Vector3d a_shank = c * (-x2b + 16.0 * x1b - 30.0 * x0b + 16.0 * xm1b - xm2b);
        const Matrix3d S1 = p0.thigh * mnt_.M1, S2 = p0.thigh * rot_y(p0.theta) * mnt_.M2;
        truth.thigh_orientation[k] = Quaterniond(S1).normalized();
        truth.shank_orientation[k] = Quaterniond(S2).normalized();
        truth.thigh_position_m[k] = x0a;
        truth.shank_position_m[k] = x0b;
        s.gyr1[k] = mnt_.M1.transpose() * w_thigh;
        s.gyr2[k] = mnt_.M2.transpose() * w_shank;
        s.acc1[k] = S1.transpose() * (a_thigh + up_g());
        s.acc2[k] = S2.transpose() * (a_shank + up_g());
    }

    /// The general path (wobble, jitter): the truth at the nominal instant t, each sensor's signals
    /// at its own instant t1 / t2.
    void sample_general(double t, double t1, double t2, std::size_t k, SimTruth& truth, IdealSignals& s) const {
        const auto [S1, x1] = sensor_pose(1, t);
        const auto [S2, x2] = sensor_pose(2, t);
        truth.thigh_orientation[k] = Quaterniond(S1).normalized();
        truth.shank_orientation[k] = Quaterniond(S2).normalized();
        truth.thigh_position_m[k] = x1;
        truth.shank_position_m[k] = x2;
        std::tie(s.gyr1[k], s.acc1[k]) = sensor_signals(1, t1);
        std::tie(s.gyr2[k], s.acc2[k]) = sensor_signals(2, t2);
    }

private:
    static constexpr double kRotStep_s = 1e-5;  // rotation step [s]
    static constexpr double kPosStep_s = 1e-3;  // position step [s]
    static Vector3d up_g() { return Vector3d(0.0, 0.0, kGravity); }  // -g_world
    static Vector3d knee_offset() { return Vector3d(0.0, 0.0, -kThighLength); }
    Vector3d thigh_sensor() const { return knee_offset() + mnt_.r1; }

    std::pair<Vector3d, Vector3d> positions(const Pose& p) const {
        const Matrix3d shank = p.thigh * rot_y(p.theta);
        return {p.hip + p.thigh * thigh_sensor(), p.hip + p.thigh * knee_offset() + shank * mnt_.r2};
    }
    /// One sensor's pose at time t, its soft-tissue wobble included (world from sensor, position).
    std::pair<Matrix3d, Vector3d> sensor_pose(int which, double t) const {
        const Pose p = motion_.at(t);
        const Wobble& wb = which == 1 ? wob1_ : wob2_;
        const auto [rot, disp] = wb.at(t);
        const Matrix3d rel = AngleAxisd(rot.norm(), rot.norm() > 0.0 ? Vector3d(rot / rot.norm()) : Vector3d::UnitX())
                                 .toRotationMatrix();
        if (which == 1) return {p.thigh * mnt_.M1 * rel, p.hip + p.thigh * (thigh_sensor() + disp)};
        const Matrix3d shank = p.thigh * rot_y(p.theta);
        return {shank * mnt_.M2 * rel, p.hip + p.thigh * knee_offset() + shank * (mnt_.r2 + disp)};
    }
    /// One sensor's gyroscope and accelerometer at time t.
    std::pair<Vector3d, Vector3d> sensor_signals(int which, double t) const {
        const Matrix3d Sm = sensor_pose(which, t - kRotStep_s).first, Sp = sensor_pose(which, t + kRotStep_s).first;
        const auto [S0, x0] = sensor_pose(which, t);
        // A 10x smaller step than the rigid path's: the wobble's onset is only C3, and the
        // stencil's error there scales with the step squared (roundoff stays ~1e-6 m/s^2).
        constexpr double hw = 0.1 * kPosStep_s;
        const Vector3d x1 = sensor_pose(which, t + hw).second, xm1 = sensor_pose(which, t - hw).second;
        const Vector3d x2 = sensor_pose(which, t + 2 * hw).second, xm2 = sensor_pose(which, t - 2 * hw).second;
        const Vector3d a = (-x2 + 16.0 * x1 - 30.0 * x0 + 16.0 * xm1 - xm2) / (12.0 * hw * hw);
        return {body_rate(Sm, Sp, 2.0 * kRotStep_s), S0.transpose() * (a + up_g())};
    }

    const Motion& motion_;
    const Mounting& mnt_;
    const Wobble &wob1_, &wob2_;
};

/// The right leg: the mirror image in the world's xz plane (P) of the left leg, each sensor's
/// housing mirrored in its own xz plane (Q) so that it stays a right-handed sensor: S' = P S Q.
/// Then gyr' = -Q gyr (a mirror reverses rotations), acc' = Q acc (P leaves gravity).
void mirror_to_right(const Mounting& mnt, SimTruth& truth, IdealSignals& s) {
    const Matrix3d P = Vector3d(1.0, -1.0, 1.0).asDiagonal(), Q = P;
    truth.thigh_from_sensor = P * mnt.M1 * Q;
    truth.shank_from_sensor = P * mnt.M2 * Q;
    truth.j_thigh = -(Q * truth.j_thigh);
    truth.j_shank = -(Q * truth.j_shank);
    truth.o_thigh_m = Q * truth.o_thigh_m;
    truth.o_shank_m = Q * truth.o_shank_m;
    for (std::size_t k = 0; k < s.gyr1.size(); ++k) {
        s.gyr1[k] = -(Q * s.gyr1[k]);
        s.gyr2[k] = -(Q * s.gyr2[k]);
        s.acc1[k] = Q * s.acc1[k];
        s.acc2[k] = Q * s.acc2[k];
        truth.thigh_orientation[k] = Quaterniond(P * truth.thigh_orientation[k].toRotationMatrix() * Q).normalized();
        truth.shank_orientation[k] = Quaterniond(P * truth.shank_orientation[k].toRotationMatrix() * Q).normalized();
        truth.thigh_position_m[k] = P * truth.thigh_position_m[k];
        truth.shank_position_m[k] = P * truth.shank_position_m[k];
    }
}

/// One sensor's random streams of noise_seed and its name.
struct SensorStreams {
    std::uint64_t noise, loss, errors;
    const char* source;
    const char* device_id;
};

/// The sensor errors drawn for one sensor (copied into the truth).
struct SensorErrors {
    Matrix3d& gyr_sensitivity;
    Matrix3d& acc_sensitivity;
    Vector3d& gyr_bias_rad_s;
    Vector3d& acc_bias_m_s2;
};

/// One sensor's recording from its ideal signals: sensor errors, then packet loss, each from its own
/// stream of noise_seed, so the noise of a sample does not depend on which packets are lost, nor on
/// the other sensor's settings.
void record_sensor(const SimConfig& config, const std::vector<Vector3d>& gyr, const std::vector<Vector3d>& acc,
                   const SensorStreams& streams, ImuRecording& rec, SensorErrors truth) {
    const SimRealism& re = config.realism;
    const bool errors = re.gyr_noise_density_rad_s_sqrt_hz > 0.0 || re.acc_noise_density_m_s2_sqrt_hz > 0.0 ||
                        re.gyr_bias_instability_rad_s > 0.0 || re.acc_bias_m_s2 > 0.0 ||
                        re.acc_bias_instability_m_s2 > 0.0 || re.gyr_scale_error > 0.0 || re.acc_scale_error > 0.0 ||
                        re.axis_misalignment_rad > 0.0;
    const std::size_t n = gyr.size();
    const double dt = 1.0 / config.rate_hz;
    Rng noise(config.noise_seed, streams.noise), loss(config.noise_seed, streams.loss);
    Rng err(config.noise_seed, streams.errors);
    rec.source = streams.source;
    rec.device_id = streams.device_id;
    rec.rate_hz = config.rate_hz;
    rec.counter.reserve(n);
    rec.acc_m_s2.reserve(n);
    rec.gyr_rad_s.reserve(n);
    rec.line.reserve(n);
    Vector3d bias = noise.normal3(config.gyr_bias_rad_s);
    const double walk_sd = config.gyr_bias_walk_rad_s2 * std::sqrt(dt);
    // SimRealism: constant errors first, then the processes.
    auto sensitivity = [&](double scale_sd) {
        Matrix3d C = Matrix3d::Identity();
        for (int r = 0; r < 3; ++r)
            for (int q = 0; q < 3; ++q) C(r, q) += (r == q ? scale_sd : re.axis_misalignment_rad) * err.normal();
        return C;
    };
    Matrix3d& gyr_c = truth.gyr_sensitivity;
    Matrix3d& acc_c = truth.acc_sensitivity;
    Vector3d& acc_b0 = truth.acc_bias_m_s2;
    gyr_c = acc_c = Matrix3d::Identity();
    acc_b0 = Vector3d::Zero();
    Vector3d gm_g = Vector3d::Zero(), gm_a = Vector3d::Zero();
    const double white_g = re.gyr_noise_density_rad_s_sqrt_hz * std::sqrt(0.5 * config.rate_hz);
    const double white_a = re.acc_noise_density_m_s2_sqrt_hz * std::sqrt(0.5 * config.rate_hz);
    const double phi = std::exp(-dt / re.bias_correlation_s), drive = std::sqrt(1.0 - phi * phi);
    if (errors) {
        gyr_c = sensitivity(re.gyr_scale_error);
        acc_c = sensitivity(re.acc_scale_error);
        acc_b0 = err.normal3(re.acc_bias_m_s2);
        gm_g = err.normal3(re.gyr_bias_instability_rad_s);
        gm_a = err.normal3(re.acc_bias_instability_m_s2);
    }
    truth.gyr_bias_rad_s = bias;
    for (std::size_t k = 0; k < n; ++k) {
        Vector3d g = gyr[k] + bias + noise.normal3(config.gyr_noise_rad_s);
        Vector3d a = acc[k] + noise.normal3(config.acc_noise_m_s2);
        bias += noise.normal3(walk_sd);
        if (errors) {
            g = gyr_c * gyr[k] + (g - gyr[k]) + gm_g + err.normal3(white_g);
            a = acc_c * acc[k] + (a - acc[k]) + acc_b0 + gm_a + err.normal3(white_a);
            gm_g = phi * gm_g + err.normal3(drive * re.gyr_bias_instability_rad_s);
            gm_a = phi * gm_a + err.normal3(drive * re.acc_bias_instability_m_s2);
        }
        const bool lost = loss.uniform() < config.packet_loss;
        if (lost && k != 0 && k + 1 != n) continue;
        rec.counter.push_back(static_cast<std::int64_t>(config.first_counter) + static_cast<std::int64_t>(k));
        rec.gyr_rad_s.push_back(g);
        rec.acc_m_s2.push_back(a);
        rec.line.push_back(rec.counter.size());
    }
}

void resize_truth(SimTruth& truth, std::size_t n) {
    truth.time_s.resize(n);
    truth.knee_flexion_rad.resize(n);
    truth.thigh_orientation.resize(n);
    truth.shank_orientation.resize(n);
    truth.thigh_position_m.resize(n);
    truth.shank_position_m.resize(n);
    truth.thigh_sample_time_s.resize(n);
    truth.shank_sample_time_s.resize(n);
}

}  // namespace

const char* to_string(SimSide s) { return enum_name({"left", "right"}, s); }

// The MTw Awinda figures: gyroscope noise density 0.01 deg/s/sqrt(Hz), in-run bias stability
// 10 deg/h, accelerometer noise density 200 ug/sqrt(Hz), as quoted for the MTw from its user
// manual (Xsens, "MTw Awinda User Manual", doc. MW0502P rev. L, 2018; its specification table was
// not at hand when this was written, so checked against Xsens' sister units instead): the MTi-300
// data sheet gives 0.01 deg/s/sqrt(Hz) and 10 deg/h for the gyroscope (60 ug/sqrt(Hz)
// accelerometer; Movella 2023), the MTi-1 0.007 deg/s/sqrt(Hz), 10 deg/h and 120 ug/sqrt(Hz), so
// 200 ug/sqrt(Hz) is if anything pessimistic. Xsens' knowledge base ("RMS noise of
// accelerometers and gyroscopes") states that the noise density does not depend on the output
// rate and the RMS noise falls with it (the output integrates over the interval: std =
// density * sqrt(rate / 2), as here). Not in those sheets and chosen as typical of factory-calibrated
// MEMS units in use: turn-on gyroscope bias 0.5 deg/s (the brief's 0.2-1 deg/s), accelerometer
// turn-on bias 5 mg and in-run 0.1 mg, scale errors 0.2 %, axis non-orthogonality 0.1 deg. The
// soft tissue (2 mm, 2 deg, 12-18 Hz, ~0.15 s to die out) and gait variability (stride time CV
// ~3 %, as reported for healthy adults) are of the order reported for thigh and shank mounted
// sensors; jitter 0.5 ms is pessimistic for the Awinda protocol (its synchronisation is specified
// to 10 us) and stands for a looser wireless link.
SimRealism SimRealism::mtw() {
    constexpr double deg = kRadPerDeg, g = kGravity;
    SimRealism r;
    r.gyr_noise_density_rad_s_sqrt_hz = 0.01 * deg;
    r.acc_noise_density_m_s2_sqrt_hz = 200e-6 * g;
    r.gyr_bias_instability_rad_s = 10.0 * deg / 3600.0;
    r.acc_bias_m_s2 = 5e-3 * g;
    r.acc_bias_instability_m_s2 = 0.1e-3 * g;
    r.bias_correlation_s = 100.0;
    r.gyr_scale_error = r.acc_scale_error = 0.002;
    r.axis_misalignment_rad = 0.1 * deg;
    r.tissue_displacement_m = 0.002;
    r.tissue_rotation_rad = 2.0 * deg;
    r.tissue_freq_lo_hz = 12.0;
    r.tissue_freq_hi_hz = 18.0;
    r.tissue_decay_s = 0.05;
    r.sample_jitter_s = 0.5e-3;
    r.stride_time_cv = 0.03;
    r.knee_amplitude_cv = 0.05;
    return r;
}

SimConfig SimConfig::realistic() {
    SimConfig c;
    c.realism = SimRealism::mtw();
    c.gyr_noise_rad_s = 0.0;       // replaced by the rate-aware noise density
    c.acc_noise_m_s2 = 0.0;
    c.gyr_bias_walk_rad_s2 = 0.0;  // replaced by the in-run (Gauss-Markov) bias
    c.gyr_bias_rad_s = 0.5 * kPi / 180.0;
    return c;
}

// The names in files and on the command line, in each enum's order.
const char* to_string(SimActivity a) { return enum_name({"level", "stair_ascent", "stair_descent"}, a); }
const char* to_string(SimMounting m) { return enum_name({"upright", "upside_down", "random"}, m); }
const char* to_string(SimMotion m) {
    return enum_name({"calibration", "walking", "sit_to_stand", "static_hold", "stairs"}, m);
}

SimResult simulate(const SimConfig& config) {
    check_config(config);
    const std::size_t n = static_cast<std::size_t>(std::llround(config.duration_s * config.rate_hz));
    const double dt = 1.0 / config.rate_hz;
    SimResult sim;
    SimTruth& truth = sim.truth;
    truth.config = config;
    const std::unique_ptr<Motion> motion = make_motion(config, n, dt, truth);

    const Mounting mnt = draw_mounting(config.mounting, config.mounting_seed);
    const SimRealism& re = config.realism;
    // Soft tissue: one wobble per sensor, excited at every heel strike.
    const bool tissue = re.tissue_displacement_m > 0.0 || re.tissue_rotation_rad > 0.0;
    const Wobble wob1 = tissue ? Wobble(Rng(config.noise_seed, kStreamThighTissue), re, truth.heel_strike_s) : Wobble();
    const Wobble wob2 = tissue ? Wobble(Rng(config.noise_seed, kStreamShankTissue), re, truth.heel_strike_s) : Wobble();
    const std::vector<double> jit1 = sample_jitter(config, n, dt, kStreamThighJitter);
    const std::vector<double> jit2 = sample_jitter(config, n, dt, kStreamShankJitter);

    truth.thigh_from_sensor = mnt.M1;
    truth.shank_from_sensor = mnt.M2;
    truth.j_thigh = -(mnt.M1.transpose() * Vector3d::UnitY());
    truth.j_shank = -(mnt.M2.transpose() * Vector3d::UnitY());
    truth.o_thigh_m = mnt.M1.transpose() * mnt.r1;
    truth.o_shank_m = mnt.M2.transpose() * mnt.r2;
    resize_truth(truth, n);

    IdealSignals ideal(n);
    const LegSampler leg(*motion, mnt, wob1, wob2);
    const bool general = tissue || re.sample_jitter_s > 0.0;
    for (std::size_t k = 0; k < n; ++k) {
        const double t = static_cast<double>(k) * dt;
        truth.time_s[k] = t;
        truth.thigh_sample_time_s[k] = t + jit1[k];
        truth.shank_sample_time_s[k] = t + jit2[k];
        truth.knee_flexion_rad[k] = motion->at(t).theta;
        if (general) leg.sample_general(t, t + jit1[k], t + jit2[k], k, truth, ideal);
        else leg.sample_rigid(t, k, truth, ideal);
    }
    if (config.side == SimSide::Right) mirror_to_right(mnt, truth, ideal);

    record_sensor(config, ideal.gyr1, ideal.acc1,
                  {kStreamThighNoise, kStreamThighLoss, kStreamThighErrors, "simulated thigh", "00B4SIM1"}, sim.thigh,
                  {truth.thigh_gyr_sensitivity, truth.thigh_acc_sensitivity, truth.thigh_gyr_bias_rad_s,
                   truth.thigh_acc_bias_m_s2});
    record_sensor(config, ideal.gyr2, ideal.acc2,
                  {kStreamShankNoise, kStreamShankLoss, kStreamShankErrors, "simulated shank", "00B4SIM2"}, sim.shank,
                  {truth.shank_gyr_sensitivity, truth.shank_acc_sensitivity, truth.shank_gyr_bias_rad_s,
                   truth.shank_acc_bias_m_s2});
    return sim;
}

}  // namespace kneeimu
