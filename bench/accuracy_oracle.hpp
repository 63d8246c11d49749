// bench_accuracy --oracle (issue 13): how low the offset-removed RMSE of kneeimu's own angle model
// goes on the real walk when the axes (and the joint-centre positions) are the ones that best explain
// the Vicon angle. THE ORACLE READS THE REFERENCE: it is a bound for what a better axis estimate
// could reach with today's fusion, never a method. Included by bench/bench_accuracy.cpp only.
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "accuracy_common.hpp"
#include "kneeimu/axis_refine.hpp"
#include "kneeimu/read.hpp"

namespace {

// Derivative-free minimiser (Nelder-Mead, standard coefficients): the fused angle's RMSE is not
// smooth in the axes (the accelerometer angle's validity switches sample by sample).
std::vector<double> nelder_mead(const std::function<double(const std::vector<double>&)>& f, std::vector<double> x0,
                                double step, int max_evals) {
    const std::size_t n = x0.size();
    std::vector<std::vector<double>> p(n + 1, x0);
    std::vector<double> v(n + 1);
    for (std::size_t i = 0; i < n; ++i) p[i + 1][i] += step;
    for (std::size_t i = 0; i <= n; ++i) v[i] = f(p[i]);
    int evals = static_cast<int>(n + 1);
    auto along = [&](const std::vector<double>& c, const std::vector<double>& w, double t) {
        std::vector<double> x(n);
        for (std::size_t i = 0; i < n; ++i) x[i] = c[i] + t * (w[i] - c[i]);
        return x;
    };
    while (evals < max_evals) {
        std::vector<std::size_t> idx(n + 1);
        for (std::size_t i = 0; i <= n; ++i) idx[i] = i;
        std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
        const std::size_t best = idx[0], worst = idx[n], second = idx[n - 1];
        if (v[worst] - v[best] < 1e-7) break;
        std::vector<double> c(n, 0.0);
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t d = 0; d < n; ++d) c[d] += p[idx[i]][d] / static_cast<double>(n);
        const auto xr = along(c, p[worst], -1.0);
        const double fr = f(xr);
        ++evals;
        if (fr < v[best]) {
            const auto xe = along(c, p[worst], -2.0);
            const double fe = f(xe);
            ++evals;
            p[worst] = fe < fr ? xe : xr;
            v[worst] = std::min(fe, fr);
        } else if (fr < v[second]) {
            p[worst] = xr, v[worst] = fr;
        } else {
            const auto xc = along(c, p[worst], fr < v[worst] ? -0.5 : 0.5);
            const double fc = f(xc);
            ++evals;
            if (fc < std::min(fr, v[worst])) {
                p[worst] = xc, v[worst] = fc;
            } else {
                for (std::size_t i = 1; i <= n; ++i) {
                    p[idx[i]] = along(p[best], p[idx[i]], 0.5);
                    v[idx[i]] = f(p[idx[i]]);
                    ++evals;
                }
            }
        }
    }
    return p[static_cast<std::size_t>(std::min_element(v.begin(), v.end()) - v.begin())];
}

struct RealShank {
    std::string id;
    AlignedSegment seg;
    Calibration cal;            // today's default, calibrated from the trial
    std::vector<double> vicon;  // per trial sample [deg]
};

std::optional<RealShank> load_real_shank(const std::string& shank_file) {
    const std::string dir = std::string(KNEEIMU_SHARED_DIR) + "/data/neura-walk-left/";
    if (!std::filesystem::exists(dir)) return std::nullopt;
    const auto thigh = read_xsens_text(dir + "S02-Trial-Walk-1-000_00B40C45.txt");
    const auto shank = read_xsens_text(dir + shank_file);
    RealShank r;
    r.id = shank_file.substr(21, 8);
    r.seg = align(thigh, shank).front();
    r.cal = calibrate(r.seg, {}, {thigh.source, shank.source});
    std::ifstream in(dir + "S02-Trial-Walk-1-vicon-left-knee-flexion.csv");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) r.vicon.push_back(std::stod(line.substr(line.find(',') + 1)));
    return r;
}

