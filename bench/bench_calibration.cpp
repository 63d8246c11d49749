// Calibration checks (issue 12): the distributions behind every refusal threshold of calibrate().
// Good cases (simulated calibration recordings and walks over mountings and seeds, the real walk
// in ../shared) and bad cases (thigh and shank swapped, a thigh that stays still, a rigid knee, a
// walk starting bent, a zero period inside the walk) are calibrated with force; for each check
// quantity the table gives its median, p95 and worst per class, so a threshold can be read off
// between them. Run: build/bench/bench_calibration [--cases N]  (README "What kneeimu checks").
// --dump FILE writes every case's calibration (axes, positions, zero, check quantities, verdict and
// reasons) at full precision; --compare FILE sets them against such a dump (a change to the fits
// must keep the answers: issue 16.3). --time N: calibrate() on 60 s at 100 Hz, N times, median.
// --roles N: RoleCheck's ratio over N grid cases (2 sensor models x 3 motions each), as calibrated
// and exchanged. --timing N: TimingCheck's ratio over the same trials, as recorded and offset.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <fstream>
#include <sstream>
#include <filesystem>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/role_check.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/timing_check.hpp"
#include "kneeimu/units.hpp"
#include "support/sim_cases.hpp"

using namespace kneeimu;

namespace {

struct Row {
    std::string cls;     // case class
    int index = 0;       // case number within the class (the grid's seed)
    bool bad = false;    // should be refused
    CalibrationQuality q;
    bool refused = false;
    std::string problems;
    double axis_err_deg = NAN;  // simulated: largest signed axis error against truth
    Calibration cal;
};

double pct(std::vector<double> v, double p) {
    std::erase_if(v, [](double x) { return std::isnan(x); });
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(std::lround(p * static_cast<double>(v.size() - 1)))];
}

using test::swapped;

Row run(const std::string& cls, bool bad, const AlignedSegment& seg, CalibrationOptions opt, const SimTruth* truth,
        bool swap_roles = false) {
    Row r;
    r.cls = cls;
    r.bad = bad;
    opt.force = true;
    try {
        const Calibration c = calibrate(seg, opt);
        r.cal = c;
        r.q = c.quality;
        r.refused = !c.quality.problems.empty();
        for (const auto& p : c.quality.problems) r.problems += p.substr(0, 40) + " | ";
        if (truth) {
            const Eigen::Vector3d jt = swap_roles ? truth->j_shank : truth->j_thigh;
            const Eigen::Vector3d js = swap_roles ? truth->j_thigh : truth->j_shank;
            auto err = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
                return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDegPerRad;
            };
            r.axis_err_deg = std::max(err(c.j_thigh, jt), err(c.j_shank, js));
        }
    } catch (const Error& e) {
        r.refused = true;
        r.problems = std::string("ERROR: ") + e.what();
        r.q.residual_ratio = NAN;
    }
    return r;
}

SimConfig cfg(SimMotion m, double s, SimMounting mount, std::uint64_t seed) {
    SimConfig c;
    c.motion = m;
    c.duration_s = s;
    c.mounting = mount;
    c.mounting_seed = seed;
    c.noise_seed = seed + 1000;
    return c;
}


// The numbers of a calibration that the fits decide, in a fixed order (dump and compare).
std::vector<double> numbers_of(const Row& r) {
    const Calibration& c = r.cal;
    const CalibrationQuality& q = r.q;
    return {c.j_thigh.x(), c.j_thigh.y(), c.j_thigh.z(), c.j_shank.x(), c.j_shank.y(), c.j_shank.z(),
            c.o_thigh_m.x(), c.o_thigh_m.y(), c.o_thigh_m.z(), c.o_shank_m.x(), c.o_shank_m.y(), c.o_shank_m.z(),
            c.zero_offset_rad, q.j_thigh_sd_deg, q.j_shank_sd_deg, q.o_thigh_sd_m, q.o_shank_sd_m,
            q.residual_ratio, q.split_axis_deg, q.split_position_m, q.sign_agreement, q.flexion_p02_deg,
            q.flexion_p98_deg, q.axis_rms_rad_s, q.position_rms_m_s2, q.hinge_tilt_deg};
}
const char* const kNumberNames[] = {"j_thigh", "", "", "j_shank", "", "", "o_thigh", "", "", "o_shank", "", "",
                                    "zero_offset_rad", "j_thigh_sd_deg", "j_shank_sd_deg", "o_thigh_sd_m",
                                    "o_shank_sd_m", "residual_ratio", "split_axis_deg", "split_position_m",
                                    "sign_agreement", "flexion_p02_deg", "flexion_p98_deg", "axis_rms_rad_s",
                                    "position_rms_m_s2", "hinge_tilt_deg"};

