#pragma once
// Simulated cases shared by the tests and the benchmarks (no GoogleTest here, so bench/ can use it):
// a simulator configuration in one call, a segment with its sensors exchanged, and a segment's
// part with the shank shifted (files paired at different instants).
#include <algorithm>
#include <cstdint>
#include <utility>

#include "kneeimu/align.hpp"
#include "kneeimu/simulate.hpp"

namespace kneeimu::test {

/// `base` (default: the plain simulator) with this motion, duration and mounting.
inline SimConfig sim_config(SimMotion motion, double duration_s, SimMounting mounting, std::uint64_t mounting_seed,
                            std::uint64_t noise_seed, SimConfig base = SimConfig()) {
    base.motion = motion;
    base.duration_s = duration_s;
    base.mounting = mounting;
    base.mounting_seed = mounting_seed;
    base.noise_seed = noise_seed;
    return base;
}

/// As sim_config, with SimConfig::realistic()'s sensors, soft tissue, jitter and variability.
inline SimConfig realistic_sim_config(SimMotion motion, double duration_s, SimMounting mounting,
                                      std::uint64_t mounting_seed, std::uint64_t noise_seed,
                                      SimSide side = SimSide::Left) {
    SimConfig c = sim_config(motion, duration_s, mounting, mounting_seed, noise_seed, SimConfig::realistic());
    c.side = side;
    return c;
}

/// The segment with thigh and shank exchanged (signals and provenance): a user's swapped sensors.
inline AlignedSegment swapped(const AlignedSegment& s) {
    AlignedSegment w = s;
    std::swap(w.thigh_acc_m_s2, w.shank_acc_m_s2);
    std::swap(w.thigh_gyr_rad_s, w.shank_gyr_rad_s);
    std::swap(w.thigh_sensor, w.shank_sensor);
    return w;
}

/// The thigh's samples [a, b) of s, each paired with the shank's sample `shift` later: what index
/// pairing gives when the shank's file starts `shift` samples after the thigh's (shift < 0: the
/// thigh's starts later). The caller keeps [a + shift, b + shift) inside the segment.
inline AlignedSegment part(const AlignedSegment& s, std::size_t a, std::size_t b, long shift = 0) {
    AlignedSegment p = s;
    const auto lo = static_cast<long>(a), hi = static_cast<long>(b);
    auto cut = [](auto& v, const auto& from, long l, long h) { v.assign(from.begin() + l, from.begin() + h); };
    cut(p.thigh_acc_m_s2, s.thigh_acc_m_s2, lo, hi);
    cut(p.thigh_gyr_rad_s, s.thigh_gyr_rad_s, lo, hi);
    cut(p.flags, s.flags, lo, hi);
    cut(p.shank_acc_m_s2, s.shank_acc_m_s2, lo + shift, hi + shift);
    cut(p.shank_gyr_rad_s, s.shank_gyr_rad_s, lo + shift, hi + shift);
    return p;
}

/// The whole of s with the shank `shift` samples later (part() over every thigh sample that has one).
inline AlignedSegment offset(const AlignedSegment& s, long shift) {
    const long n = static_cast<long>(s.size());
    return part(s, static_cast<std::size_t>(std::max(0L, -shift)), static_cast<std::size_t>(n - std::max(0L, shift)),
                shift);
}

}  // namespace kneeimu::test