// The walking bout, frames 1120-2074 (1-based).
constexpr std::size_t kBoutFrom = 1119, kBoutTo = 2074;

Metrics bout_metrics(const RealShank& r, const std::vector<KneeAngleSample>& a, std::size_t from = kBoutFrom,
                     std::size_t to = kBoutTo) {
    std::vector<double> e, ref;
    for (std::size_t k = from; k < to && k < a.size() && k < r.vicon.size(); ++k) {
        e.push_back(a[k].fused_rad * kDegPerRad);
        ref.push_back(r.vicon[k]);
    }
    return compare(e, ref);
}

// The gyroscope-only angle against Vicon over the bout, offset and a straight line removed (METHOD-NOTES).
double detrended_gyro_rmse(const RealShank& r, const std::vector<KneeAngleSample>& a) {
    Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    std::vector<double> d;
    for (std::size_t k = kBoutFrom; k < kBoutTo && k < a.size(); ++k) {
        d.push_back(a[k].gyr_rad * kDegPerRad - r.vicon[k]);
        const Eigen::Vector2d x(1.0, static_cast<double>(k - kBoutFrom));
        A += x * x.transpose();
        b += x * d.back();
    }
    const Eigen::Vector2d c = A.ldlt().solve(b);
    double se = 0;
    for (std::size_t i = 0; i < d.size(); ++i) {
        const double e = d[i] - c(0) - c(1) * static_cast<double>(i);
        se += e * e;
    }
    return std::sqrt(se / static_cast<double>(d.size()));
}

// A unit axis near j0: j0 + a e1 + b e2, normalised (no pole, unlike spherical angles).
Eigen::Vector3d tangent_axis(const Eigen::Vector3d& j0, double a, double b) {
    const Eigen::Vector3d e1 = j0.unitOrthogonal(), e2 = j0.cross(e1);
    return (j0 + a * e1 + b * e2).normalized();
}

struct OracleFit {
    Calibration cal;
    double thigh_moved_deg = 0, shank_moved_deg = 0;  // from today's axes
    std::vector<double> x;                            // the parameters (oracle_cal)
};

// x around today's axes and positions: (a1, b1, a2, b2) the axes; (a1 .. b2, o1, o2 offsets in m)
// axes and positions; (o1, o2 offsets) the positions alone.
Calibration oracle_cal(const RealShank& r, const std::vector<double>& x) {
    const bool axes = x.size() != 6;
    const Eigen::Vector3d j1 = axes ? tangent_axis(r.cal.j_thigh, x[0], x[1]) : r.cal.j_thigh;
    const Eigen::Vector3d j2 = axes ? tangent_axis(r.cal.j_shank, x[2], x[3]) : r.cal.j_shank;
    Eigen::Vector3d o1 = r.cal.o_thigh_m, o2 = r.cal.o_shank_m;
    if (x.size() >= 6) {
        const std::size_t p = axes ? 4 : 0;
        o1 += Eigen::Vector3d(x[p], x[p + 1], x[p + 2]), o2 += Eigen::Vector3d(x[p + 3], x[p + 4], x[p + 5]);
    }
    return calibration_with_axes(r.seg, r.cal, j1, j2, o1, o2);
}

OracleFit fit_oracle(const RealShank& r, const std::function<double(const Calibration&)>& cost, std::vector<double> x,
                     int evals) {
    auto f = [&](const std::vector<double>& v) { return cost(oracle_cal(r, v)); };
    // Restarts: a simplex shrinks onto one valley; starting again from its best with a fresh
    // simplex leaves a false convergence.
    for (double step : {0.2, 0.05, 0.02}) x = nelder_mead(f, x, step, evals);
    OracleFit o;
    o.cal = oracle_cal(r, x);
    o.x = x;
    auto deg = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * kDegPerRad;
    };
    o.thigh_moved_deg = deg(o.cal.j_thigh, r.cal.j_thigh);
    o.shank_moved_deg = deg(o.cal.j_shank, r.cal.j_shank);
    return o;
}

