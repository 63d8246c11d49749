// The stream stage and `kneeimu stream`: live output equals the offline `kneeimu angle`, gaps and
// bad lines are flagged and never fatal, the interleaved station format, calibration from the
// start of the stream, SIGTERM, and no allocation per sample.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <new>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/stream.hpp"
#include "kneeimu/units.hpp"
#include "shared_data.hpp"
#include "sim_pipeline.hpp"
#include "support/command.hpp"
#include "support/temp_dir.hpp"

// ---- Allocation counting: every operator new of this program goes through here. -------------
namespace {
std::atomic<bool> g_count_allocs{false};
std::atomic<long> g_allocs{0};
}  // namespace

void* operator new(std::size_t n) {
    if (g_count_allocs.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return ::operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
    try {
        return ::operator new(n);
    } catch (...) {
        return nullptr;
    }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return ::operator new(n, std::nothrow); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace kneeimu;
using namespace kneeimu::test;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> split_lines(const std::string& s) {
    std::vector<std::string> v;
    std::stringstream ss(s);
    std::string l;
    while (std::getline(ss, l)) v.push_back(l);
    return v;
}

class Stream : public TempDirTest {
protected:
    // Runs the CLI with `args`, `input` on stdin (from a file: a megabyte through the runner's
    // stdin pipe can deadlock against the program's own output); stdout and stderr apart.
    CommandResult cli(const std::string& args, const std::string& input = "") const {
        write_file(p("stdin.txt"), input);
        return run_cli_split(args + " < '" + p("stdin.txt") + "'");
    }
    // `kneeimu angle` on PREFIX_thigh.txt / PREFIX_shank.txt with c.json, into angles.csv.
    CommandResult offline_angles(const std::string& prefix) const {
        return cli("angle --calibration " + p("c.json") + " --thigh " + p(prefix + "_thigh.txt") + " --shank " +
                   p(prefix + "_shank.txt") + " -o " + p("angles.csv"));
    }
};

// One default-format line per aligned sample, values exact (shortest round-trip).
std::string csv_line(double t, const Eigen::Vector3d& a1, const Eigen::Vector3d& g1, const Eigen::Vector3d& a2,
                     const Eigen::Vector3d& g2) {
    return fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{}\n", t, a1.x(), a1.y(), a1.z(), g1.x(), g1.y(), g1.z(),
                       a2.x(), a2.y(), a2.z(), g2.x(), g2.y(), g2.z());
}
std::string csv_line(const AlignedSegment& s, std::size_t k) {
    return csv_line(s.time_s(k), s.thigh_acc_m_s2[k], s.thigh_gyr_rad_s[k], s.shank_acc_m_s2[k], s.shank_gyr_rad_s[k]);
}
std::string csv_of(const AlignedSegment& s) {
    std::string out = std::string(kStreamCsvHeader) + "\n";
    for (std::size_t k = 0; k < s.size(); ++k) out += csv_line(s, k);
    return out;
}

// angles.csv rows reduced to the stream's columns: time_s,knee_flexion_deg,flags.
std::vector<std::string> offline_rows(const std::string& angles_csv) {
    std::vector<std::string> rows;
    const auto lines = split_lines(slurp(angles_csv));
    for (std::size_t i = 1; i < lines.size(); ++i) {
        const auto& l = lines[i];
        const auto c1 = l.find(','), c2 = l.find(',', c1 + 1);
        rows.push_back(l.substr(0, c2) + "," + l.substr(l.rfind(',') + 1));
    }
    return rows;
}

std::vector<std::string> stream_rows(const CommandResult& r) {
    auto lines = split_lines(r.out);
    EXPECT_FALSE(lines.empty());
    if (lines.empty()) return {};
    EXPECT_EQ(lines.front(), std::string(kStreamOutputHeader));
    lines.erase(lines.begin());
    return lines;
}

struct Row {
    double t = 0, deg = 0;
    int flags = 0;
};
Row parse_row(const std::string& l) {
    Row r;
    char angle[64] = {};
    EXPECT_EQ(std::sscanf(l.c_str(), "%lf,%63[^,],%d", &r.t, angle, &r.flags), 3) << l;
    r.deg = std::strtod(angle, nullptr);
    return r;
}

Calibration sim_calibration(SimMounting m, std::uint64_t seed) {
    return calibrate(aligned(simulate(sim_config(SimMotion::Calibration, 15.0, m, seed, 500 + seed))));
}

// ---- Offline == live ---------------------------------------------------------------------------

TEST_F(Stream, CsvStreamEqualsOfflineAngleOnSimulatedWalk) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Random, 4));
    const SimResult walk = simulate(sim_config(SimMotion::Walking, 12.0, SimMounting::Random, 4, 2));
    write_simulation(walk, p("walk"));
    auto r = offline_angles("walk");
    ASSERT_EQ(r.status, 0) << r.err << r.out;
    // The stream gets exactly the values `kneeimu angle` read from the files.
    const auto seg = align(read_xsens_text(p("walk_thigh.txt")), read_xsens_text(p("walk_shank.txt"))).front();
    r = cli("stream --calibration " + p("c.json"), csv_of(seg));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto live = stream_rows(r), offline = offline_rows(p("angles.csv"));
    ASSERT_EQ(live.size(), offline.size());
    for (std::size_t k = 0; k < live.size(); ++k) ASSERT_EQ(live[k], offline[k]) << "sample " << k;
    // A UTF-8 BOM before the first line (Windows tools) is not part of the first field: the first
    // sample was NaN and flagged.
    const auto bom = cli("stream --calibration " + p("c.json"), "\xEF\xBB\xBF" + csv_of(seg));
    ASSERT_EQ(bom.status, 0) << bom.err;
    EXPECT_EQ(bom.out, r.out);
    EXPECT_EQ(bom.err, r.err);

    // In memory, to the last bit: assembler + writer == estimate_angles.
    const Calibration cal = load_calibration(p("c.json"));
    const auto batch = estimate_angles(seg, cal);
    struct Capture : StreamSink {
        KneeAngleEstimator est;
        std::vector<double> fused;
        explicit Capture(const Calibration& c) : est(c, 100.0) {}
        void sample(const GridSample& s) override {
            fused.push_back(est.update(s.thigh_acc_m_s2, s.thigh_gyr_rad_s, s.shank_acc_m_s2, s.shank_gyr_rad_s,
                                       s.flags).fused_rad);
        }
        void carried(double, std::uint8_t) override { ADD_FAILURE(); }
    } cap(cal);
    StreamOptions so;
    so.rate_hz = seg.rate_hz;
    CsvStreamAssembler as(so, cap);
    const auto lines = split_lines(csv_of(seg));
    for (const auto& l : lines) as.push_line(l);
    ASSERT_EQ(cap.fused.size(), batch.size());
    for (std::size_t k = 0; k < batch.size(); ++k) ASSERT_EQ(cap.fused[k], batch[k].fused_rad) << k;
}

