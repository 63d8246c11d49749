// Speed of each stage (Google Benchmark), each figure beside its floor measured in the same run
// (issue 16): every text reader against counting the same file's lines in-process (`wc -l`'s
// work) and a plain copy of it; the one-hour pipeline against the lines of its two files; whole
// `kneeimu` processes against `wc -l` on the same files and an empty program's start.
// Counters: MB_s (the figure), floor_MB_s, x_floor (time / floor time: 1 = at the floor). Times
// are CPU seconds (this thread's in-process, the children's user + sys for whole processes): the
// ratios then hold on a shared, loaded machine, where wall time measures the other load.
#include <benchmark/benchmark.h>

#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/angles_csv.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/command.hpp"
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

double thread_cpu_s() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double children_cpu_s() {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    auto s = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
    return s(u.ru_utime) + s(u.ru_stime);
}

/// CPU seconds f takes: this thread's, plus those of the child processes it waited for.
double seconds_of(const std::function<void()>& f) {
    const double t0 = thread_cpu_s(), c0 = children_cpu_s();
    f();
    return thread_cpu_s() - t0 + children_cpu_s() - c0;
}

/// Median of `runs` timings of f [s].
double median_s(const std::function<void()>& f, int runs = 5) {
    std::vector<double> t;
    for (int i = 0; i < runs; ++i) t.push_back(seconds_of(f));
    std::nth_element(t.begin(), t.begin() + runs / 2, t.end());
    return t[static_cast<std::size_t>(runs / 2)];
}

// ---- Floors -------------------------------------------------------------------------------

/// What `wc -l` does: the file read in 1 MiB blocks, its newlines counted.
std::size_t count_lines(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw std::runtime_error("cannot open " + path);
    std::vector<char> buf(std::size_t{1} << 20);
    std::size_t n = 0, got;
    while ((got = std::fread(buf.data(), 1, buf.size(), f)) > 0) n += static_cast<std::size_t>(std::count(buf.data(), buf.data() + got, '\n'));
    std::fclose(f);
    return n;
}

/// A plain copy of the file into another, in 1 MiB blocks.
void copy_file(const std::string& from, const std::string& to) {
    std::FILE* in = std::fopen(from.c_str(), "rb");
    std::FILE* out = std::fopen(to.c_str(), "wb");
    if (!in || !out) throw std::runtime_error("cannot copy " + from);
    std::vector<char> buf(std::size_t{1} << 20);
    std::size_t got;
    while ((got = std::fread(buf.data(), 1, buf.size(), in)) > 0) std::fwrite(buf.data(), 1, got, out);
    std::fclose(in);
    std::fclose(out);
}

void report_against_floor(benchmark::State& state, double bytes, double seconds_per_run, double floor_s,
                          const char* floor_name) {
    state.counters["MB_s"] = bytes / seconds_per_run / 1e6;
    state.counters["floor_MB_s"] = bytes / floor_s / 1e6;
    state.counters["x_floor"] = seconds_per_run / floor_s;
    state.SetLabel(fmt::format("floor: {}", floor_name));
}

// ---- Input files of every text format: the same 10-minute walk --------------------------

void write_rows(const std::string& path, const std::string& header,
                const std::function<std::string(const ImuRecording&, std::size_t)>& row) {
    static const SimResult walk = sim(SimMotion::Walking, 600.0);
    std::string text = header;
    for (std::size_t i = 0; i < walk.thigh.size(); ++i) text += row(walk.thigh, i);
    std::FILE* f = std::fopen(path.c_str(), "wb");
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
}

std::string values(const ImuRecording& r, std::size_t i, double gyr_scale) {
    const auto& a = r.acc_m_s2[i];
    const auto& g = r.gyr_rad_s[i];
    return fmt::format("{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}", a.x(), a.y(), a.z(), g.x() * gyr_scale,
                       g.y() * gyr_scale, g.z() * gyr_scale);
}

struct TextInput {
    std::string path;
    ReadOptions options;
};

const TextInput& text_input(ImuFormat f) {
    static std::map<ImuFormat, TextInput> made;
    if (made.count(f)) return made[f];
    TextInput in;
    const std::string d = temp_dir();
    switch (f) {
        case ImuFormat::xsens_text:
            in.path = d + "/read_xsens.txt";
            write_xsens_text(in.path, sim(SimMotion::Walking, 600.0).thigh);
            break;
        case ImuFormat::movella_dot_csv:
            in.path = d + "/read_dot.csv";
            write_rows(in.path, "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n",
                       [](const ImuRecording& r, std::size_t i) {
                           return fmt::format("{},{},{}\n", i, i * 10000, values(r, i, kDegPerRad));
                       });
            break;
        case ImuFormat::apdm_csv:
            in.path = d + "/read_apdm.csv";
            write_rows(in.path,
                       "Test Name:,bench\nSample Rate:,100,Hz\nTime,Thigh/Acceleration/X,Thigh/Acceleration/Y,"
                       "Thigh/Acceleration/Z,Thigh/Angular Velocity/X,Thigh/Angular Velocity/Y,Thigh/Angular "
                       "Velocity/Z\ns,m/s^2,m/s^2,m/s^2,rad/s,rad/s,rad/s\n",
                       [](const ImuRecording& r, std::size_t i) {
                           return fmt::format("{:.2f},{}\n", static_cast<double>(i) / 100.0, values(r, i, 1.0));
                       });
            break;
        default:
            in.path = d + "/read_generic.csv";
            in.options.columns = "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
            write_rows(in.path, "t,ax,ay,az,gx,gy,gz\n", [](const ImuRecording& r, std::size_t i) {
                return fmt::format("{:.2f},{}\n", static_cast<double>(i) / 100.0, values(r, i, 1.0));
            });
    }
    return made[f] = in;
}