void oracle_row(const RealShank& r, const std::string& name, const OracleFit& o) {
    KneeAngleParams p;
    const auto causal = estimate_angles(r.seg, o.cal, p);
    const Metrics mc = bout_metrics(r, causal);
    const Metrics mz = bout_metrics(r, estimate_angles_zero_phase(r.seg, o.cal, p));
    // Diagnosis: the axes' elevation above the zero pose's horizontal (the level method assumes 0 for
    // both; a rigid standing pose gives them equal) and the sensors' distance from the axis.
    Eigen::Vector3d up1 = Eigen::Vector3d::Zero(), up2 = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < r.seg.size(); ++k) {
        const double t = r.seg.time_s(k);
        if (t < o.cal.quality.zero_start_s || t > o.cal.quality.zero_end_s) continue;
        up1 += r.seg.thigh_acc_m_s2[k], up2 += r.seg.shank_acc_m_s2[k];
    }
    auto elev = [](const Eigen::Vector3d& j, const Eigen::Vector3d& up) { return std::asin(j.dot(up.normalized())) * kDegPerRad; };
    auto perp = [](const Eigen::Vector3d& o, const Eigen::Vector3d& j) { return (o - o.dot(j) * j).norm() * 100; };
    fmt::print("| {} | {} | {:.1f} / {:.1f} | {:.2f} | {:.2f} ({:.3f}) | {:.2f} ({:.3f}) | {:+.1f} / {:+.1f} | {:.1f} / {:.1f} |\n", r.id,
               name, o.thigh_moved_deg, o.shank_moved_deg, detrended_gyro_rmse(r, causal), mc.rmse_offset_removed, mc.r,
               mz.rmse_offset_removed, mz.r, elev(o.cal.j_thigh, up1), elev(o.cal.j_shank, up2),
               perp(o.cal.o_thigh_m, o.cal.j_thigh), perp(o.cal.o_shank_m, o.cal.j_shank));
}

// Held out: the 10-parameter causal oracle fitted on one half of the bout and scored on the other
// (both ways; offset removed per half), against today's default on the same halves. Tells how much
// of the bound is the fit following this trial's noise (10 parameters, about 480 samples).
// positions_only: the 6 position offsets alone at today's axes.
void oracle_held_out(const RealShank& r, bool positions_only) {
    const std::size_t mid = (kBoutFrom + kBoutTo) / 2;
    const std::pair<std::size_t, std::size_t> halves[2] = {{kBoutFrom, mid}, {mid, kBoutTo}};
    double today = 0, held = 0, fitted = 0;
    for (int h = 0; h < 2; ++h) {
        const auto [f0, f1] = halves[h];
        const auto [s0, s1] = halves[1 - h];
        auto cost = [&](const Calibration& c) { return bout_metrics(r, estimate_angles(r.seg, c), f0, f1).rmse_offset_removed; };
        // The same chain as the whole-bout oracle, on this half only (no start value has seen the other).
        std::vector<double> x(6, 0.0);
        if (!positions_only) {
            x = fit_oracle(r, cost, std::vector<double>(4, 0.0), 600).x;
            x.resize(10, 0.0);
        }
        const OracleFit o = fit_oracle(r, cost, x, positions_only ? 1000 : 1500);
        const auto a = estimate_angles(r.seg, o.cal);
        held += 0.5 * bout_metrics(r, a, s0, s1).rmse_offset_removed;
        fitted += 0.5 * bout_metrics(r, a, f0, f1).rmse_offset_removed;
        today += 0.5 * bout_metrics(r, estimate_angles(r.seg, r.cal), s0, s1).rmse_offset_removed;
    }
    fmt::print("| {} | ORACLE held out: {} fitted (causal) on one half of the bout, scored on the other "
               "| - | - | {:.2f} held out ({:.2f} on the half fitted; today's default {:.2f} on the same halves) | - | - | - |\n",
               r.id, positions_only ? "positions (today's axes)" : "axes and positions", held, fitted, today);
}