std::string key_of(const Row& r) { return fmt::format("{}#{}", r.cls, r.index); }

// The reasons without their figures: a changed figure in a reason is a number's change, a changed
// set of reasons a verdict's.
std::string reasons_of(const Row& r) {
    if (r.problems.rfind("ERROR: ", 0) == 0) return r.problems.substr(0, 60);
    std::string s;
    for (const auto& p : r.q.problems) s += p.substr(0, 20) + "|";
    return s;
}

void dump(const std::string& path, const std::vector<Row>& rows) {
    std::ofstream f(path);
    for (const auto& r : rows) {
        f << key_of(r) << '\t' << (r.refused ? 1 : 0) << '\t' << reasons_of(r);
        for (double x : numbers_of(r)) f << '\t' << fmt::format("{:.17g}", x);
        f << '\n';
    }
}

// Largest change per number over all cases, and every case whose verdict or reasons changed.
void compare(const std::string& path, const std::vector<Row>& rows) {
    std::map<std::string, std::pair<std::string, std::vector<double>>> old;  // key -> (verdict+reasons, numbers)
    std::ifstream f(path);
    for (std::string line; std::getline(f, line);) {
        std::istringstream ss(line);
        std::string key, refused, reasons, x;
        std::getline(ss, key, '\t');
        std::getline(ss, refused, '\t');
        std::getline(ss, reasons, '\t');
        std::vector<double> v;
        while (std::getline(ss, x, '\t')) v.push_back(std::stod(x));
        old[key] = {refused + reasons, v};
    }
    const std::size_t nn = std::size(kNumberNames);
    std::vector<double> worst(nn, 0.0);
    std::vector<std::string> worst_case(nn);
    double worst_axis_deg = 0, worst_pos_m = 0;
    int compared = 0, changed = 0;
    for (const auto& r : rows) {
        const auto it = old.find(key_of(r));
        if (it == old.end()) continue;
        ++compared;
        if (it->second.first != (r.refused ? "1" : "0") + reasons_of(r)) {
            ++changed;
            fmt::print("  verdict/reasons changed: {}\n    was {}\n    now {}{}\n", key_of(r), it->second.first,
                       r.refused ? "1" : "0", reasons_of(r));
        }
        const auto now = numbers_of(r);
        const auto& was = it->second.second;
        for (std::size_t i = 0; i < nn && i < was.size(); ++i) {
            const double d = std::isnan(now[i]) && std::isnan(was[i]) ? 0.0 : std::abs(now[i] - was[i]);
            if (!(d <= worst[i])) {
                worst[i] = d;
                worst_case[i] = key_of(r);
            }
        }
        const Eigen::Vector3d wj1(was[0], was[1], was[2]), wj2(was[3], was[4], was[5]);
        const Eigen::Vector3d wo1(was[6], was[7], was[8]), wo2(was[9], was[10], was[11]);
        auto ang = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
            return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDegPerRad;
        };
        worst_axis_deg = std::max({worst_axis_deg, ang(wj1, r.cal.j_thigh), ang(wj2, r.cal.j_shank)});
        worst_pos_m = std::max({worst_pos_m, (wo1 - r.cal.o_thigh_m).norm(), (wo2 - r.cal.o_shank_m).norm()});
    }
    fmt::print("\nAgainst {}: {} cases compared ({} in the dump), {} with a changed verdict or reasons.\n"
               "Largest axis change {:.3g} deg (signed: a flipped axis shows 180), position change {:.3g} mm.\n"
               "Largest change per number (case):\n",
               path, compared, old.size(), changed, worst_axis_deg, 1e3 * worst_pos_m);
    std::string name;
    for (std::size_t i = 0; i < nn; ++i) {
        if (*kNumberNames[i]) name = kNumberNames[i];
        fmt::print("  {:<18} {:.3g}  ({})\n", name + (i < 12 ? fmt::format("[{}]", i % 3) : ""), worst[i],
                   worst_case[i]);
    }
}

