// bench_accuracy --methods (issue 13): axis method x fusion x scenario, simulated grid and the real
// walk's two shank sensors. Included by bench/bench_accuracy.cpp only (one translation unit).
#pragma once

#include <atomic>
#include <filesystem>
#include <fstream>
#include <future>
#include <optional>
#include <span>

#include "accuracy_common.hpp"
#include "kneeimu/axis_select.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/orientation_angle.hpp"
#include "kneeimu/read.hpp"
#include "support/prosthesis_gyro.hpp"

namespace {

// --- axis method x scenario (issue 13) ----------------------------------------------------------

struct MethodRow {
    std::string name;
    CalibrationOptions opt;
    std::optional<AxisSelectCriterion> select;  // chosen per recording among the methods (issue 13.1)
    bool relative_orientation = false;          // axes from the relative orientation (axis_refine.hpp)
};

Calibration calibrate_row(const AlignedSegment& seg, const MethodRow& row, std::vector<std::string> sources = {}) {
    if (row.relative_orientation) return calibrate_relative_orientation(seg, row.opt, std::move(sources));
    if (!row.select) return calibrate(seg, row.opt, std::move(sources));
    return calibrate_selecting_axes(seg, row.opt, *row.select, {AxisMethod::Hinge, AxisMethod::Level, AxisMethod::Olsson, AxisMethod::Pca},
                                    std::move(sources))
        .calibration;
}

std::vector<MethodRow> methods() {
    std::vector<MethodRow> m;
    for (AxisMethod a : {AxisMethod::Auto, AxisMethod::Hinge, AxisMethod::Level, AxisMethod::Olsson, AxisMethod::Pca}) {
        CalibrationOptions o;
        o.axis_method = a;
        o.force = true;  // scored whatever the verdict; the refusals are counted apart
        m.push_back({std::string(to_string(a)), o, std::nullopt});
    }
    CalibrationOptions o;
    o.force = true;
    m.push_back({"select by split-half", o, AxisSelectCriterion::SplitHalf});
    m.push_back({"select by consensus", o, AxisSelectCriterion::Consensus});
    m.push_back({"from the relative orientation (both gyroscopes)", o, std::nullopt, true});
    return m;
}

struct Scored {
    std::optional<Metrics> m;
    bool refused = false, sign_wrong = false;
    double axis_err_deg = NAN;  // real trials: the offset-removed RMSE at the best lag
    int lag_frames = 0;         // real trials: that lag (reference frame k + lag against estimate k)
};

struct Fusion {
    std::string name;
    KneeAngleParams p;
    bool zero_phase = false;
    std::optional<OrientationAngleParams> orientation;  // the orientation estimator instead (issue 13.2)
};

std::vector<Fusion> fusions() {
    std::vector<Fusion> f;
    for (bool zp : {false, true}) {
        for (AngleCorrection c : {AngleCorrection::Accelerometer, AngleCorrection::Inclination, AngleCorrection::Reliability}) {
            Fusion x;
            x.p.correction = c;
            x.zero_phase = zp;
            x.name = fmt::format("{}{}", zp ? "zero-phase, " : "causal, ",
                                 c == AngleCorrection::Accelerometer ? "accelerometer"
                                 : c == AngleCorrection::Inclination ? "inclination"
                                                                     : "reliability");
            f.push_back(x);
        }
    }
    // The time constant again for the accelerometer correction (chosen at 0.5 s for the causal filter).
    for (bool zp : {false, true}) {
        for (double tau : {1.0, 2.0}) {
            Fusion x;
            x.p.fusion_time_constant_s = tau;
            x.zero_phase = zp;
            x.name = fmt::format("{}accelerometer, tau {} s", zp ? "zero-phase, " : "causal, ", tau);
            f.push_back(x);
        }
    }
    for (OrientationFusion o : {OrientationFusion::Orientation, OrientationFusion::Fused, OrientationFusion::WeightedAccelerometer}) {
        Fusion x;
        x.orientation = OrientationAngleParams{};
        x.orientation->fusion = o;
        x.name = o == OrientationFusion::Orientation ? "orientation (6D filters + hinge heading)"
                 : o == OrientationFusion::Fused     ? "orientation + reliability-weighted accelerometer"
                                                     : "reliability-weighted accelerometer";
        f.push_back(x);
    }
    return f;
}

std::vector<KneeAngleSample> run_fusion(const AlignedSegment& seg, const Calibration& cal, const Fusion& f) {
    if (f.orientation) {
        std::vector<KneeAngleSample> out;
        for (const auto& o : estimate_orientation_angles(seg, cal, *f.orientation)) {
            KneeAngleSample a;
            a.fused_rad = std::isfinite(o.fused_rad) ? o.fused_rad : 0.0;
            out.push_back(a);
        }
        return out;
    }
    return f.zero_phase ? estimate_angles_zero_phase(seg, cal, f.p) : estimate_angles(seg, cal, f.p);
}

// One simulated case, calibrated with `opt` from the calibration recording (which = 0) or the trial.
std::vector<Scored> score_case(const GridScenario& g, int i, int which, const MethodRow& opt,
                               const std::vector<Fusion>& fs) {
    std::vector<Scored> out(fs.size());
    Scored r;
    SimConfig tc = grid_config(g, i, g.motion, 20.0);
    SimConfig cc = grid_config(g, i, SimMotion::Calibration, 20.0);
    cc.noise_seed = tc.noise_seed + 1;
    const SimResult ts = simulate(tc);
    const AlignedSegment trial = align(ts.thigh, ts.shank).front();
    Calibration cal;
    try {
        if (which == 0) {
            const SimResult cs = simulate(cc);
            cal = calibrate_row(align(cs.thigh, cs.shank).front(), opt);
        } else {
            cal = calibrate_row(trial, opt);
        }
    } catch (const Error&) {
        return out;  // not even forced: no zero period or no motion
    }
    r.refused = cal.quality.verdict != CalibrationVerdict::Good;
    auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDegPerRad;
    };
    const double e1 = angle(cal.j_thigh, ts.truth.j_thigh), e2 = angle(cal.j_shank, ts.truth.j_shank);
    r.sign_wrong = e1 > 90.0 || e2 > 90.0;
    r.axis_err_deg = std::max(std::min(e1, 180 - e1), std::min(e2, 180 - e2));
    const double from_s = g.motion == SimMotion::Walking ? 3.0 : 0.0;
    for (std::size_t f = 0; f < fs.size(); ++f) {
        const auto a = run_fusion(trial, cal, fs[f]);
        std::vector<double> e, ref;
        for (std::size_t k = 0; k < a.size(); ++k) {
            const double t = trial.time_s(k);
            if (t < from_s) continue;
            e.push_back(a[k].fused_rad * kDegPerRad);
            ref.push_back(ts.truth.knee_flexion_rad[static_cast<std::size_t>(std::llround(t * trial.rate_hz))] * kDegPerRad);
        }
        out[f] = r;
        out[f].m = compare(e, ref);
    }
    return out;
}