// (No oracle) the standing pose's gravity in both sensors as a constraint on Seel's gyroscope fit:
// one physical axis has the same elevation above the horizontal in both frames (j1.up1 = j2.up2);
// the level method's special case is elevation 0. The hinge cost over (elevation, azimuth in each
// frame), started from today's (level) axes. Measured on the real walk only: it loses on both sensors.
Calibration standing_hinge_cal(const RealShank& r) {
    Eigen::Vector3d up1 = Eigen::Vector3d::Zero(), up2 = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < r.seg.size(); ++k) {
        const double t = r.seg.time_s(k);
        if (t >= r.cal.quality.zero_start_s && t <= r.cal.quality.zero_end_s) up1 += r.seg.thigh_acc_m_s2[k], up2 += r.seg.shank_acc_m_s2[k];
    }
    up1.normalize(), up2.normalize();
    const Eigen::Vector3d x1 = (r.cal.j_thigh - r.cal.j_thigh.dot(up1) * up1).normalized(), y1 = up1.cross(x1);
    const Eigen::Vector3d x2 = (r.cal.j_shank - r.cal.j_shank.dot(up2) * up2).normalized(), y2 = up2.cross(x2);
    std::vector<Eigen::Vector3d> g1, g2;
    for (std::size_t k = 0; k < r.seg.size(); ++k) {
        const Eigen::Vector3d a = r.seg.thigh_gyr_rad_s[k] - r.cal.quality.thigh_gyr_bias_rad_s;
        const Eigen::Vector3d b = r.seg.shank_gyr_rad_s[k] - r.cal.quality.shank_gyr_bias_rad_s;
        if (a.norm() > 0.15 || b.norm() > 0.15) g1.push_back(a), g2.push_back(b);
    }
    auto axes = [&](const std::vector<double>& x) {
        return std::make_pair(std::cos(x[2]) * (std::cos(x[0]) * x1 + std::sin(x[0]) * y1) + std::sin(x[2]) * up1,
                              std::cos(x[2]) * (std::cos(x[1]) * x2 + std::sin(x[1]) * y2) + std::sin(x[2]) * up2);
    };
    auto cost = [&](const std::vector<double>& x) {
        const auto [j1, j2] = axes(x);
        return hinge_rms_rad_s(g1, g2, j1, j2);
    };
    std::vector<double> x(3, 0.0);
    for (double step : {0.2, 0.05}) x = nelder_mead(cost, x, step, 800);
    const auto [j1, j2] = axes(x);
    return calibration_with_axes(r.seg, r.cal, j1, j2, r.cal.o_thigh_m, r.cal.o_shank_m);
}

// ORACLE, one parameter: today's (level) axes raised to a common elevation e above the standing
// pose's horizontal (same azimuths), e chosen by the causal fused angle against Vicon (0.5 deg grid).
Calibration tilted_level_oracle(const RealShank& r) {
    Eigen::Vector3d up1 = Eigen::Vector3d::Zero(), up2 = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < r.seg.size(); ++k) {
        const double t = r.seg.time_s(k);
        if (t >= r.cal.quality.zero_start_s && t <= r.cal.quality.zero_end_s) up1 += r.seg.thigh_acc_m_s2[k], up2 += r.seg.shank_acc_m_s2[k];
    }
    auto raise = [](const Eigen::Vector3d& j, const Eigen::Vector3d& up, double e) {
        const Eigen::Vector3d u = up.normalized(), h = (j - j.dot(u) * u).normalized();
        return Eigen::Vector3d(std::cos(e) * h + std::sin(e) * u);
    };
    Calibration best = r.cal;
    double best_rmse = INFINITY;
    for (double e = -30.0; e <= 30.0; e += 0.5) {
        const Calibration c = calibration_with_axes(r.seg, r.cal, raise(r.cal.j_thigh, up1, e * kRadPerDeg),
                                                    raise(r.cal.j_shank, up2, e * kRadPerDeg), r.cal.o_thigh_m, r.cal.o_shank_m);
        const double x = bout_metrics(r, estimate_angles(r.seg, c)).rmse_offset_removed;
        if (x < best_rmse) best_rmse = x, best = c;
    }
    return best;
}