double thread_cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

// calibrate() on the 60 s calibration motion at 100 Hz (bench_speed's BM_Calibrate case), N times:
// wall time and this thread's CPU time (the latter holds on a busy machine).
void time_calibration(int n) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Calibration, 60.0, SimMounting::Random, 3, 1));
    const auto seg = align(sim.thigh, sim.shank).front();
    std::vector<double> wall, cpu;
    for (int i = 0; i < n; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        const double c0 = thread_cpu_ms();
        const Calibration c = calibrate(seg);
        cpu.push_back(thread_cpu_ms() - c0);
        wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        if (c.quality.samples_used == 0) fmt::print("?");
    }
    std::sort(wall.begin(), wall.end());
    std::sort(cpu.begin(), cpu.end());
    fmt::print("calibrate(), 60 s at 100 Hz ({} samples), {} runs: wall median {:.2f} ms (min {:.2f}), CPU median "
               "{:.2f} ms (min {:.2f})\n",
               seg.size(), n, wall[wall.size() / 2], wall.front(), cpu[cpu.size() / 2], cpu.front());
}

using test::offset;
using test::part;

// The trials RoleCheck and TimingCheck are judged on: walking, stairs and sit-to-stand over
// mountings, legs, rates and sensor models, each calibrated from its own mounting's calibration
// recording; and both pairs of ../shared's real walk, calibrated from the walk and from its start
// only. judge(class, case, segment, calibration).
template <class Judge>
void check_grid_trials(int cases, Judge&& judge) {
    const SimMounting mounts[] = {SimMounting::Upright, SimMounting::UpsideDown, SimMounting::Random};
    const SimMotion motions[] = {SimMotion::Walking, SimMotion::Stairs, SimMotion::SitToStand};
    const double rates[] = {60.0, 100.0, 200.0};
    for (int i = 0; i < cases; ++i) {
        const auto seed = static_cast<std::uint64_t>(i + 1);
        for (const bool realistic : {false, true}) {
            SimConfig c = realistic ? SimConfig::realistic() : SimConfig();
            c.mounting = mounts[i % 3];
            c.mounting_seed = seed;
            c.noise_seed = seed + 1000;
            c.side = i % 2 ? SimSide::Right : SimSide::Left;
            c.rate_hz = rates[(i / 3) % 3];
            c.motion = SimMotion::Calibration;
            c.duration_s = 20;
            const SimResult cs = simulate(c);
            Calibration cal;
            try {
                cal = calibrate(align(cs.thigh, cs.shank).front());
            } catch (const Error&) {
                continue;  // a refused calibration gives no angles
            }
            for (const SimMotion m : motions) {
                c.motion = m;
                c.duration_s = 30;
                const SimResult ts = simulate(c);
                judge(std::string(realistic ? "simulated, realistic" : "simulated"),
                      fmt::format("case {} motion {}", i, static_cast<int>(m)), align(ts.thigh, ts.shank).front(), cal);
            }
        }
    }
    const std::filesystem::path shared = KNEEIMU_SHARED_DIR "/data/neura-walk-left";
    if (!std::filesystem::exists(shared)) return;
    const auto f = [&](const char* id) { return (shared / fmt::format("S02-Trial-Walk-1-000_{}.txt", id)).string(); };
    for (const char* shank : {"00B40C44", "00B40BA5"}) {
        const auto seg = align(read_imu(f("00B40C45")), read_imu(f(shank))).front();
        judge(std::string("real walk"), std::string(shank), seg, calibrate(seg));
        // Calibrated on the start (standing, then the first 5-9 s of walking), judged on the
        // rest only: the calibration did not see the samples it is judged on.
        for (const double cut_s : {16.0, 18.0, 20.0}) {
            const auto cut = static_cast<std::size_t>(cut_s * seg.rate_hz);
            // Kept with force where refused (its halves disagree): a poorer calibration, a
            // harder test of the files as calibrated.
            CalibrationOptions forced;
            forced.force = true;
            judge(std::string("real walk, calibrated on its start"), fmt::format("{} cut at {} s", shank, cut_s),
                  part(seg, cut, seg.size()), calibrate(part(seg, 0, cut), forced));
        }
    }
}