TEST_F(Stream, CsvStreamEqualsOfflineAngleOnRealRecording) {
    const std::string dir_rel = "data/neura-walk-left/";
    KNEEIMU_REQUIRE_SHARED(dir_rel + "S02-Trial-Walk-1-000_00B40C45.txt");
    KNEEIMU_REQUIRE_SHARED(dir_rel + "S02-Trial-Walk-1-000_00B40C44.txt");
    const std::string thigh = shared_path(dir_rel + "S02-Trial-Walk-1-000_00B40C45.txt");
    const std::string shank = shared_path(dir_rel + "S02-Trial-Walk-1-000_00B40C44.txt");
    const auto seg = align(read_xsens_text(thigh), read_xsens_text(shank)).front();
    save_calibration(p("c.json"), calibrate(seg, {}, {thigh, shank}));
    auto r = cli("angle --calibration " + p("c.json") + " --thigh " + thigh + " --shank " + shank + " -o " +
                 p("angles.csv"));
    ASSERT_EQ(r.status, 0) << r.err << r.out;
    r = cli("stream --calibration " + p("c.json"), csv_of(seg));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto live = stream_rows(r), offline = offline_rows(p("angles.csv"));
    ASSERT_EQ(live.size(), offline.size());
    ASSERT_GT(live.size(), 2000u);
    for (std::size_t k = 0; k < live.size(); ++k) ASSERT_EQ(live[k], offline[k]) << "sample " << k;
}

// ---- Gaps and bad lines ------------------------------------------------------------------------

// ---- The trial's physics, live (TrialChecks) ----------------------------------------------------

TEST_F(Stream, TrialChecksRunLiveAsOffline) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Random, 4));
    const SimResult walk = simulate(sim_config(SimMotion::Walking, 30.0, SimMounting::Random, 4, 2));
    const AlignedSegment seg = aligned(walk);
    const std::string cmd = "stream --calibration " + p("c.json");
    ASSERT_EQ(cli(cmd, csv_of(seg)).status, 0);

    // Accelerometers in g read as m/s^2: judged at 10 s, refused.
    AlignedSegment in_g = seg;
    for (auto* v : {&in_g.thigh_acc_m_s2, &in_g.shank_acc_m_s2})
        for (auto& a : *v) a /= kStandardGravity_m_s2;
    auto r = cli(cmd, csv_of(in_g));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("kneeimu: error: <stdin>: the thigh accelerometer's magnitude"), std::string::npos) << r.err;

    // A gyroscope in deg/s read as rad/s: refused at the first angle no knee reaches, before its line.
    AlignedSegment in_deg = seg;
    for (auto* v : {&in_deg.thigh_gyr_rad_s, &in_deg.shank_gyr_rad_s})
        for (auto& g : *v) g *= kDegPerRad;
    r = cli(cmd, csv_of(in_deg));
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("where no knee goes"), std::string::npos) << r.err;
    for (const auto& l : stream_rows(r)) {
        const Row row = parse_row(l);
        EXPECT_GE(row.deg, kMinPlausibleFlexion_deg) << l;
        EXPECT_LE(row.deg, kMaxPlausibleFlexion_deg) << l;
    }

    // Thigh and shank columns exchanged: CSV lines carry no device ids, so the joint centre judges.
    r = cli(cmd, csv_of(swapped(seg)));
    EXPECT_EQ(r.status, 1);
    EXPECT_TRUE(r.err.find("thigh and shank appear exchanged") != std::string::npos ||
                r.err.find("thigh and shank exchanged") != std::string::npos)
        << r.err;
    EXPECT_EQ(cli(cmd + " --force", csv_of(swapped(seg))).status, 0) << "--force keeps them as given";
}

