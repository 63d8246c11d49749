// The simulator's motions: calibration (arbitrary leg motion), level walking, stairs, sit-to-stand
// and a static hold, each a smooth analytic function of time (see simulate.cpp for the model).
#include <algorithm>
#include <cmath>
#include <utility>

#include "simulate/sim_internal.hpp"

namespace kneeimu::sim_detail {
namespace {


double step_integral(double u) {
    if (u <= 0.0) return 0.0;
    if (u >= 1.0) return 0.5 + (u - 1.0);
    const double u5 = u * u * u * u * u;
    return u5 * (7.0 + u * (-14.0 + u * (10.0 - 2.5 * u)));
}

struct Sinusoid {
    double amp, freq_hz, phase;
    double operator()(double t) const { return amp * std::sin(2.0 * kPi * freq_hz * t + phase); }
};

/// A sum of n sinusoids with amplitudes summing to `total` (so |sum| <= total), frequencies in
/// [f_lo, f_hi] Hz (random reals: incommensurate) and random phases.
std::vector<Sinusoid> random_sum(Rng& rng, int n, double total, double f_lo, double f_hi) {
    std::vector<double> w(n);
    double sum = 0.0;
    for (auto& x : w) sum += (x = rng.uniform(0.5, 1.0));
    std::vector<Sinusoid> out;
    for (int i = 0; i < n; ++i)
        out.push_back({total * w[i] / sum, rng.uniform(f_lo, f_hi), rng.uniform(0.0, 2.0 * kPi)});
    return out;
}

double eval(const std::vector<Sinusoid>& s, double t) {
    double v = 0.0;
    for (const auto& x : s) v += x(t);
    return v;
}

/// A periodic function of the phase (period 1) as a Fourier series.
struct Fourier {
    double a0 = 0.0;
    std::vector<double> a, b;  // cos, sin of harmonic n+1
    double operator()(double phase) const {
        double v = a0;
        const double w = 2.0 * kPi * phase;
        for (std::size_t n = 0; n < a.size(); ++n) {
            const double x = w * static_cast<double>(n + 1);
            v += a[n] * std::cos(x) + b[n] * std::sin(x);
        }
        return v;
    }
};

/// A smooth periodic curve through the knots (phase in [0,1), value): the periodic cubic spline
/// through them, truncated to `harmonics` Fourier harmonics (C-infinity, close to the spline).
Fourier periodic_curve(const std::vector<std::pair<double, double>>& knots, int harmonics) {
    const int n = static_cast<int>(knots.size());
    auto x = [&](int i) {  // knot phase, extended periodically
        const int q = (i % n + n) % n;
        return knots[q].first + static_cast<double>((i - q) / n);
    };
    auto y = [&](int i) { return knots[(i % n + n) % n].second; };
    // Second derivatives m_i of the periodic cubic spline.
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd rhs(n);
    for (int i = 0; i < n; ++i) {
        const double h0 = x(i) - x(i - 1), h1 = x(i + 1) - x(i);
        A(i, (i - 1 + n) % n) += h0;
        A(i, i) += 2.0 * (h0 + h1);
        A(i, (i + 1) % n) += h1;
        rhs[i] = 6.0 * ((y(i + 1) - y(i)) / h1 - (y(i) - y(i - 1)) / h0);
    }
    const Eigen::VectorXd m = A.partialPivLu().solve(rhs);
    auto spline = [&](double p) {
        p -= std::floor(p);
        int i = n - 1;
        for (int k = 0; k < n; ++k)
            if (p < x(k)) { i = k - 1; break; }
        // p in [x(i), x(i+1)) with i possibly -1 (before the first knot)
        const double x0 = x(i), x1 = x(i + 1), h = x1 - x0;
        const double m0 = m[(i % n + n) % n], m1 = m[((i + 1) % n + n) % n];
        const double A0 = (x1 - p) / h, B0 = (p - x0) / h;
        return A0 * y(i) + B0 * y(i + 1) +
               ((A0 * A0 * A0 - A0) * m0 + (B0 * B0 * B0 - B0) * m1) * h * h / 6.0;
    };
    constexpr int kSamples = 1024;
    Fourier f;
    f.a.assign(harmonics, 0.0);
    f.b.assign(harmonics, 0.0);
    for (int s = 0; s < kSamples; ++s) {
        const double p = static_cast<double>(s) / kSamples;
        const double v = spline(p);
        f.a0 += v / kSamples;
        for (int h = 0; h < harmonics; ++h) {
            const double w = 2.0 * kPi * (h + 1) * p;
            f.a[h] += 2.0 * v * std::cos(w) / kSamples;
            f.b[h] += 2.0 * v * std::sin(w) / kSamples;
        }
    }
    return f;
}


/// Thigh orientation from hip flexion (knee forward), abduction and internal rotation (yaw) [rad].
Matrix3d thigh_rotation(double flexion, double abduction, double rotation) {
    return (AngleAxisd(rotation, Vector3d::UnitZ()) * AngleAxisd(abduction, Vector3d::UnitX()) *
            AngleAxisd(-flexion, Vector3d::UnitY()))
        .toRotationMatrix();
}

/// Hip position for a foot planted with the ankle at `ankle`.
Vector3d hip_over_ankle(const Vector3d& ankle, const Matrix3d& thigh, double theta) {
    const Matrix3d shank = thigh * rot_y(theta);
    return ankle + kShankLength * shank.col(2) + kThighLength * thigh.col(2);
}


class CalibrationMotion final : public Motion {
public:
    CalibrationMotion(Rng& rng, double thigh_scale, double knee_scale)
        : thigh_scale_(thigh_scale), knee_scale_(knee_scale) {
        flex_ = random_sum(rng, 3, 35.0 * kRadPerDeg, 0.3, 1.2);
        abd_ = random_sum(rng, 2, 15.0 * kRadPerDeg, 0.3, 1.5);
        rot_ = random_sum(rng, 2, 20.0 * kRadPerDeg, 0.3, 1.5);
        knee_ = random_sum(rng, 3, 1.0, 0.3, 1.5);
        for (auto& s : knee_) s.phase = 0.5 * kPi;  // cosines: knee starts straight, at theta = 0
        for (int i = 0; i < 3; ++i) hip_[i] = random_sum(rng, 2, i == 2 ? 0.02 : 0.04, 0.3, 1.0);
    }
    Pose at(double t) const override {
        const Vector3d hip0(0.0, 0.0, kStandingHipHeight);
        if (t <= kStill_s) return {hip0, Matrix3d::Identity(), 0.0};
        const double tau = t - kStill_s, env = step(tau / 1.0), te = env * thigh_scale_;
        const double theta = knee_scale_ * env * 40.0 * kRadPerDeg * (1.0 - eval(knee_, tau));
        const Matrix3d R = thigh_rotation(te * eval(flex_, tau), te * eval(abd_, tau), te * eval(rot_, tau));
        const Vector3d hip = hip0 + te * Vector3d(eval(hip_[0], tau), eval(hip_[1], tau), eval(hip_[2], tau));
        return {hip, R, theta};
    }

private:
    double thigh_scale_, knee_scale_;
    std::vector<Sinusoid> flex_, abd_, rot_, knee_;
    std::array<std::vector<Sinusoid>, 3> hip_;
};

/// Normal gait knee flexion [deg] over the cycle (initial contact at phase 0).
Fourier level_knee_curve() {
    return periodic_curve({{0.00, 4.0}, {0.07, 12.0}, {0.15, 18.0}, {0.27, 11.0}, {0.40, 4.5},
                           {0.50, 10.0}, {0.60, 38.0}, {0.66, 55.0}, {0.72, 62.5}, {0.80, 53.0},
                           {0.90, 22.0}, {0.96, 6.0}},
                          10);
}

/// Normal gait thigh (hip) flexion [deg]: 7.5 + 17.5 cos(w) + 2 sin(2w), w = 2 pi phase.
Fourier level_hip_curve() {
    Fourier f;
    f.a0 = 7.5;
    f.a = {17.5, 0.0};
    f.b = {0.0, 2.0};
    return f;
}

/// Heel strikes of a gait that starts with a 2-stride ramp at kStill_s: every stride from the third on.
std::vector<double> heel_strikes_after_ramp(double stride_s, double duration_s) {
    std::vector<double> out;
    for (int k = 2;; ++k) {
        const double t = kStill_s + k * stride_s;
        if (t > duration_s + 1e-9) break;
        out.push_back(t);
    }
    return out;
}

class WalkingMotion final : public Motion {
public:
    WalkingMotion(Rng& rng, double stride_s, double start_flexion_rad, double knee_scale = 1.0)
        : stride_(stride_s), start_(start_flexion_rad), knee_scale_(knee_scale) {
        // Normal gait knee flexion [deg] over the cycle (initial contact at 0).
        knee_ = level_knee_curve();
        // Slight stride-to-stride independent decoration: pelvis yaw/roll amplitudes and phases.
        yaw_amp_ = rng.uniform(3.0, 5.0) * kRadPerDeg;
        roll_amp_ = rng.uniform(2.0, 4.0) * kRadPerDeg;
        yaw_phase_ = rng.uniform(-0.3, 0.3);
        roll_phase_ = rng.uniform(-0.3, 0.3);
    }
    /// Stride-to-stride variability (SimRealism): the gait phase advances at a rate 1/stride_s
    /// times (1 + a sum of three slow sinusoids of relative std stride_cv), and the knee curve's
    /// amplitude is scaled likewise (knee_cv). Periods of 2-7 strides, so neighbouring strides
    /// differ; smooth, so the motion stays C-infinity.
    void add_variability(Rng& rng, double stride_cv, double knee_cv) {
        const double a = std::sqrt(2.0 / 3.0);  // three sinusoids of amplitude a*cv have std cv
        for (int i = 0; i < 3; ++i) {
            const double f = rng.uniform(0.15, 0.45) / stride_;
            // phase(tau) = tau/T + A sin(2 pi f tau + p): relative rate amplitude A 2 pi f T = a cv
            rate_.push_back({a * stride_cv / (2.0 * kPi * f * stride_), f, rng.uniform(0.0, 2.0 * kPi)});
            amp_.push_back({a * knee_cv, rng.uniform(0.15, 0.45) / stride_, rng.uniform(0.0, 2.0 * kPi)});
        }
    }
    Pose at(double t) const override {
        const double ramp_s = 2.0 * stride_;
        const double u = (t - kStill_s) / ramp_s, s = step(u);
        const double ph = phase(t);
        const double w = 2.0 * kPi * ph;
        const double knee_gait = knee_scale_ * knee_(ph) * kRadPerDeg * (1.0 + eval(amp_, t - kStill_s));
        const double flex_gait = (7.5 + 17.5 * std::cos(w) + 2.0 * std::sin(2.0 * w)) * kRadPerDeg;  // = level_hip_curve()
        const double abd_gait = roll_amp_ * std::sin(w + roll_phase_);
        const double rot_gait = yaw_amp_ * std::cos(w + yaw_phase_);
        const double z_still = kAnkleHeight + (kShankLength + kThighLength) * std::cos(0.5 * start_);
        const double z_gait = 0.94 - 0.025 * std::cos(2.0 * w - 4.0 * kPi * 0.05);
        const double y_gait = 0.02 * std::sin(w);
        const double theta = (1.0 - s) * start_ + s * knee_gait;
        const double flex = (1.0 - s) * 0.5 * start_ + s * flex_gait;
        const Vector3d hip(1.2 * ramp_s * step_integral(u), s * y_gait, (1.0 - s) * z_still + s * z_gait);
        return {hip, thigh_rotation(flex, s * abd_gait, s * rot_gait), theta};
    }
    std::vector<double> heel_strikes(double duration_s) const {
        if (rate_.empty()) return heel_strikes_after_ramp(stride_, duration_s);
        // phase() is strictly increasing (its rate varies by a few %): bisect phase(t) = k.
        std::vector<double> out;
        for (int k = 2;; ++k) {
            double lo = kStill_s + (k - 1) * stride_, hi = kStill_s + (k + 1) * stride_;
            while (phase(lo) > k) lo -= stride_;
            while (phase(hi) < k) hi += stride_;
            for (int it = 0; it < 60; ++it) {
                const double mid = 0.5 * (lo + hi);
                (phase(mid) < k ? lo : hi) = mid;
            }
            const double t = 0.5 * (lo + hi);
            if (t > duration_s + 1e-9) break;
            out.push_back(t);
        }
        return out;
    }

private:
    double phase(double t) const {
        const double tau = t - kStill_s;
        double ph = tau / stride_;
        for (const auto& r : rate_) ph += r(tau) - r.amp * std::sin(r.phase);  // phase(kStill_s) = 0
        return ph;
    }
    double stride_, start_, knee_scale_;
    Fourier knee_;
    double yaw_amp_, roll_amp_, yaw_phase_, roll_phase_;
    std::vector<Sinusoid> rate_, amp_;  // variability: phase and knee amplitude (empty: none)
};

/// The stair course (simulate.hpp, SimMotion::Stairs). Curves per stride type, initial contact at
/// phase 0, after the stair-gait kinematics of Riener, Rabuffetti & Frigo 2002 ("Stair ascent and
/// descent at different inclinations", Gait & Posture 15(1)) and Protopapadaki et al. 2007
/// ("Hip, knee, ankle kinematics and kinetics during stair ascent and descent in healthy young
/// individuals", Clin Biomech 22(2)):
/// - ascent: knee ~56 deg at contact (the foot lands on the higher step), extending under load
///   to ~10 deg in mid/late stance, toe-off ~60-65 %, swing peak ~93 deg; hip ~60 deg at contact,
///   ~5 deg in late stance.
/// - descent: knee ~10 deg at contact, flexing under load through stance (the body lowers onto
///   the step below) to ~80 deg near toe-off, swing peak ~97 deg; hip ~25 deg at contact.
/// The hip knots are chosen with the knee's so that the shank (hip minus knee flexion) swings
/// forward in late swing and is back at contact, as on level ground, so the shank-rate events
/// keep their meaning.
class StairsMotion final : public Motion {
public:
    static constexpr double kBlend = 0.3;          // share of a stride blending curves / velocity [-]
    static constexpr double kLevelSpeed = 1.2;     // level walking, as WalkingMotion [m/s]
    static constexpr double kStairForward = 0.56;  // hip forward per stair stride (2 treads of 0.28 m) [m]
    static constexpr double kStairRise = 2 * 0.17; // hip rise per stair stride (2 risers of 0.17 m) [m]