// RoleCheck (thigh and shank exchanged at angle time): the ratio of the given roles' median
// joint-centre residual to the exchanged roles', for the grid's trials as calibrated and with
// their files exchanged. Refused at kRoleCheckLimits.max_ratio and above.
void role_grid(int cases) {
    struct Cls {
        std::vector<double> ratio;
        int refused = 0;
    };
    std::map<std::string, Cls> by;
    check_grid_trials(cases, [&](const std::string& name, const std::string& which, const AlignedSegment& seg,
                                 const Calibration& cal) {
        for (const bool exchanged : {false, true}) {
            RoleCheck check(cal, seg.rate_hz);
            check.add(exchanged ? swapped(seg) : seg, false);
            const auto m = check.medians();
            const double r = m[0] / m[1];
            Cls& k = by[name + (exchanged ? ", exchanged" : ", as calibrated")];
            k.ratio.push_back(r);
            k.refused += r >= kRoleCheckLimits.max_ratio ? 1 : 0;
            if (exchanged == (r < kRoleCheckLimits.max_ratio))
                fmt::print("wrong: {} {} {}: ratio {:.2f}\n", name, which, exchanged ? "exchanged" : "as calibrated", r);
        }
    });
    fmt::print("| trials | n | refused (ratio >= {:.1f}) | given / exchanged median residual: median / p05 / p95 / min / max |\n"
               "|---|---|---|---|\n",
               kRoleCheckLimits.max_ratio);
    for (const auto& [name, k] : by)
        fmt::print("| {} | {} | {} | {:.2f} / {:.2f} / {:.2f} / {:.2f} / {:.2f} |\n", name, k.ratio.size(), k.refused,
                   pct(k.ratio, 0.5), pct(k.ratio, 0.05), pct(k.ratio, 0.95), pct(k.ratio, 0.0), pct(k.ratio, 1.0));
}