/// Minor page faults of this thread so far.
long thread_page_faults() {
    rusage u{};
    getrusage(RUSAGE_THREAD, &u);
    return u.ru_minflt;
}

// read_imu (format detection, the reader, the checks) on one 10-minute sensor file.
// page_faults: per read; where the allocator hands back fresh pages for the recording each time
// they are a large part of the figure (a fault costs ~14 us in this machine's VM).
void BM_Read(benchmark::State& state) {
    const auto f = static_cast<ImuFormat>(state.range(0));
    const TextInput& in = text_input(f);
    const double bytes = static_cast<double>(fs::file_size(in.path));
    double total_s = 0.0;
    const long faults0 = thread_page_faults();
    for (auto _ : state) {
        total_s += seconds_of([&] { benchmark::DoNotOptimize(read_imu(in.path, in.options).acc_m_s2.data()); });
    }
    state.counters["page_faults"] =
        static_cast<double>(thread_page_faults() - faults0) / static_cast<double>(state.iterations());
    const double floor_s = median_s([&] { benchmark::DoNotOptimize(count_lines(in.path)); });
    report_against_floor(state, bytes, total_s / static_cast<double>(state.iterations()), floor_s,
                         "counting the file's lines in-process");
    state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes));
    state.counters["copy_MB_s"] =
        bytes / median_s([&] { copy_file(in.path, temp_dir() + "/copy.tmp"); }) / 1e6;
    state.SetLabel(fmt::format("{}, 10 min at 100 Hz, {:.1f} MB; floor: lines counted in-process",
                               format_name(f), bytes / 1e6));
}
BENCHMARK(BM_Read)
    ->Arg(static_cast<int>(ImuFormat::xsens_text))
    ->Arg(static_cast<int>(ImuFormat::movella_dot_csv))
    ->Arg(static_cast<int>(ImuFormat::apdm_csv))
    ->Arg(static_cast<int>(ImuFormat::generic_csv))
    ->Unit(benchmark::kMillisecond)
    ->MinTime(0.5);

void BM_Calibrate(benchmark::State& state) {
    const double seconds = static_cast<double>(state.range(0));
    const AlignedSegment& seg = segment(SimMotion::Calibration, seconds);
    for (auto _ : state) benchmark::DoNotOptimize(calibrate(seg));
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * seg.size()));
    state.SetLabel(fmt::format("{} s at 100 Hz (goal for 60 s: <= 25 ms whole process)", state.range(0)));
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

struct HourFiles {
    std::string thigh, shank, calibration;
    double bytes = 0.0;
};

const HourFiles& hour_files() {
    static const HourFiles h = [] {
        HourFiles f{temp_dir() + "/hour_thigh.txt", temp_dir() + "/hour_shank.txt", temp_dir() + "/calibration.json"};
        const SimResult r = sim(SimMotion::Walking, 3600.0);
        write_xsens_text(f.thigh, r.thigh);
        write_xsens_text(f.shank, r.shank);
        save_calibration(f.calibration, calibration());
        f.bytes = static_cast<double>(fs::file_size(f.thigh) + fs::file_size(f.shank));
        return f;
    }();
    return h;
}

double lines_of_both_s(const HourFiles& h) {
    return median_s([&] { benchmark::DoNotOptimize(count_lines(h.thigh) + count_lines(h.shank)); });
}

// One hour, two sensors, 100 Hz, in memory: read both files, align, angle, write angles.csv.
void BM_OneHourPipeline(benchmark::State& state) {
    const HourFiles& h = hour_files();
    const Calibration& cal = calibration();
    std::size_t n = 0;
    double total_s = 0.0;
    for (auto _ : state) {
        total_s += seconds_of([&] {
            const auto segs = align(read_xsens_text(h.thigh), read_xsens_text(h.shank));
            std::vector<AngleTrack> tracks;
            for (const auto& s : segs) tracks.push_back({&s, estimate_angles(s, cal)});
            write_angles_csv(temp_dir() + "/hour_angles.csv", tracks);
            n = segs.front().size();
        });
    }
    report_against_floor(state, h.bytes, total_s / static_cast<double>(state.iterations()), lines_of_both_s(h),
                         "lines of both files counted in-process");
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
    state.counters["peak_rss_MB"] = peak_rss_mb();
    state.SetLabel("in memory, 360000 samples per sensor; floor: both files' lines counted in-process");
}
BENCHMARK(BM_OneHourPipeline)->Unit(benchmark::kMillisecond)->Iterations(3);