// The real walk with one of its two shank sensors, calibrated from itself with `opt`.
std::optional<std::vector<Scored>> score_real(const std::string& shank_file, const MethodRow& opt,
                                              const std::vector<Fusion>& fs) {
    const std::string dir = std::string(KNEEIMU_SHARED_DIR) + "/data/neura-walk-left/";
    if (!std::filesystem::exists(dir)) return std::nullopt;
    Scenario s;
    const auto thigh = read_xsens_text(dir + "S02-Trial-Walk-1-000_00B40C45.txt");
    const auto shank = read_xsens_text(dir + shank_file);
    s.trial = align(thigh, shank).front();
    Scored r;
    std::vector<Scored> out(fs.size());
    try {
        s.cal = calibrate_row(s.trial, opt, {thigh.source, shank.source});
    } catch (const Error&) {
        return out;
    }
    r.refused = s.cal.quality.verdict != CalibrationVerdict::Good;
    std::ifstream in(dir + "S02-Trial-Walk-1-vicon-left-knee-flexion.csv");
    std::string line;
    std::getline(in, line);
    std::vector<double> vicon;
    while (std::getline(in, line)) vicon.push_back(std::stod(line.substr(line.find(',') + 1)));
    for (std::size_t f = 0; f < fs.size(); ++f) {
        const auto a = run_fusion(s.trial, s.cal, fs[f]);
        std::vector<double> e, ref;
        for (std::size_t k = 1119; k < 2074 && k < vicon.size() && k < a.size(); ++k) {
            e.push_back(a[k].fused_rad * kDegPerRad);
            ref.push_back(vicon[k]);
        }
        out[f] = r;
        out[f].m = compare(e, ref);
        // Diagnosis only: the offset-removed RMSE against Vicon shifted by -8..+8 frames (a lag between the
        // two systems favours a filter with the same lag).
        double best = INFINITY;
        int best_lag = 0;
        for (int lag = -8; lag <= 8; ++lag) {
            std::vector<double> e2, r2;
            for (std::size_t k = 1119; k < 2074 && k < vicon.size() && k < a.size(); ++k) {
                e2.push_back(a[k].fused_rad * kDegPerRad);
                r2.push_back(vicon[static_cast<std::size_t>(static_cast<long>(k) + lag)]);
            }
            const double x = compare(e2, r2).rmse_offset_removed;
            if (x < best) best = x, best_lag = lag;
        }
        out[f].axis_err_deg = best;
        out[f].sign_wrong = false;
        out[f].lag_frames = best_lag;
    }
    return out;
}

