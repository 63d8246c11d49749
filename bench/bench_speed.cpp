// Speed of the angle estimator's update() and of a calibration (Google Benchmark).
#include <benchmark/benchmark.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/simulate.hpp"

using namespace kneeimu;

namespace {

SimResult sim(SimMotion m, double s) {
    SimConfig c;
    c.motion = m;
    c.duration_s = s;
    c.mounting = SimMounting::Random;
    c.mounting_seed = 3;
    return simulate(c);
}

const AlignedSegment& calib_segment() {
    static const AlignedSegment seg = align(sim(SimMotion::Calibration, 20.0).thigh, sim(SimMotion::Calibration, 20.0).shank).front();
    return seg;
}

void BM_Calibrate20s(benchmark::State& state) {
    for (auto _ : state) benchmark::DoNotOptimize(calibrate(calib_segment()));
    state.SetLabel("20 s at 100 Hz");
}
BENCHMARK(BM_Calibrate20s)->Unit(benchmark::kMillisecond);

void BM_AngleUpdate(benchmark::State& state) {
    static const Calibration cal = calibrate(calib_segment());
    static const SimResult walk = sim(SimMotion::Walking, 30.0);
    static const AlignedSegment seg = align(walk.thigh, walk.shank).front();
    KneeAngleEstimator est(cal, seg.rate_hz);
    std::size_t k = 0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(est.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k],
                                            seg.shank_gyr_rad_s[k], seg.flags[k]));
        if (++k == seg.size()) k = 0;
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AngleUpdate);

}  // namespace

BENCHMARK_MAIN();
