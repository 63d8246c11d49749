#pragma once
// Simulated cases shared by the tests and the benchmarks (no GoogleTest here, so bench/ can use it):
// a simulator configuration in one call, and a segment with its sensors exchanged.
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

}  // namespace kneeimu::test
