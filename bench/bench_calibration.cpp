// Calibration checks (issue 12): the distributions behind every refusal threshold of calibrate().
// Good cases (simulated calibration recordings and walks over mountings and seeds, the real walk
// in ../shared) and bad cases (thigh and shank swapped, a thigh that stays still, a rigid knee, a
// walk starting bent, a zero period inside the walk) are calibrated with force; for each check
// quantity the table gives its median, p95 and worst per class, so a threshold can be read off
// between them. Run: build/bench/bench_calibration [--cases N]  (README "What kneeimu checks").
#include <algorithm>
#include <cmath>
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
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "support/sim_cases.hpp"

using namespace kneeimu;

namespace {

struct Row {
    std::string cls;     // case class
    bool bad = false;    // should be refused
    CalibrationQuality q;
    bool refused = false;
    std::string problems;
    double axis_err_deg = NAN;  // simulated: largest signed axis error against truth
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

}  // namespace

int main(int argc, char** argv) {
    int cases = 20;
    for (int i = 1; i + 1 < argc; ++i)
        if (std::string(argv[i]) == "--cases") cases = std::stoi(argv[i + 1]);
    std::vector<Row> rows;
    const SimMounting mounts[] = {SimMounting::Upright, SimMounting::UpsideDown, SimMounting::Random};
    for (int i = 0; i < cases; ++i) {
        const auto seed = static_cast<std::uint64_t>(i + 1);
        const SimMounting mount = mounts[i % 3];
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
    }
    const std::filesystem::path shared = KNEEIMU_SHARED_DIR "/data/neura-walk-left";
    if (std::filesystem::exists(shared)) {
        const auto f = [&](const char* id) { return (shared / fmt::format("S02-Trial-Walk-1-000_{}.txt", id)).string(); };
        for (const char* shank : {"00B40C44", "00B40BA5"}) {
            const auto seg = align(read_imu(f("00B40C45")), read_imu(f(shank))).front();
            rows.push_back(run("real: neura-walk-left", false, seg, {}, nullptr));
            rows.push_back(run("real: neura-walk-left swapped", true, swapped(seg), {}, nullptr));
            CalibrationOptions mid;
            mid.zero_s = std::make_pair(14.0, 16.0);
            rows.push_back(run("real: --zero inside the walk", true, seg, mid, nullptr));
        }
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
}
