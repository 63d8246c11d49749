#pragma once
// The simulator's internals shared by its files: the random streams, the smooth building blocks,
// the leg's poses and the motions behind one factory (src/simulate/motions.cpp).
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::sim_detail {

using Eigen::AngleAxisd;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

inline constexpr double kGravity = kNominalGravity_m_s2;  // [m/s^2]
inline constexpr double kThighLength = 0.45;    // hip to knee [m]
inline constexpr double kShankLength = 0.43;    // knee to ankle [m]
inline constexpr double kAnkleHeight = 0.08;    // ankle above the floor [m]
inline constexpr double kStandingHipHeight = kAnkleHeight + kShankLength + kThighLength;  // [m]
inline constexpr double kStill_s = 2.0;         // still period at the start of every motion [s]

// ---------------------------------------------------------------------------------------------
// Random numbers: std::mt19937_64's output sequence is fixed by the standard, the standard
// distributions are not, so uniform and normal deviates are made here (same on every platform).

inline std::uint64_t splitmix64(std::uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

class Rng {
public:
    Rng(std::uint64_t seed, std::uint64_t stream) : gen_(splitmix64(seed ^ splitmix64(stream))) {}
    /// Uniform in (0, 1), never 0 or 1.
    double uniform() { return (static_cast<double>(gen_() >> 11) + 0.5) * 0x1p-53; }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    /// Standard normal (Box-Muller).
    double normal() {
        const double u1 = uniform(), u2 = uniform();
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
    }
    Vector3d normal3(double sd) { const double a = normal(), b = normal(), c = normal(); return sd * Vector3d(a, b, c); }
    Vector3d unit3() {
        Vector3d v;
        do { const double a = normal(), b = normal(), c = normal(); v = Vector3d(a, b, c); } while (v.norm() < 1e-6);
        return v.normalized();
    }
    Quaterniond rotation() {  // uniform on SO(3)
        Eigen::Vector4d v;
        do {
            const double a = normal(), b = normal(), c = normal(), d = normal();
            v = Eigen::Vector4d(a, b, c, d);
        } while (v.norm() < 1e-6);
        v.normalize();
        return Quaterniond(v[0], v[1], v[2], v[3]);
    }

private:
    std::mt19937_64 gen_;
};

// Streams of noise_seed (the mounting uses mounting_seed on its own).
inline constexpr std::uint64_t kStreamMotion = 1, kStreamThighNoise = 2, kStreamShankNoise = 3,
                        kStreamThighLoss = 4, kStreamShankLoss = 5;
// SimRealism's items, each its own stream so that turning one on changes no other draw.
inline constexpr std::uint64_t kStreamVariability = 6, kStreamThighErrors = 7, kStreamShankErrors = 8,
                        kStreamThighJitter = 9, kStreamShankJitter = 10, kStreamThighTissue = 11,
                        kStreamShankTissue = 12;


/// Septic smoothstep: 0 for u <= 0, 1 for u >= 1, C3 in between.
inline double step(double u) {
    if (u <= 0.0) return 0.0;
    if (u >= 1.0) return 1.0;
    const double u2 = u * u;
    return u2 * u2 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)));
}


// ---------------------------------------------------------------------------------------------
// Poses.

struct Pose {
    Vector3d hip;     // world [m]
    Matrix3d thigh;   // world from thigh
    double theta;     // knee flexion [rad]
};


inline Matrix3d rot_y(double a) {
    const double c = std::cos(a), s = std::sin(a);
    Matrix3d R;
    R << c, 0, s, 0, 1, 0, -s, 0, c;
    return R;
}

class Motion {
public:
    virtual ~Motion() = default;
    virtual Pose at(double t) const = 0;
};

/// A motion with the truth it knows beforehand (heel strikes, strides, stand-ups) written into truth;
/// n samples at interval dt.
std::unique_ptr<Motion> make_motion(const SimConfig& config, std::size_t n, double dt, SimTruth& truth);

/// An enum's name from the list of names in its order ("?" past the end).
template <class E, std::size_t N>
const char* enum_name(const char* const (&names)[N], E e) {
    const auto i = static_cast<std::size_t>(e);
    return i < N ? names[i] : "?";
}

/// Body-frame angular velocity at the midpoint from two orientations 2h apart.
inline Vector3d body_rate(const Matrix3d& before, const Matrix3d& after, double two_h) {
    const AngleAxisd aa(Quaterniond(before.transpose() * after));
    return aa.angle() / two_h * aa.axis();
}

}  // namespace kneeimu::sim_detail