TEST_F(Stream, GapsAreBridgedAndBadLinesFlaggedNeverFatal) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const SimResult walk = simulate(sim_config(SimMotion::Walking, 8.0, SimMounting::Upright, 1, 3));
    write_simulation(walk, p("walk"));
    ImuRecording th = read_xsens_text(p("walk_thigh.txt")), sh = read_xsens_text(p("walk_shank.txt"));
    const auto seg = align(th, sh).front();
    ASSERT_EQ(seg.size(), th.size());

    // Lost samples (both sensors) at 300 and 500..502; bad lines at 400 (not a number), 401 (one
    // NaN component, the other twelve values real), 600 (field count). Offline: the same rows
    // removed / NaN in the files (401: only that component; per-component repair keeps the rest,
    // live as offline).
    const std::set<std::size_t> lost = {300, 500, 501, 502}, bad = {400, 401, 600}, unreadable = {400, 600};
    std::string in = std::string(kStreamCsvHeader) + "\n";
    for (std::size_t k = 0; k < seg.size(); ++k) {
        if (lost.count(k)) continue;
        Eigen::Vector3d acc = seg.thigh_acc_m_s2[k];
        acc.x() = std::nan("");
        if (k == 400) in += "0.4x,1,2,3,4,5,6,7,8,9,10,11,12\n";
        else if (k == 401) in += csv_line(seg.time_s(k), acc, seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k], seg.shank_gyr_rad_s[k]);
        else if (k == 600) in += "6.00,1,2,3\n";
        else in += csv_line(seg, k);
    }
    in += "garbage that is not a sample\n";  // a bad line at the very end, after the last sample
    ImuRecording th2 = th, sh2 = sh;
    const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::nan(""));
    for (std::size_t k : unreadable) th2.acc_m_s2[k] = th2.gyr_rad_s[k] = sh2.acc_m_s2[k] = sh2.gyr_rad_s[k] = nan;
    th2.acc_m_s2[401].x() = std::nan("");
    for (auto* rec : {&th2, &sh2}) {
        for (auto it = lost.rbegin(); it != lost.rend(); ++it) {
            rec->counter.erase(rec->counter.begin() + *it);
            rec->acc_m_s2.erase(rec->acc_m_s2.begin() + *it);
            rec->gyr_rad_s.erase(rec->gyr_rad_s.begin() + *it);
            rec->line.erase(rec->line.begin() + *it);
        }
    }
    write_xsens_text(p("gap_thigh.txt"), th2);
    write_xsens_text(p("gap_shank.txt"), sh2);
    auto r = offline_angles("gap");
    ASSERT_EQ(r.status, 0) << r.err << r.out;
    const auto offline = offline_rows(p("angles.csv"));
    ASSERT_EQ(offline.size(), seg.size());

    r = cli("stream --calibration " + p("c.json"), in);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto live = stream_rows(r);
    ASSERT_EQ(live.size(), seg.size() + 1);  // one line per sample, and one for the trailing bad line
    // Line numbers: the header is line 1, sample k line k + 2, less the one removed (300) before.
    EXPECT_NE(r.err.find("<stdin>:401: a field is not a number"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("<stdin>:402: NaN or Inf value"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("wrong number of fields"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("4 bad line(s)"), std::string::npos) << r.err;
    for (std::size_t k = 0; k < seg.size(); ++k) {
        const Row a = parse_row(live[k]), o = parse_row(offline[k]);
        EXPECT_NEAR(a.t, seg.time_s(k), 1e-9) << k;
        if (bad.count(k)) {
            // Written at once with the last good sample's angle, flagged bad.
            EXPECT_EQ(a.flags, kFlagBadValue) << k;
            const std::size_t prev = k == 401 ? 399 : k - 1;
            EXPECT_EQ(a.deg, parse_row(live[prev]).deg) << k;
        } else {
            // Everything else, bridged samples included, as offline (to the printed 1e-4 deg).
            EXPECT_NEAR(a.deg, o.deg, 1.01e-4) << k << ": " << live[k] << " vs " << offline[k];
            EXPECT_EQ(a.flags, o.flags) << k;
            if (lost.count(k)) EXPECT_TRUE(a.flags & kFlagLostPacket) << k;
        }
    }
    EXPECT_EQ(parse_row(live.back()).flags, kFlagBadValue);

    // A gap longer than --max-gap restarts the estimator: no lines in the gap, flagged after it.
    in = std::string(kStreamCsvHeader) + "\n";
    for (std::size_t k = 0; k < seg.size(); ++k) {
        if (k < 200 || k >= 300) in += csv_line(seg, k);
    }
    in += csv_line(seg, 300);  // a duplicate time: bad, not fatal
    r = cli("stream --calibration " + p("c.json"), in);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto restarted = stream_rows(r);
    ASSERT_EQ(restarted.size(), seg.size() - 100 + 1);
    EXPECT_EQ(parse_row(restarted[200]).flags & kFlagLostPacket, kFlagLostPacket);
    EXPECT_NEAR(parse_row(restarted[200]).t, seg.time_s(300), 1e-9);
    EXPECT_NE(r.err.find("1 restart(s)"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("time_s not increasing"), std::string::npos) << r.err;

    // Nothing but garbage, and nothing at all: still exit 0.
    r = cli("stream --calibration " + p("c.json"), "a,b,c\n1,2\n\xff\xfe\n");
    EXPECT_EQ(r.status, 0) << r.err;
    r = cli("stream --calibration " + p("c.json"), "");
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.out, std::string(kStreamOutputHeader) + "\n");
}

// ---- Interleaved station format ------------------------------------------------------------------

std::string packet_line(const std::string& id, std::int64_t counter, const ImuRecording& rec, std::size_t i) {
    const auto& a = rec.acc_m_s2[i];
    const auto& g = rec.gyr_rad_s[i];
    return fmt::format("{},{},{},{},{},{},{},{}\n", id, counter % 65536, a.x(), a.y(), a.z(), g.x(), g.y(), g.z());
}

TEST_F(Stream, InterleavedWithLostPacketsEqualsOffline) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Random, 3));
    // 2 % packet loss of each sensor; a seed where both sensors have the first packet.
    SimConfig c = sim_config(SimMotion::Walking, 10.0, SimMounting::Random, 3, 1);
    c.packet_loss = 0.02;
    SimResult walk;
    for (std::uint64_t seed = 1;; ++seed) {
        c.noise_seed = seed;
        walk = simulate(c);
        if (walk.thigh.counter.front() == walk.shank.counter.front() &&
            walk.thigh.counter.back() == walk.shank.counter.back())
            break;
    }
    write_simulation(walk, p("walk"));
    auto r = offline_angles("walk");
    ASSERT_EQ(r.status, 0) << r.err << r.out;
    const auto offline = offline_rows(p("angles.csv"));

    // As a station delivers them: by counter, the two sensors in either order, one line three
    // packets late (within the window), counters wrapping 65535 -> 0 (the simulator starts at 65000).
    const ImuRecording th = read_xsens_text(p("walk_thigh.txt")), sh = read_xsens_text(p("walk_shank.txt"));
    std::map<std::int64_t, std::pair<int, int>> by_counter;
    for (std::size_t i = 0; i < th.size(); ++i) by_counter[th.counter[i]].first = static_cast<int>(i) + 1;
    for (std::size_t i = 0; i < sh.size(); ++i) by_counter[sh.counter[i]].second = static_cast<int>(i) + 1;
    std::vector<std::string> lines = {"sensor,packet_counter,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n"};
    int lost_thigh = 0, lost_shank = 0;
    for (const auto& [ctr, idx] : by_counter) {
        std::vector<std::string> pair;
        if (idx.first) pair.push_back(packet_line(walk.thigh.device_id, ctr, th, static_cast<std::size_t>(idx.first - 1)));
        else ++lost_thigh;
        if (idx.second) pair.push_back(packet_line(walk.shank.device_id, ctr, sh, static_cast<std::size_t>(idx.second - 1)));
        else ++lost_shank;
        if (ctr % 7 == 3) std::reverse(pair.begin(), pair.end());
        lines.insert(lines.end(), pair.begin(), pair.end());
    }
    ASSERT_GT(lost_thigh, 3);
    ASSERT_GT(lost_shank, 3);
    std::swap(lines[401], lines[407]);  // late by three packets: inside the default window of 8
    std::string in;
    for (const auto& l : lines) in += l;
    // The station labels packets with the devices' own ids: the calibration's (a calibration of
    // other devices is refused).
    r = cli("stream --format xsens-interleaved --thigh-id " + walk.thigh.device_id + " --shank-id " + walk.shank.device_id +
                " --calibration " + p("c.json"),
            in);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto live = stream_rows(r);
    ASSERT_GE(live.size(), offline.size());
    std::size_t flagged = 0;
    for (std::size_t k = 0; k < offline.size(); ++k) {
        const Row a = parse_row(live[k]), o = parse_row(offline[k]);
        ASSERT_NEAR(a.t, o.t, 1e-9) << k;
        ASSERT_NEAR(a.deg, o.deg, 1.01e-4) << k << ": " << live[k] << " vs " << offline[k];
        ASSERT_EQ(a.flags, o.flags) << k;
        flagged += (a.flags & kFlagLostPacket) ? 1 : 0;
    }
    EXPECT_GE(flagged, static_cast<std::size_t>(std::max(lost_thigh, lost_shank)));

    // Sensors by index, thigh and shank ids from the calibration's sources... here by index 0/1,
    // with a line far too late (dropped, flagged on the next sample) and a garbage line.
    in.clear();
    for (std::size_t i = 1; i < lines.size(); ++i) {
        std::string l = lines[i];
        l.replace(0, 8, l.rfind(walk.thigh.device_id, 0) == 0 ? "0" : "1");
        in += l;
        if (i == 600) in += lines[100].replace(0, 8, "0");  // ~250 packets late
        if (i == 700) in += "1,12,not,a,number,,,\n";
    }
    r = cli("stream --format xsens-interleaved --calibration " + p("c.json"), in);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("older than the reorder window"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("2 bad line(s)"), std::string::npos) << r.err;
    const auto live2 = stream_rows(r);
    ASSERT_EQ(live2.size(), live.size());
    std::size_t bad_flagged = 0;
    for (const auto& l : live2) bad_flagged += (parse_row(l).flags & kFlagBadValue) ? 1 : 0;
    EXPECT_EQ(bad_flagged, 2u);
}

