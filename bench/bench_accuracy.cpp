// Accuracy benchmark: knee flexion error against truth, for simulated hinges (every mounting,
// start posture, long hold, packet loss) and the real recording in ../shared (Vicon reference),
// swept over the fusion time constant. Prints one table (markdown) and the chosen default.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"

using namespace kneeimu;
constexpr double kDeg = 180.0 / std::numbers::pi;

namespace {

struct Metrics {
    double rmse = NAN, rmse_offset_removed = NAN, r = NAN;
};

Metrics compare(const std::vector<double>& est_deg, const std::vector<double>& ref_deg) {
    const double n = static_cast<double>(est_deg.size());
    double me = 0, mr = 0, se = 0;
    for (std::size_t i = 0; i < est_deg.size(); ++i) {
        me += est_deg[i] / n;
        mr += ref_deg[i] / n;
        se += (est_deg[i] - ref_deg[i]) * (est_deg[i] - ref_deg[i]);
    }
    double so = 0, cov = 0, ve = 0, vr = 0;
    for (std::size_t i = 0; i < est_deg.size(); ++i) {
        const double de = est_deg[i] - me, dr = ref_deg[i] - mr;
        so += (de - dr) * (de - dr);
        cov += de * dr;
        ve += de * de;
        vr += dr * dr;
    }
    return {std::sqrt(se / n), std::sqrt(so / n), cov / std::sqrt(ve * vr)};
}

struct Scenario {
    std::string name;
    AlignedSegment trial;
    Calibration cal;
    std::vector<double> ref_deg;  // per trial sample; NaN = not scored
    double axis_error_deg = NAN;  // simulated: largest angle between estimated and true axis
};

SimConfig cfg(SimMotion m, double s, SimMounting mount, std::uint64_t seed, std::uint64_t noise) {
    SimConfig c;
    c.motion = m;
    c.duration_s = s;
    c.mounting = mount;
    c.mounting_seed = seed;
    c.noise_seed = noise;
    return c;
}

Scenario simulated(const std::string& name, SimConfig trial_cfg, double score_from_s) {
    SimConfig cc = trial_cfg;
    cc.motion = SimMotion::Calibration;
    cc.duration_s = 20.0;
    cc.noise_seed = trial_cfg.noise_seed + 1000;
    cc.packet_loss = 0.0;
    const SimResult cs = simulate(cc);
    const SimResult ts = simulate(trial_cfg);
    Scenario s{name, align(ts.thigh, ts.shank).front(), calibrate(align(cs.thigh, cs.shank).front()), {}};
    auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDeg;
    };
    s.axis_error_deg = std::max(angle(s.cal.j_thigh, cs.truth.j_thigh), angle(s.cal.j_shank, cs.truth.j_shank));
    for (std::size_t k = 0; k < s.trial.size(); ++k) {
        const double t = s.trial.time_s(k);
        const auto idx = static_cast<std::size_t>(std::llround(t * s.trial.rate_hz));
        s.ref_deg.push_back(t >= score_from_s ? ts.truth.knee_flexion_rad[idx] * kDeg : NAN);
    }
    return s;
}

// ../shared/data/neura-walk-left: calibrated from the trial itself, zero from its standing start,
// scored over the walking bout (frames 1120-2074, 1-based).
bool real_walk(Scenario& s) {
    const std::string dir = std::string(KNEEIMU_SHARED_DIR) + "/data/neura-walk-left/";
    if (!std::filesystem::exists(dir)) return false;
    const auto thigh = read_xsens_text(dir + "S02-Trial-Walk-1-000_00B40C45.txt");
    const auto shank = read_xsens_text(dir + "S02-Trial-Walk-1-000_00B40C44.txt");
    s.name = "real: neura-walk-left (calibrated on the trial)";
    s.trial = align(thigh, shank).front();
    s.cal = calibrate(s.trial, {}, {thigh.source, shank.source});
    std::ifstream in(dir + "S02-Trial-Walk-1-vicon-left-knee-flexion.csv");
    std::string line;
    std::getline(in, line);
    std::vector<double> vicon;
    while (std::getline(in, line)) vicon.push_back(std::stod(line.substr(line.find(',') + 1)));
    for (std::size_t k = 0; k < s.trial.size(); ++k) {
        const std::size_t frame = k + 1;
        s.ref_deg.push_back(frame >= 1120 && frame <= 2074 && k < vicon.size() ? vicon[k] : NAN);
    }
    return true;
}

Metrics score(const Scenario& s, double tau, KneeAngleParams p = {}) {
    p.fusion_time_constant_s = tau;
    const auto a = estimate_angles(s.trial, s.cal, p);
    std::vector<double> e, r;
    for (std::size_t k = 0; k < a.size(); ++k) {
        if (std::isnan(s.ref_deg[k])) continue;
        e.push_back(a[k].fused_rad * kDeg);
        r.push_back(s.ref_deg[k]);
    }
    return compare(e, r);
}

}  // namespace

