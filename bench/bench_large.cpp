// Large input (issue 8): time and peak memory of the whole pipeline on a long recording.
//
//   bench_large [--hours H] [--rate HZ] [--dir DIR] [--keep] [--in-memory]
//
// Writes a thigh and a shank Xsens text export of H hours (default 24 h at 100 Hz: 8.64 M samples
// per sensor, ~0.55 GB each) into DIR (default: a new folder under the temp directory): the
// simulator's calibration motion for the first 2 minutes, then its walking trial repeated. The
// files are written row by row (no recording of that length is held in memory while writing).
// Then, as `kneeimu calibrate` + `kneeimu angle` + `kneeimu gait` + `kneeimu report` do it:
//   1. calibrate on the first 2 minutes, read through XsensTextReader + AlignStream (streamed);
//   2. kneeimu::run_angle (the pipeline's trial run: Xsens text readers -> AlignStream ->
//      KneeAngleEstimator -> angles.csv, chunk by chunk): bounded memory, whatever the length
//      (the figure to read: peak RSS after this stage);
//   3. kneeimu::run_gait: load_gait_inputs + analyse_gait + gait.json (in memory: grows with the
//      recording);
//   4. kneeimu::write_report on that angles.csv and gait.json (report.html and its SVG figures).
// With --in-memory, afterwards also the whole-recording path (read_imu both -> align ->
// estimate_angles), to compare. After each stage: wall time and peak resident set size
// (getrusage ru_maxrss, which never decreases), and the peak in bytes per sample of one sensor.
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/html_report.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;

