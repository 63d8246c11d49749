// Live path speed (Google Benchmark): per-sample latency of KneeAngleEstimator::update() as
// median and 99th percentile, the in-process line path (parse -> assemble -> update -> format),
// and end-to-end throughput of `kneeimu stream` on a piped recording. Figures: docs/stream.md.
// --dump FILE writes every output of update() over simulated walks (each AngleCorrection, plain
// and realistic sensors) at full precision, --compare FILE the largest change against such a dump
// (a faster update() must give the same angles: issue 16.5).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/simulate.hpp"
#include "support/sim_cases.hpp"
#include "kneeimu/stream.hpp"
#include "kneeimu/units.hpp"

using namespace kneeimu;

namespace {

SimResult sim(SimMotion m, double s) { return simulate(test::sim_config(m, s, SimMounting::Random, 3, 1)); }

const Calibration& calibration() {
    static const Calibration cal = [] {
        const SimResult r = sim(SimMotion::Calibration, 20.0);
        return calibrate(align(r.thigh, r.shank).front());
    }();
    return cal;
}

const AlignedSegment& walk() {
    static const AlignedSegment seg = [] {
        const SimResult r = sim(SimMotion::Walking, 60.0);
        return align(r.thigh, r.shank).front();
    }();
    return seg;
}

std::string csv_line(double t, const AlignedSegment& s, std::size_t k) {
    const auto &a1 = s.thigh_acc_m_s2[k], &g1 = s.thigh_gyr_rad_s[k], &a2 = s.shank_acc_m_s2[k],
               &g2 = s.shank_gyr_rad_s[k];
    return fmt::format("{:.4f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", t,
                       a1.x(), a1.y(), a1.z(), g1.x(), g1.y(), g1.z(), a2.x(), a2.y(), a2.z(), g2.x(), g2.y(), g2.z());
}

// 1e6 update() calls over a simulated walk, each timed with steady_clock.
void BM_UpdateLatency(benchmark::State& state) {
    const auto& seg = walk();
    const std::size_t n = static_cast<std::size_t>(state.range(0));
    std::vector<std::int64_t> ns(n);
    std::vector<std::int64_t> clock_ns(10000);
    for (auto _ : state) {
        KneeAngleEstimator est(calibration(), seg.rate_hz);
        double sink = 0;
        for (std::size_t i = 0, k = 0; i < n; ++i) {
            const auto t0 = std::chrono::steady_clock::now();
            const auto a = est.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k],
                                      seg.shank_gyr_rad_s[k], seg.flags[k]);
            const auto t1 = std::chrono::steady_clock::now();
            benchmark::DoNotOptimize(sink += a.fused_rad);
            ns[i] = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
            if (++k == seg.size()) k = 0;
        }
        // The cost of the two clock reads alone, for reference.
        for (auto& c : clock_ns) {
            const auto t0 = std::chrono::steady_clock::now();
            const auto t1 = std::chrono::steady_clock::now();
            c = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
        }
    }
    auto pct = [](std::vector<std::int64_t> v, double q) {
        const auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
        std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
        return static_cast<double>(v[i]);
    };
    state.counters["median_ns"] = pct(ns, 0.5);
    state.counters["p99_ns"] = pct(ns, 0.99);
    state.counters["p999_ns"] = pct(ns, 0.999);
    state.counters["max_ns"] = static_cast<double>(*std::max_element(ns.begin(), ns.end()));
    state.counters["clock_pair_median_ns"] = pct(clock_ns, 0.5);
    state.SetItemsProcessed(static_cast<std::int64_t>(n) * state.iterations());
}
BENCHMARK(BM_UpdateLatency)->Arg(1'000'000)->Iterations(1)->Unit(benchmark::kMillisecond);

// update() alone, untimed per call (the mean cost): bench_speed's BM_AngleUpdate.