    static SimActivity activity_of(long k) {
        if (k < 4) return SimActivity::Level;
        if (k < 10) return SimActivity::StairAscent;
        if (k < 14) return SimActivity::Level;
        if (k < 20) return SimActivity::StairDescent;
        return SimActivity::Level;
    }

    StairsMotion(Rng& rng, double stride_s, double start_flexion_rad, double duration_s)
        : stride_(stride_s), start_(start_flexion_rad) {
        knee_[0] = level_knee_curve();
        hip_[0] = level_hip_curve();
        knee_[1] = periodic_curve({{0.00, 56.0}, {0.10, 51.0}, {0.25, 32.0}, {0.40, 14.0}, {0.50, 10.0},
                                   {0.58, 18.0}, {0.65, 42.0}, {0.72, 72.0}, {0.80, 92.0}, {0.88, 84.0},
                                   {0.95, 64.0}},
                                  10);
        // Hip = knee + shank angle, the shank angle peaking at contact (5 deg) and falling through
        // stance (-7 deg at 50 %), fastest near toe-off (~60 %), lowest (-40 deg) in mid-swing.
        hip_[1] = periodic_curve({{0.00, 61.0}, {0.10, 51.0}, {0.25, 27.0}, {0.40, 8.0}, {0.50, 3.0},
                                  {0.58, 0.0}, {0.65, 10.0}, {0.72, 32.0}, {0.80, 54.0}, {0.88, 66.0},
                                  {0.95, 65.0}},
                                 10);
        knee_[2] = periodic_curve({{0.00, 10.0}, {0.10, 17.0}, {0.25, 25.0}, {0.40, 38.0}, {0.50, 52.0},
                                   {0.60, 80.0}, {0.68, 96.0}, {0.76, 92.0}, {0.86, 55.0}, {0.94, 18.0}},
                                  10);
        hip_[2] = periodic_curve({{0.00, 25.0}, {0.12, 22.0}, {0.30, 18.0}, {0.45, 18.0}, {0.55, 22.0},
                                  {0.65, 30.0}, {0.75, 38.0}, {0.87, 36.0}, {0.95, 28.0}},
                                 10);
        // The same decoration as WalkingMotion (same draws).
        yaw_amp_ = rng.uniform(3.0, 5.0) * kRadPerDeg;
        roll_amp_ = rng.uniform(2.0, 4.0) * kRadPerDeg;
        yaw_phase_ = rng.uniform(-0.3, 0.3);
        roll_phase_ = rng.uniform(-0.3, 0.3);
        // Hip position at each stride start from stride 2 on (after the start ramp), integrating
        // the blended velocity analytically.
        const long strides = static_cast<long>(std::ceil(std::max(duration_s, 0.0) / stride_)) + 4;
        x0_.assign(static_cast<std::size_t>(strides) + 1, 0.0);
        z0_.assign(static_cast<std::size_t>(strides) + 1, 0.0);
        x0_[2] = kLevelSpeed * stride_;  // the ramp's distance: 1.2 m/s * 2 strides * step_integral(1) = 1/2
        for (long k = 0; k < strides; ++k) {
            const auto i = static_cast<std::size_t>(k);
            if (k >= 2) x0_[i + 1] = x0_[i] + advance(vx(activity_of(k - 1)), vx(activity_of(k)), stride_);
            z0_[i + 1] = z0_[i] + advance(vz(activity_of(k - 1)), vz(activity_of(k)), stride_);
        }
    }