OracleFit unfitted(const RealShank& r, const Calibration& c) {
    auto deg = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * kDegPerRad; };
    return OracleFit{c, deg(c.j_thigh, r.cal.j_thigh), deg(c.j_shank, r.cal.j_shank), {}};
}

void oracle_table() {
    fmt::print("\n## ORACLE (uses the Vicon reference; a bound, not a method): kneeimu's angle with the axes "
               "(and positions) that best explain Vicon\n\n");
    fmt::print("Real walk, walking bout, offset-removed RMSE [deg] (r). \"moved\": angle of the oracle axes from "
               "today's (thigh / shank) [deg]. gyro-only: the gyroscope angle with offset and a straight line "
               "removed (METHOD-NOTES' figure).\n\n");
    fmt::print("| shank | axes (positions) | moved [deg] | gyro-only detrended | causal fused (r) | zero-phase fused (r) "
               "| axis elevation in the zero pose, thigh / shank [deg] | sensor to axis, thigh / shank [cm] |\n"
               "|---|---|---|---|---|---|---|---|\n");
    for (const char* file : {"S02-Trial-Walk-1-000_00B40C44.txt", "S02-Trial-Walk-1-000_00B40BA5.txt"}) {
        const auto r = load_real_shank(file);
        if (!r) {
            fmt::print("../shared absent: oracle skipped\n");
            return;
        }
        oracle_row(*r, "today's default (no oracle)", OracleFit{r->cal, 0, 0, {}});
        const RelativeAxisFit rel = fit_relative_orientation_axes(r->seg, r->cal);
        oracle_row(*r, fmt::format("(no oracle) axes from the relative orientation (share of the relative rate about the axis {:.2f})", rel.hinge_fraction),
                   unfitted(*r, calibration_with_axes(r->seg, r->cal, rel.j_thigh, rel.j_shank, r->cal.o_thigh_m, r->cal.o_shank_m)));
        oracle_row(*r, "(no oracle) hinge fit at equal elevation in the standing pose", unfitted(*r, standing_hinge_cal(*r)));
        auto gyro = [&](const Calibration& c) { return detrended_gyro_rmse(*r, estimate_angles(r->seg, c)); };
        auto causal = [&](const Calibration& c) { return bout_metrics(*r, estimate_angles(r->seg, c)).rmse_offset_removed; };
        auto zero_phase = [&](const Calibration& c) {
            return bout_metrics(*r, estimate_angles_zero_phase(r->seg, c)).rmse_offset_removed;
        };
        const std::vector<double> axes(4, 0.0);
        oracle_row(*r, "ORACLE: today's axes raised to the common elevation that fits Vicon best (1 parameter)",
                   unfitted(*r, tilted_level_oracle(*r)));
        oracle_row(*r, "ORACLE: positions fitted by the causal fused angle (today's axes)",
                   fit_oracle(*r, causal, std::vector<double>(6, 0.0), 1000));
        const OracleFit g = fit_oracle(*r, gyro, axes, 600);
        oracle_row(*r, "ORACLE: fitted to Vicon by the gyro-only angle (today's positions)", g);
        const OracleFit c4 = fit_oracle(*r, causal, g.x, 600);
        oracle_row(*r, "ORACLE: fitted to Vicon by the causal fused angle (today's positions)", c4);
        auto widened = [](std::vector<double> x) {
            x.resize(10, 0.0);
            return x;
        };
        const OracleFit c10 = fit_oracle(*r, causal, widened(c4.x), 1500);
        oracle_row(*r, "ORACLE: fitted to Vicon by the causal fused angle (axes and positions)", c10);
        const OracleFit z10 = fit_oracle(*r, zero_phase, widened(c4.x), 1500);
        oracle_row(*r, "ORACLE: fitted to Vicon by the zero-phase fused angle (axes and positions)", z10);
        oracle_held_out(*r, false);
        oracle_held_out(*r, true);
        std::fflush(stdout);
    }
}

}  // namespace