TEST(StreamUnit, InterleavedOneSensorSilentRestartsAndNeverCrashes) {
    struct Count : StreamSink {
        int samples = 0, restarts = 0, lost = 0;
        void sample(const GridSample& s) override {
            ++samples;
            restarts += s.restart;
            lost += (s.flags & kFlagLostPacket) ? 1 : 0;
        }
        void carried(double, std::uint8_t) override {}
    } sink;
    StreamOptions so;
    so.rate_hz = 100;
    InterleavedStreamAssembler as(so, {}, sink);
    const std::string v = fmt::format(",0,0,{},0,0,0", kNominalGravity_m_s2);  // at rest: gravity only
    for (int c = 65500; c < 65500 + 400; ++c) {
        as.push_line(fmt::format("thigh,{}{}", c % 65536, v));
        if (c < 65600 || c >= 65700) as.push_line(fmt::format("shank,{}{}", c % 65536, v));  // 1 s silent
    }
    as.finish();
    EXPECT_EQ(sink.restarts, 2);  // the start, and after the outage
    // The outage is not bridged and not output at all: as align() offline, the segment ends on
    // the last sample both sensors delivered (the first 0.25 s of it were once output as the
    // shank's held last values, which no later packet confirmed).
    EXPECT_EQ(sink.lost, 0);
    EXPECT_EQ(sink.samples, 400 - 100);
    EXPECT_EQ(as.counts().bad_lines, 0u);
    // The whole station silent for 10 s (counter jump), then back: a restart, no bridging.
    as.push_line(fmt::format("thigh,{}{}", (65500 + 1400) % 65536, v));
    as.push_line(fmt::format("shank,{}{}", (65500 + 1400) % 65536, v));
    as.finish();
    EXPECT_EQ(sink.restarts, 3);
    EXPECT_EQ(sink.samples, 400 - 100 + 1);
}

// ---- The repair rule: per component, live as offline ----------------------------------------------

// Captures every grid sample an assembler hands out.
struct Capture : StreamSink {
    std::vector<GridSample> samples;
    void sample(const GridSample& s) override { samples.push_back(s); }
    void carried(double, std::uint8_t) override {}
};

// One corrupted component of one sensor (NaN once, a value beyond any sensor's range once, Inf over
// 5 samples): the other components are measurements and are kept exactly, offline and live in both
// formats; the corrupted one is interpolated between its own neighbours. (Before, the live paths
// replaced the whole line / packet by interpolation.)
TEST(StreamUnit, OneBadComponentKeepsTheOthersExactlyLiveAsOffline) {
    const SimResult walk = simulate(sim_config(SimMotion::Walking, 6.0, SimMounting::Random, 2, 7));
    const ImuRecording& th = walk.thigh;
    const ImuRecording& sh = walk.shank;
    ASSERT_EQ(th.counter, sh.counter);
    const AlignedSegment truth = align(th, sh).front();
    ASSERT_EQ(truth.size(), th.size());
    const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
    ImuRecording th2 = th, sh2 = sh;  // as the file readers give them: impossible values are NaN
    th2.gyr_rad_s[200].y() = nan;
    sh2.acc_m_s2[300].z() = nan;      // live: 1e5 m/s^2, beyond any sensor's range
    for (std::size_t k = 400; k < 405; ++k) th2.acc_m_s2[k].x() = inf;
    const AlignedSegment offline = align(th2, sh2).front();
    ASSERT_EQ(offline.size(), truth.size());

    // Offline against the truth: every good component exact, the bad one linear between its own
    // neighbours (the same expression), the sample flagged.
    auto lerp = [](double y0, double y1, double j, double span) { return y0 + (y1 - y0) * j / span; };
    for (std::size_t k = 0; k < truth.size(); ++k) {
        const bool g200 = k == 200, a300 = k == 300, a400 = k >= 400 && k < 405;
        EXPECT_EQ(offline.flags[k], (g200 || a300 || a400) ? kFlagBadValue : 0) << k;
        for (int d = 0; d < 3; ++d) {
            if (!(g200 && d == 1)) ASSERT_EQ(offline.thigh_gyr_rad_s[k][d], truth.thigh_gyr_rad_s[k][d]) << k;
            if (!(a300 && d == 2)) ASSERT_EQ(offline.shank_acc_m_s2[k][d], truth.shank_acc_m_s2[k][d]) << k;
            if (!(a400 && d == 0)) ASSERT_EQ(offline.thigh_acc_m_s2[k][d], truth.thigh_acc_m_s2[k][d]) << k;
            ASSERT_EQ(offline.shank_gyr_rad_s[k][d], truth.shank_gyr_rad_s[k][d]) << k;
        }
    }
    EXPECT_EQ(offline.thigh_gyr_rad_s[200].y(), lerp(truth.thigh_gyr_rad_s[199].y(), truth.thigh_gyr_rad_s[201].y(), 1, 2));
    EXPECT_EQ(offline.shank_acc_m_s2[300].z(), lerp(truth.shank_acc_m_s2[299].z(), truth.shank_acc_m_s2[301].z(), 1, 2));
    for (std::size_t k = 400; k < 405; ++k)
        EXPECT_EQ(offline.thigh_acc_m_s2[k].x(),
                  lerp(truth.thigh_acc_m_s2[399].x(), truth.thigh_acc_m_s2[405].x(), static_cast<double>(k - 399), 6));

    // Live, both formats, the same values to the last bit.
    ImuRecording sh_live = sh2;
    sh_live.acc_m_s2[300].z() = 1e5;
    StreamOptions so;
    so.rate_hz = truth.rate_hz;
    Capture csv, il;
    CsvStreamAssembler ca(so, csv);
    InterleavedStreamAssembler ia(so, {}, il);
    for (std::size_t k = 0; k < truth.size(); ++k) {
        ca.push_line(csv_line(truth.time_s(k), th2.acc_m_s2[k], th2.gyr_rad_s[k], sh_live.acc_m_s2[k],
                              sh_live.gyr_rad_s[k]));
        ia.push_line(packet_line("thigh", th.counter[k], th2, k));
        ia.push_line(packet_line("shank", sh.counter[k], sh_live, k));
    }
    ca.finish();
    ia.finish();
    EXPECT_EQ(ca.counts().bad_lines, 7u);
    EXPECT_EQ(ia.counts().bad_lines, 7u);
    for (const Capture* cap : {&csv, &il}) {
        ASSERT_EQ(cap->samples.size(), offline.size());
        for (std::size_t k = 0; k < offline.size(); ++k) {
            const GridSample& g = cap->samples[k];
            ASSERT_EQ(g.thigh_acc_m_s2, offline.thigh_acc_m_s2[k]) << k;
            ASSERT_EQ(g.thigh_gyr_rad_s, offline.thigh_gyr_rad_s[k]) << k;
            ASSERT_EQ(g.shank_acc_m_s2, offline.shank_acc_m_s2[k]) << k;
            ASSERT_EQ(g.shank_gyr_rad_s, offline.shank_gyr_rad_s[k]) << k;
            ASSERT_EQ(g.flags, offline.flags[k]) << k;
        }
    }
}

// ---- Calibration from the start of the stream -----------------------------------------------------