namespace {

double peak_rss_mb() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return static_cast<double>(ru.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

/// Appends rows of `rec` (tiled from sample `from`) to `f`, counters continuing from `counter`.
struct Writer {
    std::FILE* f;
    std::uint64_t counter = 0;
    void header(double rate) {
        fmt::print(f, "// Start Time: Unknown\n// Update Rate: {:.1f}Hz\n// Filter Profile: human (46.1)\n", rate);
        fmt::print(f, "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n");
    }
    void row(const ImuRecording& r, std::size_t i, double rate) {
        const auto stf = static_cast<std::uint32_t>(static_cast<std::uint64_t>(counter * 10000.0 / rate));
        const auto& a = r.acc_m_s2[i];
        const auto& g = r.gyr_rad_s[i];
        fmt::print(f, "{:05d}\t{}\t{:.9g}\t{:.9g}\t{:.9g}\t{:.9g}\t{:.9g}\t{:.9g}\n", counter % 65536, stf, a.x(), a.y(),
                   a.z(), g.x(), g.y(), g.z());
        ++counter;
    }
};

void write_pair(const std::string& thigh, const std::string& shank, double hours, double rate) {
    SimConfig cc;
    cc.motion = SimMotion::Calibration;
    cc.duration_s = 120.0;
    cc.rate_hz = rate;
    cc.mounting = SimMounting::Random;
    cc.mounting_seed = 3;
    const SimResult cal = simulate(cc);
    SimConfig wc = cc;
    wc.motion = SimMotion::Walking;
    wc.duration_s = 60.0;
    const SimResult walk = simulate(wc);
    const auto total = static_cast<std::uint64_t>(hours * 3600.0 * rate);
    std::FILE* ft = std::fopen(thigh.c_str(), "w");
    std::FILE* fs_ = std::fopen(shank.c_str(), "w");
    if (!ft || !fs_) throw std::runtime_error("cannot write the large files");
    Writer wt{ft}, ws{fs_};
    wt.header(rate);
    ws.header(rate);
    const std::size_t nc = std::min(cal.thigh.size(), cal.shank.size());
    const std::size_t nw = std::min(walk.thigh.size(), walk.shank.size());
    for (std::uint64_t k = 0; k < total; ++k) {
        const bool c = k < nc;
        const ImuRecording& t = c ? cal.thigh : walk.thigh;
        const ImuRecording& s = c ? cal.shank : walk.shank;
        const std::size_t i = c ? k : (k - nc) % nw;
        wt.row(t, i, rate);
        ws.row(s, i, rate);
    }
    std::fclose(ft);
    std::fclose(fs_);
}

}  // namespace

int main(int argc, char** argv) {
    double hours = 24.0, rate = 100.0;
    std::string dir;
    bool keep = false, in_memory = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--hours" && i + 1 < argc) hours = std::atof(argv[++i]);
        else if (a == "--rate" && i + 1 < argc) rate = std::atof(argv[++i]);
        else if (a == "--dir" && i + 1 < argc) dir = argv[++i];
        else if (a == "--keep") keep = true;
        else if (a == "--in-memory") in_memory = true;
        else {
            fmt::print(stderr, "usage: bench_large [--hours H] [--rate HZ] [--dir DIR] [--keep] [--in-memory]\n");
            return 2;
        }
    }
    const bool own_dir = dir.empty();
    if (own_dir) dir = (fs::temp_directory_path() / fmt::format("kneeimu_bench_large_{}", ::getpid())).string();
    fs::create_directories(dir);
    const std::string thigh = dir + "/large_thigh.txt", shank = dir + "/large_shank.txt";
    using clock = std::chrono::steady_clock;
    auto t0 = clock::now();
    auto lap = [&](const char* stage, std::size_t n) {
        const double s = std::chrono::duration<double>(clock::now() - t0).count();
        fmt::print("{:<38} {:8.1f} s   peak RSS {:8.1f} MB{}\n", stage, s, peak_rss_mb(),
                   n ? fmt::format("   ({:.0f} bytes per sample of one sensor)", peak_rss_mb() * 1048576.0 / n) : "");
        std::fflush(stdout);
        t0 = clock::now();
    };
    fmt::print("bench_large: {:g} h at {:g} Hz into {}\n", hours, rate, dir);
    if (!fs::exists(thigh) || !fs::exists(shank)) write_pair(thigh, shank, hours, rate);
    fmt::print("files: {:.1f} MB + {:.1f} MB\n", fs::file_size(thigh) / 1048576.0, fs::file_size(shank) / 1048576.0);
    lap("write (streamed)", 0);
    // 1. Calibration from the first 2 minutes, streamed: only that much is ever read.
    Calibration cal;
    {
        XsensTextReader t(thigh), s(shank);
        AlignStream stream(t, s, {}, static_cast<std::size_t>(120 * rate));
        std::vector<AlignedChunk> chunks;
        stream.next(chunks);
        cal = calibrate(chunks.front().segment, {}, {thigh, shank});
    }
    lap("calibrate (first 2 min)", 0);
    // 2. The angle, streamed into angles.csv: the library's trial run, as `kneeimu angle` calls it.
    const std::string angles_csv = dir + "/angles.csv";
    AngleParams ap;
    ap.input.thigh_path = thigh;
    ap.input.shank_path = shank;
    ap.calibration_path = "(calibrated above)";
    ap.angles_path = angles_csv;
    const std::size_t n = run_angle(ap, cal).stats.samples;
    lap("read+align+angle+write (streamed)", n);
    fmt::print("angles.csv: {} rows, {:.1f} MB\n", n, fs::file_size(angles_csv) / 1048576.0);
    // 3. Gait on the whole angles.csv (read, analysed and written as `kneeimu gait` does).
    {
        GaitRunParams gp;
        gp.angles_path = angles_csv;
        gp.gait_json_path = dir + "/gait.json";
        const GaitRunResult g = run_gait(gp);
        lap("read angles.csv + gait", n);
        fmt::print("gait: {} strides, cadence {:.1f} steps/min\n", g.left.strides.size(), g.left.cadence_steps_per_min);
        // 4. The report of the whole trial, as `kneeimu report` writes it.
        ReportInputs ri;
        ri.angles_csv = angles_csv;
        ri.gait_json = gp.gait_json_path;
        const ReportFiles rf = write_report(ri, dir + "/report.html");
        lap("read angles.csv + gait.json + report", n);
        fmt::print("report: {:.1f} MB html\n", fs::file_size(rf.html) / 1048576.0);
        for (const auto& f : {rf.html, rf.angle_svg, rf.cycle_svg, gp.gait_json_path, g.strides_path})
            if (!f.empty()) fs::remove(f);
    }
    fs::remove(angles_csv);
    if (in_memory) {
        std::vector<AlignedSegment> segs;
        {
            const ImuRecording t = read_imu(thigh);
            lap("in memory: read thigh", n);
            const ImuRecording s = read_imu(shank);
            lap("in memory: read shank", n);
            segs = align(t, s);
            lap("in memory: align", n);
        }
        const auto angles = estimate_angles(segs.front(), cal);
        lap("in memory: estimate_angles", n);
    }
    fmt::print("peak RSS {:.1f} MB for {} samples per sensor\n", peak_rss_mb(), n);
    if (!keep) {
        fs::remove(thigh);
        fs::remove(shank);
        if (own_dir) fs::remove(dir);
    }
    return 0;
}
