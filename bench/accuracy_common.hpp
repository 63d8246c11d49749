// bench_accuracy's shared pieces (included by bench/bench_accuracy.cpp only, one translation unit):
// the error metrics, the realistic grid's scenarios, quantiles.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/angle_metrics.hpp"

namespace {

using namespace kneeimu;

using Metrics = kneeimu::test::AngleMetrics;
using kneeimu::test::compare;

struct Scenario {
    std::string name;
    AlignedSegment trial;
    Calibration cal;
    std::vector<double> ref_deg;  // per trial sample; NaN = not scored
    double axis_error_deg = NAN;  // simulated: largest angle between estimated and true axis
};


// --- the realistic grid ----------------------------------------------------------------------

struct GridScenario {
    std::string name;
    SimMotion motion = SimMotion::Walking;
    SimSide side = SimSide::Left;
    SimMounting mounting = SimMounting::Random;
    double rate_hz = 100.0;
    bool realistic_sensors = true;  // SimRealism::mtw()'s sensor errors, jitter, variability
    double tissue_scale = 1.0;      // x SimRealism::mtw()'s wobble (2 mm, 2 deg); 0 = none
};

SimConfig grid_config(const GridScenario& g, int i, SimMotion motion, double duration_s) {
    SimConfig c;  // legacy: today's noise (0.005 rad/s, 0.05 m/s^2, bias 0.005 rad/s + walk)
    if (g.realistic_sensors) {
        c = SimConfig::realistic();
    }
    const SimRealism m = SimRealism::mtw();
    c.realism.tissue_displacement_m = g.tissue_scale * m.tissue_displacement_m;
    c.realism.tissue_rotation_rad = g.tissue_scale * m.tissue_rotation_rad;
    c.motion = motion;
    c.duration_s = duration_s;
    c.rate_hz = g.rate_hz;
    c.side = g.side;
    c.mounting = g.mounting;
    c.mounting_seed = 1000 + static_cast<std::uint64_t>(i);
    c.noise_seed = 5000 + 2 * static_cast<std::uint64_t>(i);
    // Walkers differ: stride time 0.95-1.35 s, peak swing flexion 0.8-1.1 of the normal curve's.
    const double u = std::fmod(0.6180339887 * (i + 1), 1.0), v = std::fmod(0.7548776662 * (i + 1), 1.0);
    c.stride_time_s = 0.95 + 0.4 * u;
    if (motion == SimMotion::Walking) c.knee_motion_scale = 0.8 + 0.3 * v;
    return c;
}


double quantile(std::vector<double> v, double q) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    const double pos = q * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const auto hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}


template <typename F>
void add_scenario(std::vector<GridScenario>& grid, std::string name, F f) {
    GridScenario g;
    g.name = std::move(name);
    f(g);
    grid.push_back(g);
}


}  // namespace