    Pose at(double t) const override {
        const double ramp_s = 2.0 * stride_;
        const double u = (t - kStill_s) / ramp_s, s = step(u);
        const double ph = (t - kStill_s) / stride_;
        const double w = 2.0 * kPi * ph;
        const long k = std::clamp(static_cast<long>(std::floor(ph)), 0L, static_cast<long>(x0_.size()) - 2);
        const double tau = t - (kStill_s + static_cast<double>(k) * stride_);
        const SimActivity prev = activity_of(k - 1), cur = activity_of(k), next = activity_of(k + 1);
        // Curves: late swing blends into the next stride's (the foot reaches the step flexed).
        const double b = step((tau - (1.0 - kBlend) * stride_) / (kBlend * stride_));
        auto blend = [&](const std::array<Fourier, 3>& c) {
            return ((1.0 - b) * c[index(cur)](ph) + b * c[index(next)](ph)) * kRadPerDeg;
        };
        const double knee_gait = blend(knee_), flex_gait = blend(hip_);
        const double abd_gait = roll_amp_ * std::sin(w + roll_phase_);
        const double rot_gait = yaw_amp_ * std::cos(w + yaw_phase_);
        const double z_still = kAnkleHeight + (kShankLength + kThighLength) * std::cos(0.5 * start_);
        const double z_gait = 0.94 - 0.025 * std::cos(2.0 * w - 4.0 * kPi * 0.05) +
                              z0_[static_cast<std::size_t>(k)] + position(vz(prev), vz(cur), tau);
        const double y_gait = 0.02 * std::sin(w);
        const double theta = (1.0 - s) * start_ + s * knee_gait;
        const double flex = (1.0 - s) * 0.5 * start_ + s * flex_gait;
        const double x = k < 2 ? kLevelSpeed * ramp_s * step_integral(u)
                               : x0_[static_cast<std::size_t>(k)] + position(vx(prev), vx(cur), tau);
        const Vector3d hip(x, s * y_gait, (1.0 - s) * z_still + s * z_gait);
        return {hip, thigh_rotation(flex, s * abd_gait, s * rot_gait), theta};
    }