// ---- Whole processes ----------------------------------------------------------------------

/// Medians of a whole process: CPU (user + sys) and wall [s].
struct ProcessTimes {
    double cpu_s = 0.0, wall_s = 0.0;
};

/// The command's medians (run `runs` times after one warm-up; must exit 0). Wall time is kept
/// beside CPU time because threads (the two readers) overlap: on a quiet machine it is the figure
/// a user waits for.
ProcessTimes process_times(const std::vector<std::string>& argv, int runs = 5) {
    test::RunOptions o;
    o.timeout_s = 120.0;
    auto run = [&] {
        if (test::run_command(argv, o).status != 0) throw std::runtime_error(argv[0] + " " + argv[1] + " failed");
    };
    run();
    std::vector<double> cpu, wall;
    for (int i = 0; i < runs; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        cpu.push_back(seconds_of(run));
        wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    auto median = [](std::vector<double>& v) {
        std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
        return v[v.size() / 2];
    };
    return {median(cpu), median(wall)};
}

// `kneeimu COMMAND` on the hour (or --version) against its floor, both whole processes.
void BM_Process(benchmark::State& state) {
    const HourFiles& h = hour_files();
    const std::string cli = KNEEIMU_CLI, out = temp_dir() + "/process_angles.csv";
    std::vector<std::string> cmd, floor;
    const char* floor_name = "";
    double bytes = h.bytes;
    switch (state.range(0)) {
        case 0:
            cmd = {cli, "--version"};
            floor = {"/bin/true"};
            floor_name = "an empty program's start (/bin/true)";
            bytes = 0.0;
            break;
        case 1:
            cmd = {cli, "info", h.thigh};
            floor = {"/usr/bin/wc", "-l", h.thigh};
            floor_name = "wc -l on the same file";
            bytes = static_cast<double>(fs::file_size(h.thigh));
            break;
        default:
            cmd = {cli, "angle", "--thigh", h.thigh, "--shank", h.shank, "--calibration", h.calibration, "-o", out};
            floor = {"/usr/bin/wc", "-l", h.thigh, h.shank};
            floor_name = "wc -l on the same two files";
    }
    ProcessTimes t;
    for (auto _ : state) t = process_times(cmd);
    const ProcessTimes f = process_times(floor);
    if (bytes > 0) report_against_floor(state, bytes, t.cpu_s, f.cpu_s, floor_name);
    state.counters["ms"] = t.cpu_s * 1e3;
    state.counters["floor_ms"] = f.cpu_s * 1e3;
    state.counters["x_floor"] = t.cpu_s / f.cpu_s;
    state.counters["wall_ms"] = t.wall_s * 1e3;
    state.counters["floor_wall_ms"] = f.wall_s * 1e3;
    state.counters["x_floor_wall"] = t.wall_s / f.wall_s;
    state.SetLabel(fmt::format("kneeimu {} (whole process, cpu s and wall s, medians of 5); floor: {}", cmd[1],
                               floor_name));
}
BENCHMARK(BM_Process)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->Iterations(1);

// `kneeimu calibrate` on a 60 s calibration recording at 100 Hz (issue 16.3: <= 25 ms whole
// process) against the program's own start (`kneeimu --version`), both whole processes.
void BM_CalibrateProcess(benchmark::State& state) {
    const std::string cli = KNEEIMU_CLI, prefix = temp_dir() + "/cal60";
    const SimResult r = sim(SimMotion::Calibration, 60.0);
    write_xsens_text(prefix + "_thigh.txt", r.thigh);
    write_xsens_text(prefix + "_shank.txt", r.shank);
    const std::vector<std::string> cmd{cli, "calibrate", "--thigh", prefix + "_thigh.txt", "--shank",
                                       prefix + "_shank.txt", "-o", prefix + ".json"};
    double s = 0.0;
    for (auto _ : state) s = process_times(cmd, 9).cpu_s;
    const double start_s = process_times({cli, "--version"}, 9).cpu_s;
    state.counters["ms"] = s * 1e3;
    state.counters["start_ms"] = start_s * 1e3;
    state.counters["x_start"] = s / start_s;
    state.SetLabel("kneeimu calibrate, 60 s at 100 Hz (whole process, cpu s, median of 9; goal <= 25 ms); "
                   "floor: kneeimu --version");
}
BENCHMARK(BM_CalibrateProcess)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    std::error_code ec;
    fs::remove_all(temp_dir(), ec);
    return 0;
}