// One CSV input line through parse -> assemble -> update -> output line, in process.
void BM_StreamLine(benchmark::State& state) {
    const auto& seg = walk();
    std::vector<std::string> lines;
    for (std::size_t k = 0; k < seg.size(); ++k) lines.push_back(csv_line(seg.time_s(k), seg, k));
    std::string out;
    out.reserve(1 << 20);
    StreamAngleWriter writer(calibration(), seg.rate_hz, {}, out);
    StreamOptions so;
    so.rate_hz = seg.rate_hz;
    auto as = std::make_unique<CsvStreamAssembler>(so, writer);
    std::size_t k = 0;
    for (auto _ : state) {
        as->push_line(lines[k]);
        if (out.size() > (1u << 19)) out.clear();
        if (++k == lines.size()) {
            k = 0;
            state.PauseTiming();
            as = std::make_unique<CsvStreamAssembler>(so, writer);  // time restarts
            state.ResumeTiming();
        }
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_StreamLine);

// `kneeimu stream` end to end: a generated CSV recording piped through the binary.
void BM_CliStreamThroughput(benchmark::State& state) {
    const auto& seg = walk();
    const std::size_t n = static_cast<std::size_t>(state.range(0));
    const auto dir = std::filesystem::temp_directory_path() / ("kneeimu_bench_stream_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string in = (dir / "in.csv").string(), cal = (dir / "c.json").string();
    save_calibration(cal, calibration());
    {
        std::ofstream f(in, std::ios::binary);
        f << kStreamCsvHeader << "\n";
        for (std::size_t i = 0; i < n; ++i) f << csv_line(static_cast<double>(i) / seg.rate_hz, seg, i % seg.size());
    }
    const std::string cmd = fmt::format("cat '{}' | '{}' stream --calibration '{}' > /dev/null 2>&1",
                                        in, KNEEIMU_CLI, cal);
    for (auto _ : state) {
        if (std::system(cmd.c_str()) != 0) state.SkipWithError("kneeimu stream failed");
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(n) * state.iterations());
    state.counters["samples_per_s"] =
        benchmark::Counter(static_cast<double>(n) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    std::filesystem::remove_all(dir);
}
BENCHMARK(BM_CliStreamThroughput)->Arg(1'000'000)->Iterations(3)->Unit(benchmark::kMillisecond)->UseRealTime();

// Every output of update() on the walks, in a fixed order.
std::vector<double> all_outputs() {
    std::vector<double> v;
    for (const bool realistic : {false, true}) {
        for (const auto correction :
             {AngleCorrection::Accelerometer, AngleCorrection::Inclination, AngleCorrection::Reliability}) {
            const SimConfig c = realistic ? test::realistic_sim_config(SimMotion::Walking, 30.0, SimMounting::Random, 5, 6)
                                          : test::sim_config(SimMotion::Walking, 30.0, SimMounting::Random, 5, 6);
            const SimResult r = simulate(c);
            KneeAngleParams p;
            p.correction = correction;
            // The true axes and positions: the estimator alone is compared, not the calibration.
            Calibration cal;
            cal.j_thigh = r.truth.j_thigh;
            cal.j_shank = r.truth.j_shank;
            cal.o_thigh_m = r.truth.o_thigh_m;
            cal.o_shank_m = r.truth.o_shank_m;
            cal.zero_offset_rad = 0.3;
            for (const auto& a : estimate_angles(align(r.thigh, r.shank).front(), cal, p)) {
                v.insert(v.end(), {a.fused_rad, a.target_rad, a.gyr_rad, a.acc_rad, a.incl_rad, a.shank_rate_rad_s,
                                   static_cast<double>(a.flags)});
            }
        }
    }
    return v;
}

int dump_or_compare(const std::string& what, const std::string& path) {
    const auto now = all_outputs();
    if (what == "--dump") {
        std::ofstream f(path);
        for (double x : now) f << fmt::format("{:.17g}\n", x);
        return 0;
    }
    std::ifstream f(path);
    std::vector<double> was;
    for (std::string line; std::getline(f, line);) was.push_back(std::stod(line));
    double worst = 0;
    std::size_t nan_changed = 0, exact = 0;
    for (std::size_t i = 0; i < now.size() && i < was.size(); ++i) {
        if (std::isnan(now[i]) != std::isnan(was[i])) ++nan_changed;
        else if (!std::isnan(now[i])) worst = std::max(worst, std::abs(now[i] - was[i]));
        exact += now[i] == was[i] || (std::isnan(now[i]) && std::isnan(was[i])) ? 1 : 0;
    }
    fmt::print("{} outputs ({} in the dump): {} bit-identical, {} defined/undefined changes, largest change "
               "{:.3g} rad = {:.3g} deg\n",
               now.size(), was.size(), exact, nan_changed, worst, worst * kDegPerRad);
    return now.size() == was.size() && nan_changed == 0 && worst * kDegPerRad < 1e-9 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc == 3 && (std::string(argv[1]) == "--dump" || std::string(argv[1]) == "--compare")) {
        return dump_or_compare(argv[1], argv[2]);
    }
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