    std::vector<double> heel_strikes(double duration_s) const { return heel_strikes_after_ramp(stride_, duration_s); }

    std::vector<SimStride> strides(double duration_s) const {
        std::vector<SimStride> out;
        const auto hs = heel_strikes(duration_s);
        for (std::size_t i = 0; i + 1 < hs.size(); ++i) {
            const long k = static_cast<long>(i) + 2;
            out.push_back({hs[i], hs[i + 1], activity_of(k), activity_of(k + 1) != activity_of(k)});
        }
        return out;
    }

private:
    static std::size_t index(SimActivity a) { return static_cast<std::size_t>(a); }
    double vx(SimActivity a) const { return a == SimActivity::Level ? kLevelSpeed : kStairForward / stride_; }
    double vz(SimActivity a) const {
        return a == SimActivity::StairAscent ? kStairRise / stride_ : a == SimActivity::StairDescent ? -kStairRise / stride_ : 0.0;
    }
    // Distance tau into a stride whose velocity blends from v0 to v1 over its first kBlend [m].
    double position(double v0, double v1, double tau) const {
        const double tb = kBlend * stride_;
        return v0 * tau + (v1 - v0) * tb * step_integral(tau / tb);
    }
    double advance(double v0, double v1, double len) const { return position(v0, v1, len); }

