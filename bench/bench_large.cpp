// Large input (issue 8): time and peak memory of the whole pipeline on a long recording.
//
//   bench_large [--hours H] [--rate HZ] [--dir DIR] [--keep]
//
// Writes a thigh and a shank Xsens text export of H hours (default 24 h at 100 Hz: 8.64 M samples
// per sensor, ~0.55 GB each) into DIR (default: a new folder under the temp directory): the
// simulator's calibration motion for the first 2 minutes, then its walking trial repeated. The
// files are written row by row (no recording of that length is held in memory while writing).
// Then: read_imu both -> align -> calibrate on the first 2 minutes -> estimate_angles for all,
// printing after each stage the wall time and the peak resident set size (getrusage ru_maxrss),
// and the peak in bytes per sample of one sensor.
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
    bool keep = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--hours" && i + 1 < argc) hours = std::atof(argv[++i]);
        else if (a == "--rate" && i + 1 < argc) rate = std::atof(argv[++i]);
        else if (a == "--dir" && i + 1 < argc) dir = argv[++i];
        else if (a == "--keep") keep = true;
        else {
            fmt::print(stderr, "usage: bench_large [--hours H] [--rate HZ] [--dir DIR] [--keep]\n");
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
        fmt::print("{:<28} {:8.1f} s   peak RSS {:8.1f} MB{}\n", stage, s, peak_rss_mb(),
                   n ? fmt::format("   ({:.0f} bytes per sample of one sensor)", peak_rss_mb() * 1048576.0 / n) : "");
        std::fflush(stdout);
        t0 = clock::now();
    };
    fmt::print("bench_large: {:g} h at {:g} Hz into {}\n", hours, rate, dir);
    if (!fs::exists(thigh) || !fs::exists(shank)) write_pair(thigh, shank, hours, rate);
    fmt::print("files: {:.1f} MB + {:.1f} MB\n", fs::file_size(thigh) / 1048576.0, fs::file_size(shank) / 1048576.0);
    lap("write (streamed)", 0);
    std::vector<AlignedSegment> segs;
    std::size_t n = 0;
    {
        const ImuRecording t = read_imu(thigh);
        n = t.size();
        lap("read thigh", n);
        const ImuRecording s = read_imu(shank);
        lap("read shank", n);
        segs = align(t, s);
        lap("align", n);
    }
    const AlignedSegment& seg = segs.front();
    fmt::print("aligned: {} samples ({:.1f} h) in {} segment(s)\n", seg.size(), seg.size() / rate / 3600.0, segs.size());
    AlignedSegment head;
    head.rate_hz = seg.rate_hz;
    const std::size_t m = std::min<std::size_t>(seg.size(), static_cast<std::size_t>(120 * rate));
    head.thigh_acc_m_s2.assign(seg.thigh_acc_m_s2.begin(), seg.thigh_acc_m_s2.begin() + m);
    head.thigh_gyr_rad_s.assign(seg.thigh_gyr_rad_s.begin(), seg.thigh_gyr_rad_s.begin() + m);
    head.shank_acc_m_s2.assign(seg.shank_acc_m_s2.begin(), seg.shank_acc_m_s2.begin() + m);
    head.shank_gyr_rad_s.assign(seg.shank_gyr_rad_s.begin(), seg.shank_gyr_rad_s.begin() + m);
    head.flags.assign(seg.flags.begin(), seg.flags.begin() + m);
    const Calibration cal = calibrate(head, {}, {thigh, shank});
    lap("calibrate (first 2 min)", n);
    const auto angles = estimate_angles(seg, cal);
    lap("estimate_angles (all)", n);
    fmt::print("angles: {} samples; last {:.2f} deg\n", angles.size(), angles.back().fused_rad * 57.29577951308232);
    fmt::print("peak RSS {:.1f} MB for {} samples per sensor: {:.0f} bytes per sample\n", peak_rss_mb(), n,
               peak_rss_mb() * 1048576.0 / n);
    if (!keep) {
        fs::remove(thigh);
        fs::remove(shank);
        if (own_dir) fs::remove(dir);
    }
    return 0;
}