// TimingCheck (thigh and shank paired at different instants): the grid's trials as recorded and
// with one file started later than the other (the pair cut as index pairing of such files gives
// it), judged by the ratio of the median residual as paired to the best other pairing's.
// Refused at kTimingCheckLimits.max_ratio and above; the offset found is printed where it is not
// the one made.
void timing_grid(int cases, double seconds) {
    struct Cls {
        std::vector<double> ratio, lag_error_s, exchanged_ratio, as_paired, judged_s;
        int refused = 0, roles_named = 0, exchanged_named_timing = 0;
    };
    std::map<std::string, Cls> by;
    double worst_s = 0.0;
    check_grid_trials(cases, [&](const std::string& name, const std::string& which, const AlignedSegment& seg,
                                 const Calibration& cal) {
        // offset > 0: the shank's file starts that much after the thigh's (its first samples lost).
        const AlignedSegment whole = seg;
        const AlignedSegment& s0 = seconds > 0.0 && seconds * seg.rate_hz < static_cast<double>(seg.size())
                                       ? part(whole, 0, static_cast<std::size_t>(seconds * seg.rate_hz))
                                       : whole;
        for (const double offset_s : {0.0, 0.1, -0.1, 0.5, -1.5}) {
            const AlignedSegment& seg = s0;
            const AlignedSegment paired = offset(seg, std::lround(offset_s * seg.rate_hz));
            const auto t0 = std::chrono::steady_clock::now();
            TimingCheck check(cal, seg.rate_hz);
            check.add(paired, false);
            const auto r = check.judge();
            worst_s = std::max(worst_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
            const std::string cls = fmt::format("{}, {}", name, offset_s == 0.0 ? std::string("as recorded")
                                                                                : fmt::format("offset {:+.1f} s", offset_s));
            Cls& c = by[cls];
            if (!r) {
                fmt::print("not judged: {} {}\n", cls, which);
                continue;
            }
            // Which cause TrialChecks names (the lower residual of the two better fits speaks
            // first): here RoleCheck's where it refuses and the roles exchanged fit better.
            RoleCheck roles(cal, seg.rate_hz);
            roles.add(paired, false);
            const auto rm = roles.medians();
            c.roles_named += rm[0] >= kRoleCheckLimits.max_ratio * rm[1] && !(r && r->best_m_s2 < rm[1]) ? 1 : 0;
            // And the other way: the files exchanged, where this check would be named.
            TimingCheck on_exchanged(cal, seg.rate_hz);
            const AlignedSegment x = swapped(paired);
            on_exchanged.add(x, false);
            RoleCheck roles_x(cal, seg.rate_hz);
            roles_x.add(x, false);
            const auto xm = roles_x.medians();
            if (const auto xr = on_exchanged.judge()) {
                c.exchanged_ratio.push_back(xr->ratio());
                const bool roles_refuse = xm[0] >= kRoleCheckLimits.max_ratio * xm[1];
                c.exchanged_named_timing += on_exchanged.refuses(*xr) && (xr->best_m_s2 < xm[1] || !roles_refuse) ? 1 : 0;
            }
            const bool refused = check.refuses(*r);
            c.ratio.push_back(r->ratio());
            c.as_paired.push_back(r->as_paired_m_s2);
            c.judged_s.push_back(r->judged_s);
            c.refused += refused ? 1 : 0;
            // Thigh sample i fits shank sample i + lag: a shank started offset_s late gives -offset_s.
            if (offset_s != 0.0) c.lag_error_s.push_back(std::abs(r->best_lag_s + offset_s));
            if (refused == (offset_s == 0.0))
                fmt::print("wrong: {} {}: ratio {:.2f}, best offset {:+.2f} s\n", cls, which, r->ratio(), r->best_lag_s);
        }
    });
    fmt::print("| trials | n | refused (ratio >= {:.1f}, as paired >= {:.1f} m/s^2) | as paired / best other pairing: median / p05 / p95 / min / max | "
               "offset found - made: median / max [s] | named as exchanged | this check's ratio on the files exchanged: median / max; named as offset |\n"
               "|---|---|---|---|---|---|---|\n",
               kTimingCheckLimits.max_ratio, kTimingCheckLimits.min_residual_m_s2);
    for (const auto& [name, k] : by)
        fmt::print("| {} | {} | {} | {:.2f} / {:.2f} / {:.2f} / {:.2f} / {:.2f} | {} | {} | {:.2f} / {:.2f}; {} |\n", name,
                   k.ratio.size(), k.refused, pct(k.ratio, 0.5), pct(k.ratio, 0.05), pct(k.ratio, 0.95),
                   pct(k.ratio, 0.0), pct(k.ratio, 1.0),
                   k.lag_error_s.empty() ? std::string("-")
                                         : fmt::format("{:.3f} / {:.3f}", pct(k.lag_error_s, 0.5), pct(k.lag_error_s, 1.0)),
                   k.roles_named, pct(k.exchanged_ratio, 0.5), pct(k.exchanged_ratio, 1.0), k.exchanged_named_timing);
    fmt::print("\n| trials | as paired median residual [m/s^2]: min / p05 / median / max | judged [s]: min / median |\n|---|---|---|\n");
    for (const auto& [name, k] : by)
        fmt::print("| {} | {:.3f} / {:.3f} / {:.3f} / {:.3f} | {:.1f} / {:.1f} |\n", name, pct(k.as_paired, 0.0),
                   pct(k.as_paired, 0.05), pct(k.as_paired, 0.5), pct(k.as_paired, 1.0), pct(k.judged_s, 0.0),
                   pct(k.judged_s, 0.5));
    fmt::print("slowest judgement (add + judge): {:.1f} ms\n", worst_s * 1e3);
}

}  // namespace