    double stride_, start_;
    std::array<Fourier, 3> knee_, hip_;  // by SimActivity
    double yaw_amp_, roll_amp_, yaw_phase_, roll_phase_;
    std::vector<double> x0_, z0_;  // hip x and height offset at each stride start [m]
};

class SitToStandMotion final : public Motion {
public:
    static constexpr double kPhase_s = 1.5, kCycle_s = 4 * kPhase_s;
    Pose at(double t) const override {
        // q: 0 seated, 1 standing.
        double q = 0.0;
        if (t > kStill_s) {
            const double tau = std::fmod(t - kStill_s, kCycle_s);
            if (tau < kPhase_s) q = step(tau / kPhase_s);
            else if (tau < 2 * kPhase_s) q = 1.0;
            else if (tau < 3 * kPhase_s) q = 1.0 - step((tau - 2 * kPhase_s) / kPhase_s);
        }
        const double theta = (1.0 - q) * 90.0 * kRadPerDeg;
        const double shank_forward = 12.0 * kRadPerDeg * 4.0 * q * (1.0 - q);  // knee moves ahead of the ankle
        const Matrix3d R = thigh_rotation(theta - shank_forward, 0.0, 0.0);
        return {hip_over_ankle(Vector3d(0.0, 0.0, kAnkleHeight), R, theta), R, theta};
    }
    static std::vector<double> stand_ups(double duration_s) {
        std::vector<double> out;
        for (double t = kStill_s; t < duration_s; t += kCycle_s) out.push_back(t);
        return out;
    }
};

class StaticHoldMotion final : public Motion {
public:
    StaticHoldMotion(Rng& rng, double hold_rad) : hold_(hold_rad) {
        for (auto& s : sway_) s = random_sum(rng, 2, 0.5 * kRadPerDeg, 0.05, 0.3);
    }
    Pose at(double t) const override {
        const double q = step((t - kStill_s) / 2.0);
        const double theta = q * hold_;
        const double tau = t - kStill_s;
        const Matrix3d R = thigh_rotation(0.5 * theta + q * eval(sway_[0], tau), q * eval(sway_[1], tau),
                                          q * eval(sway_[2], tau));
        return {hip_over_ankle(Vector3d(0.0, 0.0, kAnkleHeight), R, theta), R, theta};
    }

private:
    double hold_;
    std::array<std::vector<Sinusoid>, 3> sway_;
};
}  // namespace

std::unique_ptr<Motion> make_motion(const SimConfig& config, std::size_t n, double dt, SimTruth& truth) {
    Rng motion_rng(config.noise_seed, kStreamMotion);
    std::unique_ptr<Motion> motion;
    switch (config.motion) {
    case SimMotion::Calibration:
        motion = std::make_unique<CalibrationMotion>(motion_rng, config.thigh_motion_scale, config.knee_motion_scale);
        break;
    case SimMotion::Walking: {
        auto w = std::make_unique<WalkingMotion>(motion_rng, config.stride_time_s, config.start_flexion_deg * kRadPerDeg,
                                                 config.knee_motion_scale);
        if (config.realism.stride_time_cv > 0.0 || config.realism.knee_amplitude_cv > 0.0) {
            Rng var(config.noise_seed, kStreamVariability);
            w->add_variability(var, config.realism.stride_time_cv, config.realism.knee_amplitude_cv);
        }
        truth.heel_strike_s = w->heel_strikes(static_cast<double>(n - 1) * dt);
        for (std::size_t i = 0; i + 1 < truth.heel_strike_s.size(); ++i)
            truth.strides.push_back({truth.heel_strike_s[i], truth.heel_strike_s[i + 1], SimActivity::Level, false});
        motion = std::move(w);
        break;
    }
    case SimMotion::Stairs: {
        const double last_s = static_cast<double>(n - 1) * dt;
        auto w = std::make_unique<StairsMotion>(motion_rng, config.stride_time_s, config.start_flexion_deg * kRadPerDeg, last_s + 1.0);
        truth.heel_strike_s = w->heel_strikes(last_s);
        truth.strides = w->strides(last_s);
        motion = std::move(w);
        break;
    }
    case SimMotion::SitToStand:
        motion = std::make_unique<SitToStandMotion>();
        truth.stand_up_s = SitToStandMotion::stand_ups(static_cast<double>(n - 1) * dt);
        break;
    case SimMotion::StaticHold:
        motion = std::make_unique<StaticHoldMotion>(motion_rng, config.hold_flexion_deg * kRadPerDeg);
        break;
    }
    return motion;
}

}  // namespace kneeimu::sim_detail