TEST_F(Stream, CalibrateSecondsThenWalkWithinOneDegree) {
    const SimResult cal = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 21, 7));
    const SimResult walk = simulate(sim_config(SimMotion::Walking, 20.0, SimMounting::Random, 21, 8));
    const auto cs = aligned(cal), ws = aligned(walk);
    ASSERT_GE(cs.size(), 2000u);
    const double walk_t0 = cs.time_s(cs.size() - 1) + 0.01;
    std::string in;
    for (std::size_t k = 0; k < cs.size(); ++k) in += csv_line(cs, k);
    for (std::size_t k = 0; k < ws.size(); ++k) {
        in += csv_line(walk_t0 + ws.time_s(k), ws.thigh_acc_m_s2[k], ws.thigh_gyr_rad_s[k], ws.shank_acc_m_s2[k],
                       ws.shank_gyr_rad_s[k]);
    }
    auto r = cli("stream --calibrate-seconds 20 --rate 100 --save-calibration " + p("c.json"), in);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(p("c.json")));
    const Calibration saved = load_calibration(p("c.json"));
    EXPECT_LT(axis_error_deg(saved.j_thigh, walk.truth.j_thigh), 3.0);
    const auto live = stream_rows(r);
    ASSERT_EQ(live.size(), cs.size() + ws.size());  // the calibration samples are output too
    double se = 0;
    int n = 0;
    for (std::size_t k = 0; k < ws.size(); ++k) {
        const Row a = parse_row(live[cs.size() + k]);
        if (ws.time_s(k) < 3.0) continue;  // after the junction of the two recordings
        const auto idx = static_cast<std::size_t>(std::llround(ws.time_s(k) * 100));
        const double e = a.deg - walk.truth.knee_flexion_rad[idx] * kDegPerRad;
        se += e * e;
        ++n;
    }
    EXPECT_GT(n, 1500);
    EXPECT_LT(std::sqrt(se / n), 1.0);

    // Too little motion to calibrate (2 s of standing): refused with the one-line error, exit 1.
    r = cli("stream --calibrate-seconds 2 --rate 100", in);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("kneeimu: error:"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    // Options that do not go together.
    EXPECT_NE(cli("stream --rate 100", in).status, 0);
    EXPECT_NE(cli("stream --calibrate-seconds 5", in).status, 0);  // no rate
}

// ---- Gait events online ----------------------------------------------------------------------------

TEST_F(Stream, EventsOptionPrintsHeelStrikesNearTheTruth) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const SimResult walk = simulate(sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 1, 6));
    const auto seg = aligned(walk);
    auto r = cli("stream --events --calibration " + p("c.json"), csv_of(seg));
    ASSERT_EQ(r.status, 0) << r.err;
    std::vector<double> hs;
    std::vector<std::string> live_events;
    std::size_t rows = 0, to = 0;
    for (const auto& l : split_lines(r.out)) {
        if (l.rfind("#event,", 0) == 0) live_events.push_back(l);
        if (l.rfind("#event,heel_strike,", 0) == 0) hs.push_back(std::stod(l.substr(19)));
        else if (l.rfind("#event,toe_off,", 0) == 0) ++to;
        else if (l[0] != '#') ++rows;
    }
    EXPECT_EQ(rows, seg.size() + 1);  // the angle lines are all there, header included
    EXPECT_GT(hs.size(), 8u);
    EXPECT_GT(to, 8u);
    // The same events as the gait stage's batch path on the offline angles (online polarity).
    GaitParams gp;
    gp.polarity = SwingPolarity::Positive;
    std::vector<std::string> batch_events;
    for (const auto& e : detect_gait_events(gait_input(seg, estimate_angles(seg, load_calibration(p("c.json")))), gp)) {
        if (e.type != GaitEventType::MidSwing) batch_events.push_back(fmt::format("#event,{},{:.4f}", to_string(e.type), e.time_s));
    }
    EXPECT_EQ(live_events, batch_events);
    // And mostly at the simulated heel strikes.
    std::size_t near = 0;
    for (double t : hs) {
        double best = 1e9;
        for (double h : walk.truth.heel_strike_s) best = std::min(best, std::abs(h - t));
        near += best < 0.1 ? 1 : 0;
    }
    EXPECT_GE(near, hs.size() - 1);
}

// ---- SIGTERM ------------------------------------------------------------------------------------