int main(int argc, char** argv) {
    int cases = 20;
    std::string dump_to, compare_to;
    for (int i = 1; i + 1 < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--cases") cases = std::stoi(argv[i + 1]);
        if (a == "--dump") dump_to = argv[i + 1];
        if (a == "--compare") compare_to = argv[i + 1];
        if (a == "--roles") {
            role_grid(std::stoi(argv[i + 1]));
            return 0;
        }
        if (a == "--timing") {
            // --seconds S: each trial's first S seconds only (a live stream's early judgements).
            double seconds = 0.0;
            for (int j = 1; j + 1 < argc; ++j)
                if (std::string(argv[j]) == "--seconds") seconds = std::stod(argv[j + 1]);
            timing_grid(std::stoi(argv[i + 1]), seconds);
            return 0;
        }
        if (a == "--time") {
            time_calibration(std::stoi(argv[i + 1]));
            return 0;
        }
    }
    std::vector<Row> rows;
    const SimMounting mounts[] = {SimMounting::Upright, SimMounting::UpsideDown, SimMounting::Random};
    for (int i = 0; i < cases; ++i) {
        const auto seed = static_cast<std::uint64_t>(i + 1);
        const SimMounting mount = mounts[i % 3];
        const std::size_t first = rows.size();
        {
            // Other rates and a 60 s recording (the fits then subsample: max_fit_samples).
            SimConfig c = cfg(SimMotion::Calibration, i % 2 ? 20 : 60, mount, seed);
            c.rate_hz = (i % 3 == 0) ? 50 : (i % 3 == 1 ? 200 : 100);
            const SimResult sim = simulate(c);
            rows.push_back(run("good: calibration motion, 50/100/200 Hz, 20/60 s", false,
                               align(sim.thigh, sim.shank).front(), {}, &sim.truth));
        }
        {
            const SimResult sim = simulate(cfg(SimMotion::Calibration, 20, mount, seed));
            const auto seg = align(sim.thigh, sim.shank).front();
            rows.push_back(run("good: calibration motion", false, seg, {}, &sim.truth));
            rows.push_back(run("bad: calibration, thigh/shank swapped", true, swapped(seg), {}, &sim.truth, true));
        }
        {
            const SimResult sim = simulate(cfg(SimMotion::Walking, 30, mount, seed));
            const auto seg = align(sim.thigh, sim.shank).front();
            rows.push_back(run("good: walk, self-calibrated", false, seg, {}, &sim.truth));
            rows.push_back(run("bad: walk, thigh/shank swapped", true, swapped(seg), {}, &sim.truth, true));
            CalibrationOptions mid;
            mid.zero_s = std::make_pair(12.0, 14.0);
            rows.push_back(run("bad: walk, --zero inside the walk", true, seg, mid, &sim.truth));
        }
        {
            // The realistic preset: MTw-like sensor errors, skin wobble after heel strikes, jitter;
            // every other case on the right leg.
            SimConfig c = SimConfig::realistic();
            const SimConfig b = cfg(SimMotion::Walking, 30, mount, seed);
            c.motion = b.motion;
            c.duration_s = b.duration_s;
            c.mounting = b.mounting;
            c.mounting_seed = b.mounting_seed;
            c.noise_seed = b.noise_seed;
            c.side = i % 2 ? SimSide::Right : SimSide::Left;
            const SimResult sim = simulate(c);
            const auto seg = align(sim.thigh, sim.shank).front();
            rows.push_back(run("good: realistic walk (left/right), self-calibrated", false, seg, {}, &sim.truth));
            rows.push_back(run("bad: realistic walk, thigh/shank swapped", true, swapped(seg), {}, &sim.truth, true));
            c.motion = SimMotion::Calibration;
            c.duration_s = 20;
            const SimResult cs = simulate(c);
            rows.push_back(run("good: realistic calibration motion", false, align(cs.thigh, cs.shank).front(), {},
                               &cs.truth));
        }
        {
            SimConfig c = cfg(SimMotion::Walking, 30, mount, seed);
            c.start_flexion_deg = 35 + 5 * (i % 5);
            const SimResult sim = simulate(c);
            const auto seg = align(sim.thigh, sim.shank).front();
            rows.push_back(run("bad: walk starting bent 35-55 deg", true, seg, {}, &sim.truth));
        }
        {
            // Starts seated: the first still period is sitting (no standing still within 20 s).
            const SimResult sim = simulate(cfg(SimMotion::SitToStand, 30, mount, seed));
            rows.push_back(run("bad: sit-to-stand calibrated from itself", true, align(sim.thigh, sim.shank).front(), {},
                               &sim.truth));
        }
        {
            SimConfig c = cfg(SimMotion::Calibration, 20, mount, seed);
            c.thigh_motion_scale = 0.0;
            const SimResult sim = simulate(c);
            rows.push_back(run("bad: thigh still", true, align(sim.thigh, sim.shank).front(), {}, &sim.truth));
        }
        {
            SimConfig c = cfg(SimMotion::Calibration, 20, mount, seed);
            c.knee_motion_scale = 0.0;
            const SimResult sim = simulate(c);
            rows.push_back(run("bad: rigid knee", true, align(sim.thigh, sim.shank).front(), {}, &sim.truth));
        }
        {
            // Two sensors on one segment as real ones are: skin wobble and jitter make the pair
            // rotate against each other a little, so it is not a clean rigid body.
            SimConfig c = SimConfig::realistic();
            const SimConfig b = cfg(SimMotion::Calibration, 20, mount, seed);
            c.motion = b.motion;
            c.duration_s = b.duration_s;
            c.mounting = b.mounting;
            c.mounting_seed = b.mounting_seed;
            c.noise_seed = b.noise_seed;
            c.knee_motion_scale = 0.0;
            const SimResult sim = simulate(c);
            rows.push_back(run("bad: realistic rigid knee", true, align(sim.thigh, sim.shank).front(), {}, &sim.truth));
            for (double scale : {0.25, 0.5}) {
                c.knee_motion_scale = scale;
                const SimResult small = simulate(c);
                rows.push_back(run("good: realistic calibration, knee bending 25-50 %", false,
                                   align(small.thigh, small.shank).front(), {}, &small.truth));
            }
        }
        for (std::size_t k = first; k < rows.size(); ++k) rows[k].index = i;
    }
    const std::filesystem::path shared = KNEEIMU_SHARED_DIR "/data/neura-walk-left";
    if (std::filesystem::exists(shared)) {
        const auto f = [&](const char* id) { return (shared / fmt::format("S02-Trial-Walk-1-000_{}.txt", id)).string(); };
        for (const char* shank : {"00B40C44", "00B40BA5"}) {
            const std::size_t first = rows.size();
            const auto seg = align(read_imu(f("00B40C45")), read_imu(f(shank))).front();
            rows.push_back(run("real: neura-walk-left", false, seg, {}, nullptr));
            rows.push_back(run("real: neura-walk-left swapped", true, swapped(seg), {}, nullptr));
            CalibrationOptions mid;
            mid.zero_s = std::make_pair(14.0, 16.0);
            rows.push_back(run("real: --zero inside the walk", true, seg, mid, nullptr));
            for (std::size_t k = first; k < rows.size(); ++k) rows[k].index = shank[7] == '4' ? 0 : 1;
        }
        // Both shank sensors: two sensors on one segment, in either order.
        const auto pair = align(read_imu(f("00B40BA5")), read_imu(f("00B40C44"))).front();
        rows.push_back(run("real: two shank sensors (one segment)", true, pair, {}, nullptr));
        rows.push_back(run("real: two shank sensors (one segment)", true, swapped(pair), {}, nullptr));
    } else {
        fmt::print("(../shared absent: real rows skipped)\n");
    }

    struct Q {
        const char* name;
        double (*get)(const Row&);
    };
    const Q qs[] = {
        {"residual_ratio", [](const Row& r) { return r.q.residual_ratio; }},
        {"sign_agreement", [](const Row& r) { return r.q.sign_agreement; }},
        {"split_axis_deg", [](const Row& r) { return r.q.split_axis_deg; }},
        {"split_position_cm", [](const Row& r) { return 100 * r.q.split_position_m; }},
        {"zero_still_fraction", [](const Row& r) { return r.q.zero_still_fraction; }},
        {"flexion_p02_deg", [](const Row& r) { return r.q.flexion_p02_deg; }},
        {"knee_range_deg", [](const Row& r) { return r.q.flexion_p98_deg - r.q.flexion_p02_deg; }},
        {"relative_motion", [](const Row& r) { return r.q.relative_motion_rms_rad_s; }},
        {"thigh_above_knee", [](const Row& r) { return r.q.thigh_sensor_above_knee; }},
        {"shank_below_knee", [](const Row& r) { return r.q.shank_sensor_below_knee; }},
        {"zero_pose_flexion_deg", [](const Row& r) { return std::abs(r.q.zero_pose_flexion_deg); }},
        {"thigh_cos", [](const Row& r) { return r.q.thigh_sensor_above_knee; }},
        {"thigh_offset_cm", [](const Row& r) { return 100 * r.q.thigh_offset_m; }},
        {"far_sensor_cos", [](const Row& r) {
             return r.q.thigh_offset_m >= r.q.shank_offset_m ? r.q.thigh_sensor_above_knee : r.q.shank_sensor_below_knee;
         }},
        {"sign_confirmed", [](const Row& r) { return r.q.relative_sign_confirmed ? 1.0 : 0.0; }},
        {"axis_sd_deg", [](const Row& r) { return std::max(r.q.j_thigh_sd_deg, r.q.j_shank_sd_deg); }},
        {"axis_err_deg", [](const Row& r) { return r.axis_err_deg; }},
    };
    std::map<std::string, std::vector<const Row*>> by;
    for (const auto& r : rows) by[r.cls].push_back(&r);
    fmt::print("| class | n | refused | accepted with an axis sign wrong | quantity: median / p05 / p95 / min / max |\n"
               "|---|---|---|---|---|\n");
    for (const auto& [cls, rs] : by) {
        int refused = 0, flipped = 0;
        for (const Row* r : rs) {
            refused += r->refused ? 1 : 0;
            flipped += !r->refused && r->axis_err_deg > 90.0 ? 1 : 0;
        }
        std::string s;
        for (const auto& q : qs) {
            std::vector<double> v;
            for (const Row* r : rs) v.push_back(q.get(*r));
            s += fmt::format("{} {:.2f}/{:.2f}/{:.2f}/{:.2f}/{:.2f}; ", q.name, pct(v, 0.5), pct(v, 0.05), pct(v, 0.95),
                             pct(v, 0.0), pct(v, 1.0));
        }
        fmt::print("| {} | {} | {} | {} | {} |\n", cls, rs.size(), refused, flipped, s);
    }
    fmt::print("\nWrong verdicts (good refused or bad accepted):\n");
    for (const auto& r : rows)
        if (r.refused != r.bad) fmt::print("  {} : {}\n", r.cls, r.problems.empty() ? "(accepted)" : r.problems);
    if (!dump_to.empty()) dump(dump_to, rows);
    if (!compare_to.empty()) compare(compare_to, rows);
}
