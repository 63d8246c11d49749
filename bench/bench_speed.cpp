// Speed of each stage (Google Benchmark): reading, calibration, the angle estimator, and a
// one-hour two-sensor recording read, aligned, angled and written.
#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <filesystem>
#include <map>

#include <fmt/format.h>
#include <string>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/angles_csv.hpp"
#include "kneeimu/simulate.hpp"
#include "support/sim_cases.hpp"

using namespace kneeimu;
namespace fs = std::filesystem;

namespace {

SimResult sim(SimMotion m, double s) { return simulate(test::sim_config(m, s, SimMounting::Random, 3, 1)); }

const AlignedSegment& segment(SimMotion m, double s) {
    static std::map<std::pair<int, double>, AlignedSegment> cache;
    const auto key = std::make_pair(static_cast<int>(m), s);
    if (!cache.count(key)) {
        const SimResult r = sim(m, s);
        cache[key] = align(r.thigh, r.shank).front();
    }
    return cache[key];
}

const Calibration& calibration() {
    static const Calibration cal = calibrate(segment(SimMotion::Calibration, 20.0));
    return cal;
}

std::string temp_dir() {
    static const std::string d = [] {
        const auto p = fs::temp_directory_path() / ("kneeimu_bench_" + std::to_string(::getpid()));
        fs::create_directories(p);
        return p.string();
    }();
    return d;
}

double peak_rss_mb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_maxrss) / 1024.0;
}

void BM_ReadXsensText(benchmark::State& state) {
    const std::string path = temp_dir() + "/read_thigh.txt";
    if (!fs::exists(path)) write_xsens_text(path, sim(SimMotion::Walking, 60.0).thigh);
    std::size_t n = 0;
    for (auto _ : state) {
        const auto rec = read_xsens_text(path);
        n = rec.size();
        benchmark::DoNotOptimize(rec.acc_m_s2.data());
    }
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
    state.SetLabel("one sensor, 60 s at 100 Hz; items = samples");
}
BENCHMARK(BM_ReadXsensText)->Unit(benchmark::kMillisecond);

void BM_Calibrate(benchmark::State& state) {
    const double seconds = static_cast<double>(state.range(0));
    const AlignedSegment& seg = segment(SimMotion::Calibration, seconds);
    for (auto _ : state) benchmark::DoNotOptimize(calibrate(seg));
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * seg.size()));
    state.SetLabel(fmt::format("{} s at 100 Hz (goal for 60 s: < 50 ms)", state.range(0)));
}
BENCHMARK(BM_Calibrate)->Arg(20)->Arg(60)->Unit(benchmark::kMillisecond);

void BM_AngleUpdate(benchmark::State& state) {
    const AlignedSegment& seg = segment(SimMotion::Walking, 30.0);
    KneeAngleEstimator est(calibration(), seg.rate_hz);
    std::size_t k = 0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(est.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k],
                                            seg.shank_gyr_rad_s[k], seg.flags[k]));
        if (++k == seg.size()) k = 0;
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AngleUpdate);

// One hour, two sensors, 100 Hz: read both files, align, angle, write angles.csv.
void BM_OneHourPipeline(benchmark::State& state) {
    const std::string thigh = temp_dir() + "/hour_thigh.txt", shank = temp_dir() + "/hour_shank.txt";
    if (!fs::exists(shank)) {
        const SimResult r = sim(SimMotion::Walking, 3600.0);
        write_xsens_text(thigh, r.thigh);
        write_xsens_text(shank, r.shank);
    }
    const Calibration& cal = calibration();
    std::size_t n = 0;
    for (auto _ : state) {
        const auto segs = align(read_xsens_text(thigh), read_xsens_text(shank));
        std::vector<AngleTrack> tracks;
        for (const auto& s : segs) tracks.push_back({&s, estimate_angles(s, cal)});
        write_angles_csv(temp_dir() + "/hour_angles.csv", tracks);
        n = segs.front().size();
    }
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
    state.counters["peak_rss_MB"] = peak_rss_mb();
    state.counters["file_MB_per_sensor"] = static_cast<double>(fs::file_size(thigh)) / 1e6;
    state.SetLabel("360000 samples per sensor (goal: < 1 s); items = aligned samples");
}
BENCHMARK(BM_OneHourPipeline)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    std::error_code ec;
    fs::remove_all(temp_dir(), ec);
    return 0;
}