TEST_F(Stream, SigtermEndsCleanlyWithExitZero) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 5.0, SimMounting::Upright, 1, 4)));
    int to_child[2];
    ASSERT_EQ(::pipe(to_child), 0);
    const std::string out_path = p("live.txt");
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::dup2(to_child[0], STDIN_FILENO);
        ::close(to_child[0]);
        ::close(to_child[1]);
        const int fd = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(fd, STDOUT_FILENO);
        const int dn = ::open("/dev/null", O_WRONLY);
        ::dup2(dn, STDERR_FILENO);
        const std::string cal = p("c.json");
        ::execl(KNEEIMU_CLI, KNEEIMU_CLI, "stream", "--calibration", cal.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    ::close(to_child[0]);
    std::string in;
    for (std::size_t k = 0; k < 200; ++k) in += csv_line(seg, k);
    ASSERT_EQ(::write(to_child[1], in.data(), in.size()), static_cast<ssize_t>(in.size()));
    // Live: the 200 lines are out while stdin is still open.
    std::size_t n = 0;
    for (int i = 0; i < 500 && n < 201; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        n = split_lines(slurp(out_path)).size();
    }
    EXPECT_EQ(n, 201u);
    ASSERT_EQ(::kill(pid, SIGTERM), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ::close(to_child[1]);
    ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    EXPECT_EQ(WEXITSTATUS(status), 0);
    EXPECT_EQ(split_lines(slurp(out_path)).size(), 201u);
}

// ---- Parsers ------------------------------------------------------------------------------------

TEST(StreamUnit, CsvParser) {
    StreamCsvSample s;
    EXPECT_EQ(parse_stream_csv("0.01,1,2,3,4,5,6,7,8,9,10,11,12\r", s), LineStatus::Ok);
    EXPECT_EQ(s.time_s, 0.01);
    EXPECT_EQ(s.shank_gyr_rad_s, Eigen::Vector3d(10, 11, 12));
    EXPECT_EQ(parse_stream_csv(" 1 , +1,2e0,-3,4,5,6,7,8,9,10,11,.5", s), LineStatus::Ok);
    EXPECT_EQ(s.thigh_acc_m_s2, Eigen::Vector3d(1, 2, -3));
    EXPECT_EQ(s.shank_gyr_rad_s.z(), 0.5);
    EXPECT_EQ(parse_stream_csv("", s), LineStatus::Skip);
    EXPECT_EQ(parse_stream_csv("# comment", s), LineStatus::Skip);
    EXPECT_EQ(parse_stream_csv(kStreamCsvHeader, s), LineStatus::Skip);
    EXPECT_EQ(parse_stream_csv("2.5,1,2,3", s), LineStatus::FieldCount);
    EXPECT_EQ(s.time_s, 2.5);
    EXPECT_EQ(parse_stream_csv("1,1,2,3,4,5,6,7,8,9,10,11,12,13", s), LineStatus::FieldCount);
    EXPECT_EQ(parse_stream_csv("1,1,2,3,4,5,6,7,8,9,10,11,", s), LineStatus::NotANumber);
    EXPECT_EQ(parse_stream_csv("1,1,2,3,4,5,6,7,8,9,10,11,1,2", s), LineStatus::FieldCount);
    EXPECT_EQ(parse_stream_csv("1,1,2,3,4,5,6,7,8,9,10,11,9,81", s), LineStatus::FieldCount);
    EXPECT_EQ(parse_stream_csv("1,1,2,3,4,5,6,7,8,9,10,11,12x", s), LineStatus::NotANumber);
    EXPECT_EQ(parse_stream_csv("1,NaN,2,3,4,5,6,7,8,9,10,11,12", s), LineStatus::NonFinite);
    EXPECT_EQ(parse_stream_csv("1,1,2,3,4,5,6,7,8,9,10,11,-inf", s), LineStatus::NonFinite);
    EXPECT_EQ(parse_stream_csv("1,1,2,3,4,5,6,7,8,9,10,11,1e999", s), LineStatus::NonFinite);
    SensorPacket pk;
    EXPECT_EQ(parse_interleaved_line("00B40C45,65535,1,2,3,4,5,6", pk), LineStatus::Ok);
    EXPECT_EQ(pk.sensor, "00B40C45");
    EXPECT_EQ(pk.counter, 65535);
    EXPECT_EQ(pk.gyr_rad_s, Eigen::Vector3d(4, 5, 6));
    EXPECT_EQ(parse_interleaved_line("0,65536,1,2,3,4,5,6", pk), LineStatus::BadCounter);
    EXPECT_EQ(parse_interleaved_line("0,-1,1,2,3,4,5,6", pk), LineStatus::BadCounter);
    EXPECT_EQ(parse_interleaved_line("0,1,1,2,3,4,5", pk), LineStatus::FieldCount);
    EXPECT_EQ(parse_interleaved_line("sensor,packet_counter,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z", pk),
              LineStatus::Skip);
    EXPECT_EQ(sensor_ids_from_sources({"/a/S02-000_00B40C45.txt", "/a/S02-000_00B40C44.txt"}).shank, "00B40C44");
}

TEST(StreamUnit, LineSplitterCutsOverlongLines) {
    LineSplitter sp(32);
    const std::string data = "short\n" + std::string(100, 'x') + "\nnext\nlast";
    std::size_t off = 0;
    std::vector<std::string> got;
    bool cut = false;
    while (off < data.size()) {
        const std::size_t n = std::min(sp.write_space(), data.size() - off);
        std::memcpy(sp.write_ptr(), data.data() + off, n);
        sp.commit(n);
        off += n;
        std::string_view l;
        while (sp.next(l)) {
            got.emplace_back(l);
            cut = cut || sp.truncated();
        }
    }
    std::string_view l;
    while (sp.next(l, true)) got.emplace_back(l);
    ASSERT_EQ(got.size(), 4u);
    EXPECT_EQ(got[0], "short");
    EXPECT_EQ(got[1].size(), 32u);
    EXPECT_TRUE(cut);
    EXPECT_EQ(got[2], "next");
    EXPECT_EQ(got[3], "last");
}

// ---- No allocation per sample ----------------------------------------------------------------------

TEST(StreamUnit, NoAllocationPerSample) {
    const Calibration cal = sim_calibration(SimMounting::Random, 3);
    SimConfig c = sim_config(SimMotion::Walking, 20.0, SimMounting::Random, 3, 5);
    c.packet_loss = 0.02;
    const SimResult walk = simulate(c);
    const auto seg = aligned(walk);
    // Lines prepared first (their strings are the input, not the per-sample work).
    std::vector<std::string> csv;
    for (std::size_t k = 0; k < seg.size(); ++k) {
        if (k % 97 == 5) continue;  // lost samples: bridged
        csv.push_back(k % 89 == 7 ? std::string("1.0,bad") : csv_line(seg, k));
    }
    std::vector<std::pair<std::int64_t, std::string>> by_counter;
    for (std::size_t k = 0; k < walk.thigh.size(); ++k)
        by_counter.emplace_back(walk.thigh.counter[k], packet_line("thigh", walk.thigh.counter[k], walk.thigh, k));
    for (std::size_t k = 0; k < walk.shank.size(); ++k)
        by_counter.emplace_back(walk.shank.counter[k], packet_line("shank", walk.shank.counter[k], walk.shank, k));
    std::stable_sort(by_counter.begin(), by_counter.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::string> il;
    for (auto& [c, l] : by_counter) il.push_back(std::move(l));

    std::string out;
    out.reserve(1 << 16);
    StreamAngleWriter writer(cal, seg.rate_hz, {}, out);
    StreamOptions so;
    so.rate_hz = seg.rate_hz;
    CsvStreamAssembler as(so, writer);
    InterleavedStreamAssembler ias(so, {}, writer);
    KneeAngleEstimator est(cal, seg.rate_hz);
    LineSplitter sp;
    double sink = 0;

    g_allocs = 0;
    g_count_allocs = true;
    for (std::size_t k = 0; k < seg.size(); ++k) {
        sink += est.update(seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k],
                           seg.shank_gyr_rad_s[k], seg.flags[k]).fused_rad;
    }
    const long update_allocs = g_allocs.exchange(0);
    for (const auto& l : csv) {
        as.push_line(l);
        if (out.size() > 60000) out.clear();
    }
    const long csv_allocs = g_allocs.exchange(0);
    for (const auto& l : il) {
        ias.push_line(l);
        if (out.size() > 60000) out.clear();
    }
    ias.finish();
    const long il_allocs = g_allocs.exchange(0);
    for (const auto& l : csv) {
        std::memcpy(sp.write_ptr(), l.data(), l.size());
        sp.write_ptr()[l.size()] = '\n';
        sp.commit(l.size() + 1);
        std::string_view v;
        while (sp.next(v)) sink += static_cast<double>(v.size());
    }
    const long split_allocs = g_allocs.exchange(0);
    g_count_allocs = false;

    EXPECT_EQ(update_allocs, 0) << "KneeAngleEstimator::update allocates";
    EXPECT_EQ(csv_allocs, 0) << "CSV parse + assemble + update + format allocates";
    EXPECT_EQ(il_allocs, 0) << "interleaved parse + pair + update + format allocates";
    EXPECT_EQ(split_allocs, 0);
    EXPECT_GT(as.counts().bridged, 10u);
    EXPECT_GT(ias.counts().bridged, 10u);
    EXPECT_GT(as.counts().bad_lines, 10u);
    EXPECT_TRUE(std::isfinite(sink));
}

// ---- Issue 18 / 15: bounds and messages ----------------------------------------------------------

// Every numeric option in its documented range, refused in one line naming it (was bad_alloc,
// vector::reserve, an estimator restarted on every sample, "input ended after 1 sample(s)").
TEST_F(Stream, NumericOptionsOutsideTheirRangeAreRefusedNamingTheOption) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 3.0, SimMounting::Upright, 1, 4)));
    const std::string in = csv_of(seg);
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"--calibrate-seconds 1e9 --rate 1000", "--calibrate-seconds"},
        {"--calibrate-seconds 1e-9 --rate 100", "--calibrate-seconds"},
        {"--calibrate-seconds 600 --rate 10000", "--calibrate-seconds"},  // 6e6 samples to buffer
        {"--calibration C --rate 1e300", "--rate"},
        {"--calibration C --rate 0.001", "--rate"},
        {"--calibration C --max-gap 1e17", "--max-gap"},
        {"--calibration C --max-gap=-1", "--max-gap"},
        {"--calibration C --time-constant 1e300", "--time-constant"},
        {"--calibration C --window 100000", "--window"},
    };
    for (auto [args, option] : cases) {
        if (const auto pos = args.find("--calibration C "); pos != std::string::npos) args.replace(pos + 14, 1, p("c.json"));
        const auto r = cli("stream " + args, in);
        EXPECT_EQ(r.status, 2) << args << ": " << r.err;  // a command-line error (was 1, a data error's)
        EXPECT_EQ(r.err.rfind("kneeimu: error: " + option + ":", 0), 0u) << args << ": " << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
        EXPECT_EQ(r.out, "") << args;
    }
}