std::string fmt_scored(const std::vector<Scored>& v) {
    std::vector<double> off, ax;
    int refused = 0, wrong = 0;
    for (const auto& r : v) {
        if (r.refused || !r.m) {
            ++refused;
            continue;
        }
        if (r.sign_wrong) ++wrong;
        off.push_back(r.m->rmse_offset_removed);
        if (std::isfinite(r.axis_err_deg)) ax.push_back(r.axis_err_deg);
    }
    if (off.empty()) return fmt::format("- | - | - | {} | {} | -", refused, wrong);
    return fmt::format("{:.2f} | {:.2f} | {:.2f} | {} | {} | {:.1f}", quantile(off, 0.5), quantile(off, 0.95),
                       *std::max_element(off.begin(), off.end()), refused, wrong, quantile(ax, 0.5));
}

// ../shared/data/seel-prosthesis-gyro: gyroscopes only (no accelerometer, no reference angle), so
// only the gyroscope methods run, against the author's published axes; split-half: the same fit on
// each half of the 1001 samples.
void prosthesis_table() {
    const std::string path = std::string(KNEEIMU_SHARED_DIR) + "/data/seel-prosthesis-gyro/gyrodata_prosthesis_walking.csv";
    std::vector<Eigen::Vector3d> g1, g2;
    if (!test::read_prosthesis_gyro(path, g1, g2)) return;
    const Eigen::Vector3d p1(-0.1, 0.5, -0.9), p2(0.0, 1.0, 0.1);
    auto err = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        const double c = std::abs(a.normalized().dot(b.normalized()));
        return std::acos(std::min(1.0, c)) * kDegPerRad;
    };
    using Fit = AxisFit (*)(std::span<const Eigen::Vector3d>, std::span<const Eigen::Vector3d>);
    const std::pair<const char*, Fit> fits[] = {
        {"hinge (Seel)", [](std::span<const Eigen::Vector3d> a, std::span<const Eigen::Vector3d> b) { return fit_joint_axes(a, b); }},
        {"pca (McGrath)", [](std::span<const Eigen::Vector3d> a, std::span<const Eigen::Vector3d> b) { return fit_pca_axes(a, b); }}};
    fmt::print("\n| seel-prosthesis-gyro ({} samples, gyroscopes only) | thigh axis vs published [deg] | shank axis vs published "
               "| split-half axis difference [deg] |\n|---|---|---|---|\n", g1.size());
    const std::size_t h = g1.size() / 2;
    for (const auto& [name, fit] : fits) {
        const AxisFit f = fit(g1, g2);
        const AxisFit a = fit(std::span(g1).first(h), std::span(g2).first(h));
        const AxisFit b = fit(std::span(g1).subspan(h), std::span(g2).subspan(h));
        fmt::print("| {} | {:.1f} | {:.1f} | {:.1f} |\n", name, err(f.j1, p1), err(f.j2, p2), std::max(err(a.j1, b.j1), err(a.j2, b.j2)));
    }
}