int main() {
    std::vector<Scenario> sc;
    sc.push_back(simulated("sim walk, upright", cfg(SimMotion::Walking, 30, SimMounting::Upright, 1, 1), 3.0));
    sc.push_back(simulated("sim walk, upside down", cfg(SimMotion::Walking, 30, SimMounting::UpsideDown, 2, 2), 3.0));
    for (std::uint64_t seed : {3, 4, 5}) {
        sc.push_back(simulated(fmt::format("sim walk, random mounting {}", seed),
                               cfg(SimMotion::Walking, 30, SimMounting::Random, seed, seed), 3.0));
    }
    {
        auto c = cfg(SimMotion::Walking, 30, SimMounting::Random, 3, 6);
        c.packet_loss = 0.02;
        sc.push_back(simulated("sim walk, random 3, 2 % packet loss", c, 3.0));
        c = cfg(SimMotion::Walking, 15, SimMounting::Random, 3, 7);
        c.start_flexion_deg = 30;
        sc.push_back(simulated("sim walk starting at 30 deg", c, 0.0));
        c = cfg(SimMotion::StaticHold, 366, SimMounting::Upright, 1, 8);
        sc.push_back(simulated("sim 6-min hold at 55 deg", c, 6.0));
        c = cfg(SimMotion::SitToStand, 30, SimMounting::Random, 5, 9);
        sc.push_back(simulated("sim sit-to-stand, random 5", c, 0.0));
    }
    Scenario real;
    const bool have_real = real_walk(real);
    if (have_real) sc.push_back(std::move(real));

    const std::vector<double> taus = {0.25, 0.5, 1.0, 2.0, 4.0};
    fmt::print("Fused knee flexion RMSE [deg] against truth (simulated) or Vicon (real), by fusion time constant\n\n");
    fmt::print("| scenario | axis error [deg] |");
    for (double t : taus) fmt::print(" tau {} s |", t);
    fmt::print("\n|---|---|");
    for (std::size_t i = 0; i < taus.size(); ++i) fmt::print("---|");
    fmt::print("\n");
    std::map<double, double> sim_sum;
    for (const auto& s : sc) {
        fmt::print("| {} | {} |", s.name, std::isnan(s.axis_error_deg) ? std::string("-") : fmt::format("{:.3f}", s.axis_error_deg));
        for (double t : taus) {
            const Metrics m = score(s, t);
            if (s.name.rfind("real", 0) == 0) {
                fmt::print(" {:.2f} (offset-removed {:.2f}, r {:.3f}) |", m.rmse, m.rmse_offset_removed, m.r);
            } else {
                fmt::print(" {:.3f} |", m.rmse);
                sim_sum[t] += m.rmse;
            }
        }
        fmt::print("\n");
    }
    double best_tau = taus.front();
    for (double t : taus) {
        if (sim_sum[t] < sim_sum[best_tau]) best_tau = t;
    }
    fmt::print("\nLowest summed simulated RMSE at tau = {} s (default: {} s).\n", best_tau,
               KneeAngleParams{}.fusion_time_constant_s);
    if (!have_real) fmt::print("../shared absent: real-data row skipped.\n");

    // Fusion variants, each against the default: what helps stays, what does not is left off.
    // (Measured and removed: an accelerometer weight falling with | |a~1| - |a~2| |, the
    // disagreement of the two joint-centre accelerations: it raised the real RMSE at every
    // scale from 0.5 to 4 m/s^2 and left the simulated one unchanged. Also measured and removed:
    // a weight falling with | |a_i| - 9.81 |, trusting the accelerometer less while the segments
    // accelerate hard: at scales 1-8 m/s^2 and tau 0.25-4 s no combination beat the default on
    // the real walk (best 5.16 deg RMSE, 4.51 offset-removed, against 5.26 / 4.41), and it
    // doubled the simulated error at small scales.)
    struct Variant {
        std::string name;
        KneeAngleParams p;
    };
    std::vector<Variant> variants;
    variants.push_back({"default", {}});
    {
        KneeAngleParams p;
        p.estimate_bias = !p.estimate_bias;
        variants.push_back({p.estimate_bias ? "with still-period bias estimate" : "without still-period bias estimate", p});
    }
    fmt::print("\nFusion variants at tau = {} s: mean simulated RMSE [deg] | real RMSE, offset-removed, r\n\n",
               KneeAngleParams{}.fusion_time_constant_s);
    fmt::print("| variant | simulated (mean) | real |\n|---|---|---|\n");
    for (const auto& v : variants) {
        double sum = 0;
        int count = 0;
        std::string real_txt = "-";
        for (const auto& s : sc) {
            const Metrics m = score(s, KneeAngleParams{}.fusion_time_constant_s, v.p);
            if (s.name.rfind("real", 0) == 0) {
                real_txt = fmt::format("{:.2f}, {:.2f}, {:.3f}", m.rmse, m.rmse_offset_removed, m.r);
            } else {
                sum += m.rmse;
                ++count;
            }
        }
        fmt::print("| {} | {:.3f} | {} |\n", v.name, sum / count, real_txt);
    }
    for (const auto& s : sc) {
        if (s.name.rfind("real", 0) == 0) {
            fmt::print("real calibration: axis sd thigh {:.2f} deg, shank {:.2f} deg, {} of {} samples used\n",
                       s.cal.quality.j_thigh_sd_deg, s.cal.quality.j_shank_sd_deg, s.cal.quality.samples_used,
                       s.cal.quality.samples_total);
        }
    }
    return 0;
}