// A calibration whose rate_hz is absurd is not used as the stream's rate (1e9 Hz made 10^7
// samples from 3 lines).
TEST_F(Stream, AbsurdCalibrationRateIsRefused) {
    Calibration c = sim_calibration(SimMounting::Upright, 1);
    c.rate_hz = 1e9;
    save_calibration(p("c.json"), c);
    std::string in = std::string(kStreamCsvHeader) + "\n";
    for (const char* t : {"0", "0.01", "0.02"}) in += fmt::format("{},0,0,{},0,0,0,0,0,{},0,0,0\n", t, kNominalGravity_m_s2, kNominalGravity_m_s2);
    const auto r = cli("stream --calibration " + p("c.json"), in);
    EXPECT_EQ(r.status, 1) << r.err;
    // Refused where the file is read (load_calibration's plausible range), naming the file and field.
    EXPECT_NE(r.err.find("c.json: field 'rate_hz' is 1000000000"), std::string::npos) << r.err;
    EXPECT_LT(r.out.size(), 100u);
}

// Bad lines before the calibration are counted, not kept: a flood of them allocates nothing.
TEST(StreamUnit, CalibratorKeepsNoBadLines) {
    std::string out;
    StreamCalibrator cal(20.0, 100.0, CalibrationOptions{}, KneeAngleParams{}, out);
    g_allocs = 0;
    g_count_allocs = true;
    for (int i = 0; i < 200000; ++i) cal.carried(i * 0.01, kFlagBadValue);
    g_count_allocs = false;
    EXPECT_EQ(g_allocs.load(), 0);
    EXPECT_EQ(cal.buffered(), 0u);
    EXPECT_EQ(cal.needed(), 2000u);
}

// One glitched time is one bad line; the stream goes on as without it (it froze every later line).
TEST_F(Stream, IsolatedGlitchedTimeIsOneBadLine) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 5.0, SimMounting::Upright, 1, 4)));
    std::string clean = std::string(kStreamCsvHeader) + "\n", glitched = clean;
    for (std::size_t k = 0; k < seg.size(); ++k) {
        clean += csv_line(seg, k);
        if (k == 200) {
            std::string l = csv_line(seg, k);
            glitched += "100000.99" + l.substr(l.find(','));
        } else {
            glitched += csv_line(seg, k);
        }
    }
    const auto a = cli("stream --calibration " + p("c.json"), clean);
    const auto b = cli("stream --calibration " + p("c.json"), glitched);
    ASSERT_EQ(a.status, 0) << a.err;
    ASSERT_EQ(b.status, 0) << b.err;
    const auto ra = stream_rows(a), rb = stream_rows(b);
    ASSERT_EQ(rb.size(), ra.size());
    int bad = 0;
    for (std::size_t k = 0; k < ra.size(); ++k) {
        const Row x = parse_row(ra[k]), y = parse_row(rb[k]);
        EXPECT_NEAR(y.t, x.t, 1e-9) << k;
        if (y.flags & kFlagBadValue) {
            ++bad;
            EXPECT_EQ(k, 200u);
            continue;
        }
        EXPECT_NEAR(y.deg, x.deg, 0.05) << k << ": " << rb[k] << " vs " << ra[k];
    }
    EXPECT_EQ(bad, 1);
    EXPECT_NE(b.err.find("<stdin>:202: time_s jumps ahead"), std::string::npos) << b.err;
    EXPECT_NE(b.err.find("1 bad line(s), 0 restart(s)"), std::string::npos) << b.err;

    // A real jump of the clock (two lines agree on it) is a restart, as before.
    std::string jumped = std::string(kStreamCsvHeader) + "\n";
    for (std::size_t k = 0; k < seg.size(); ++k) {
        const double t = seg.time_s(k) + (k >= 200 ? 1000.0 : 0.0);
        jumped += csv_line(t, seg.thigh_acc_m_s2[k], seg.thigh_gyr_rad_s[k], seg.shank_acc_m_s2[k], seg.shank_gyr_rad_s[k]);
    }
    const auto c = cli("stream --calibration " + p("c.json"), jumped);
    ASSERT_EQ(c.status, 0) << c.err;
    EXPECT_EQ(stream_rows(c).size(), seg.size());
    EXPECT_NE(c.err.find("0 bad line(s), 1 restart(s)"), std::string::npos) << c.err;
}

// Times of 1e200 are bad lines; every output line is whole, with its newline (lines were cut at
// 128 bytes).
TEST_F(Stream, HugeTimesAndValuesAreBadLinesAndLinesStayWhole) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 3.0, SimMounting::Upright, 1, 4)));
    std::string in = std::string(kStreamCsvHeader) + "\n";
    for (std::size_t k = 0; k < seg.size(); ++k) {
        std::string l = csv_line(seg, k);
        if (k == 100) l = "1e200" + l.substr(l.find(','));
        if (k == 150) l = "-1e300" + l.substr(l.find(','));
        if (k == 180) l = l.substr(0, l.rfind(',')) + ",1e308\n";  // a gyroscope value no sensor gives
        in += l;
    }
    const auto r = cli("stream --calibration " + p("c.json"), in);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.out.back(), '\n');
    const auto rows = stream_rows(r);
    ASSERT_EQ(rows.size(), seg.size());
    for (std::size_t k = 0; k < rows.size(); ++k) {
        EXPECT_LT(rows[k].size(), 40u) << k;
        EXPECT_EQ(rows[k].find("inf"), std::string::npos) << k;
        const Row x = parse_row(rows[k]);
        EXPECT_NEAR(x.t, seg.time_s(k), 1e-9) << k;
        EXPECT_EQ((x.flags & kFlagBadValue) != 0, k == 100 || k == 150 || k == 180) << k << ": " << rows[k];
    }
    EXPECT_NE(r.err.find("value beyond any sensor's range"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("3 bad line(s)"), std::string::npos) << r.err;
}

// --rate 50 on a 100 Hz stream: said as such, exit 1 (was "time_s not increasing: flagged" on
// half the lines and exit 0).
TEST_F(Stream, TimesDisagreeingWithTheRateAreNamed) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 3.0, SimMounting::Upright, 1, 4)));
    for (const char* rate : {"50", "200"}) {
        const auto r = cli(std::string("stream --calibration ") + p("c.json") + " --rate " + rate, csv_of(seg));
        EXPECT_EQ(r.status, 1) << rate << ": " << r.err;
        EXPECT_NE(r.err.find("the times disagree with the sample rate"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("about 100 Hz"), std::string::npos) << r.err;
        EXPECT_EQ(r.err.find("not increasing"), std::string::npos) << r.err;
    }
}