void method_table(int cases, int jobs, const std::string& only) {
    std::vector<GridScenario> grid;
    auto add = [&](std::string name, auto f) { add_scenario(grid, std::move(name), f); };
    add("walk L random, realistic", [](GridScenario&) {});
    add("walk R random, realistic", [](GridScenario& g) { g.side = SimSide::Right; });
    add("walk L random, realistic, 40 Hz", [](GridScenario& g) { g.rate_hz = 40.0; });
    add("walk L random, realistic, 200 Hz", [](GridScenario& g) { g.rate_hz = 200.0; });
    add("walk L random, realistic sensors, no tissue", [](GridScenario& g) { g.tissue_scale = 0.0; });
    add("sit-to-stand L random, realistic", [](GridScenario& g) { g.motion = SimMotion::SitToStand; });
    fmt::print("\n## Axis method x scenario: offset-removed RMSE of the fused angle [deg]\n\n");
    fmt::print("Simulated: {} cases per scenario, median | p95 | worst over the accepted cases; refused: verdict "
               "poor (scored with --force otherwise); sign wrong: accepted with an axis > 90 deg from the truth; axis "
               "err: median largest axis error (sign-free) [deg]. Real: neura-walk-left, walking bout, calibrated from "
               "the trial: RMSE offset-removed, r, verdict.\n\n", cases);
    fmt::print("| scenario | calibrated from | method | off med | p95 | worst | refused | sign wrong | axis err |\n");
    fmt::print("|---|---|---|---|---|---|---|---|---|\n");
    const auto ms = methods();
    const auto fs = fusions();
    // Rows: each calibration method with the default fusion, then the Auto calibration with every fusion.
    struct Variant {
        std::string name;
        std::size_t method, fusion;
    };
    std::vector<Variant> vs;
    for (std::size_t m = 0; m < ms.size(); ++m) vs.push_back({"axes " + ms[m].name + ", causal, accelerometer", m, 0});
    for (std::size_t f = 1; f < fs.size(); ++f) vs.push_back({"axes auto, " + fs[f].name, 0, f});
    for (const auto& g : grid) {
        if (cases == 0) break;  // --methods-real
        if (!only.empty() && g.name.find(only) == std::string::npos) continue;
        for (int which = 0; which < 2; ++which) {
            // A sit-to-stand trial starts seated: calibrated from itself it is refused (issue 12).
            if (which == 1 && g.motion == SimMotion::SitToStand) continue;
            // results[method][case][fusion]
            std::vector<std::vector<std::vector<Scored>>> res(ms.size(), std::vector<std::vector<Scored>>(static_cast<std::size_t>(cases)));
            for (std::size_t m = 0; m < ms.size(); ++m) {
                const std::vector<Fusion> these = m == 0 ? fs : std::vector<Fusion>{fs[0]};
                std::atomic<int> next{0};
                auto worker = [&] {
                    for (int i = next++; i < cases; i = next++)
                        res[m][static_cast<std::size_t>(i)] = score_case(g, i, which, ms[m], these);
                };
                std::vector<std::future<void>> pending;
                for (int t = 1; t < jobs; ++t) pending.push_back(std::async(std::launch::async, worker));
                worker();
                for (auto& f : pending) f.get();
            }
            for (const auto& v : vs) {
                std::vector<Scored> col;
                for (const auto& c : res[v.method]) col.push_back(c[v.fusion]);  // NOLINT
                fmt::print("| {} | {} | {} | {} |\n", g.name, which == 0 ? "calibration rec." : "the trial", v.name,
                           fmt_scored(col));
            }
            std::fflush(stdout);
        }
    }
    prosthesis_table();
    fmt::print("\n| real trial | variant | RMSE | offset-removed | r | verdict | offset-removed at the best lag (frames) |\n|---|---|---|---|---|---|---|\n");
    for (const char* shank : {"S02-Trial-Walk-1-000_00B40C44.txt", "S02-Trial-Walk-1-000_00B40BA5.txt"}) {
        std::vector<std::vector<Scored>> res;
        for (std::size_t m = 0; m < ms.size(); ++m) {
            const auto r = score_real(shank, ms[m], m == 0 ? fs : std::vector<Fusion>{fs[0]});
            if (!r) {
                fmt::print("../shared absent: real rows skipped\n");
                return;
            }
            res.push_back(*r);
        }
        for (const auto& v : vs) {
            const Scored& r = res[v.method][v.fusion];
            const std::string id = std::string(shank).substr(21, 8);
            if (!r.m) {
                fmt::print("| neura-walk-left, shank {} | {} | - | - | - | error |\n", id, v.name);
                continue;
            }
            fmt::print("| neura-walk-left, shank {} | {} | {:.2f} | {:.2f} | {:.3f} | {} | {:.2f} ({:+d}) |\n", id, v.name, r.m->rmse,
                       r.m->rmse_offset_removed, r.m->r, r.refused ? "poor" : "good", r.axis_err_deg, r.lag_frames);
        }
    }
    oracle_table();
}

}  // namespace