// An Xsens text export piped in: both field counts, and what to do instead.
TEST_F(Stream, XsensTextPipedInSaysWhatItIs) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const SimResult walk = simulate(sim_config(SimMotion::Walking, 2.0, SimMounting::Upright, 1, 4));
    write_xsens_text(p("walk.txt"), walk.thigh);
    const auto r = cli("stream --calibration " + p("c.json"), slurp(p("walk.txt")));
    EXPECT_NE(r.err.find("wrong number of fields (expected 13, got 1)"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("Xsens MT Manager text export"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("kneeimu angle"), std::string::npos) << r.err;
}

// CR-only line ends are line ends (were one "line too long (cut)").
TEST_F(Stream, CrOnlyLineEndsAreLines) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 3.0, SimMounting::Upright, 1, 4)));
    std::string lf = csv_of(seg), cr = lf, crlf;
    std::replace(cr.begin(), cr.end(), '\n', '\r');
    for (char ch : lf) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
    const auto a = cli("stream --calibration " + p("c.json"), lf);
    for (const std::string& in : {cr, crlf}) {
        const auto b = cli("stream --calibration " + p("c.json"), in);
        EXPECT_EQ(b.status, 0) << b.err;
        EXPECT_EQ(b.out, a.out);
        EXPECT_NE(b.err.find("0 bad line(s)"), std::string::npos) << b.err;
    }
    // A CR LF split across two reads of the splitter is one line end.
    LineSplitter sp(64);
    std::vector<std::string> got;
    for (const std::string part : {"a,1\r", "\nb,2\r", "c,3\n"}) {
        std::memcpy(sp.write_ptr(), part.data(), part.size());
        sp.commit(part.size());
        std::string_view l;
        while (sp.next(l)) got.emplace_back(l);
    }
    EXPECT_EQ(got, (std::vector<std::string>{"a,1", "b,2", "c,3"}));
}

// -o is the output, as in every other command; the calibration goes to --save-calibration; both
// are checked before the first input line.
TEST_F(Stream, OutputOptionAndEarlyChecks) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 3.0, SimMounting::Upright, 1, 4)));
    const auto a = cli("stream --calibration " + p("c.json"), csv_of(seg));
    auto r = cli("stream --calibration " + p("c.json") + " -o " + p("live.csv"), csv_of(seg));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(slurp(p("live.csv")), a.out);
    // -o with a .json name: the old meaning; refused with the new option named.
    r = cli("stream --calibrate-seconds 20 --rate 100 -o " + p("new.json"), csv_of(seg));
    EXPECT_EQ(r.status, 2);  // a command-line error
    EXPECT_NE(r.err.find("--save-calibration"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(p("new.json")));
    // A refused command leaves no (empty) output behind.
    r = cli("stream --calibrate-seconds 600 --rate 10000 -o " + p("none.csv"), csv_of(seg));
    EXPECT_EQ(r.status, 2) << r.err;  // a command-line error
    EXPECT_FALSE(fs::exists(p("none.csv")));
    // Unwritable outputs are reported at once: before any input is read (stdin never ends here).
    for (const std::string args : {"-o " + p("no/such/dir/live.csv"), "--save-calibration " + p("no/such/c.json")}) {
        // stdin never ends: without the early check this runs into the timeout.
        const auto e = run_shell(fmt::format("{} stream --calibrate-seconds 20 --rate 100 {} < /dev/zero > /dev/null",
                                             KNEEIMU_CLI, args),
                                 {.timeout_s = 20.0});
        EXPECT_EQ(e.status, 1) << args << ": " << e.err;  // kTimedOut: waited for input
        EXPECT_NE(e.err.find("no/such"), std::string::npos) << e.err;
    }
    // A write error other than a closed pipe is an error, not exit 0.
    write_file(p("stdin.txt"), csv_of(seg));
    const auto full = run_shell(
        fmt::format("{} stream --calibration '{}' < '{}' > /dev/full", KNEEIMU_CLI, p("c.json"), p("stdin.txt")));
    EXPECT_EQ(full.status, 1) << full.err;
    EXPECT_NE(full.err.find("write error"), std::string::npos) << full.err;
}

// --columns full writes angles.csv's columns: the same rows as `kneeimu angle`, and `kneeimu gait`
// reads them.
TEST_F(Stream, FullColumnsAreAnglesCsvAndGaitReadsThem) {
    save_calibration(p("c.json"), sim_calibration(SimMounting::Upright, 1));
    const SimResult walk = simulate(sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 1, 6));
    write_simulation(walk, p("walk"));
    auto r = offline_angles("walk");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto seg = align(read_xsens_text(p("walk_thigh.txt")), read_xsens_text(p("walk_shank.txt"))).front();
    r = cli("stream --columns full --calibration " + p("c.json") + " -o " + p("live.csv"), csv_of(seg));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto off = split_lines(slurp(p("angles.csv"))), live = split_lines(slurp(p("live.csv")));
    ASSERT_EQ(live.size(), off.size());
    EXPECT_EQ(live[0], off[0]);
    auto fields = [](const std::string& l) {
        std::vector<std::string> f;
        std::stringstream ss(l);
        for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
        if (!l.empty() && l.back() == ',') f.emplace_back();
        return f;
    };
    for (std::size_t k = 1; k < off.size(); ++k) {
        const auto a = fields(live[k]), b = fields(off[k]);
        ASSERT_EQ(a.size(), 6u) << live[k];
        ASSERT_EQ(b.size(), 6u) << off[k];
        for (std::size_t i = 1; i < 6; ++i) {
            if (b[i].empty()) {
                EXPECT_EQ(a[i], "") << k;
                continue;
            }
            EXPECT_NEAR(std::stod(a[i]), std::stod(b[i]), i == 4 ? 1.01e-3 : 1.01e-4) << k << " col " << i;
        }
    }
    r = cli("gait --angles " + p("live.csv") + " -o " + p("gait.json"));
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(p("gait.json")));
}

// SIGINT while --calibrate-seconds still buffers: no "99 samples out" when only the header was written.
TEST_F(Stream, SigintBeforeCalibrationSaysNothingWasWritten) {
    const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 3.0, SimMounting::Upright, 1, 4)));
    int to_child[2];
    ASSERT_EQ(::pipe(to_child), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    const std::string out_path = p("out.txt"), err_path = p("err.txt");
    if (pid == 0) {
        ::dup2(to_child[0], STDIN_FILENO);
        ::close(to_child[0]);
        ::close(to_child[1]);
        const int fd = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(fd, STDOUT_FILENO);
        const int fe = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(fe, STDERR_FILENO);
        ::execl(KNEEIMU_CLI, KNEEIMU_CLI, "stream", "--calibrate-seconds", "20", "--rate", "100",
                static_cast<char*>(nullptr));
        ::_exit(127);
    }
    ::close(to_child[0]);
    std::string in;
    for (std::size_t k = 0; k < 99; ++k) in += csv_line(seg, k);
    ASSERT_EQ(::write(to_child[1], in.data(), in.size()), static_cast<ssize_t>(in.size()));
    // Until the header is out (the input was read after it).
    for (int i = 0; i < 500 && slurp(out_path).empty(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ASSERT_EQ(::kill(pid, SIGINT), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ::close(to_child[1]);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
    const std::string err = slurp(err_path);
    EXPECT_EQ(slurp(out_path), std::string(kStreamOutputHeader) + "\n");
    EXPECT_NE(err.find("after 99 of the 2000 samples"), std::string::npos) << err;
    EXPECT_NE(err.find("no angle lines written"), std::string::npos) << err;
    EXPECT_EQ(err.find("samples out"), std::string::npos) << err;
}

}  // namespace
