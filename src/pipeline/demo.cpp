// The demo: simulate, calibrate, angles compared with the truth, gait, report; every step the
// same library call the command of that step makes.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include <fmt/format.h>

#include "kneeimu/pipeline.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"

namespace fs = std::filesystem;

namespace kneeimu {
namespace {

// RMSE of the angles against the simulated truth, matched by time [deg].
double rmse_deg(const AngleResult& run, const SimTruth& truth, double from_s) {
    const double rate = run.segments.front().rate_hz;
    double se = 0;
    std::size_t n = 0;
    for (const auto& t : run.tracks) {
        for (std::size_t k = 0; k < t.angles.size(); ++k) {
            const double time = t.segment->time_s(k);
            const auto idx = static_cast<std::size_t>(std::llround(time * rate));
            if (time < from_s || idx >= truth.knee_flexion_rad.size()) continue;
            const double e = (t.angles[k].fused_rad - truth.knee_flexion_rad[idx]) * kDegPerRad;
            se += e * e;
            ++n;
        }
    }
    return n ? std::sqrt(se / static_cast<double>(n)) : NAN;
}

double axis_error_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::min(1.0, std::abs(a.dot(b)))) * kDegPerRad;
}

}  // namespace

void run_demo(const std::string& dir, const DemoPrint& print) {
    fs::create_directories(dir);
    print(fmt::format("kneeimu demo: simulated calibration and walking trial, outputs in {}/\n", dir));
    SimConfig cal_cfg;
    cal_cfg.motion = SimMotion::Calibration;
    cal_cfg.duration_s = 20.0;
    cal_cfg.mounting = SimMounting::Random;
    cal_cfg.mounting_seed = 7;
    cal_cfg.noise_seed = 11;
    cal_cfg.packet_loss = 0.01;
    SimConfig trial_cfg = cal_cfg;
    trial_cfg.motion = SimMotion::Walking;
    trial_cfg.duration_s = 30.0;
    trial_cfg.noise_seed = 12;
    const std::string cal_prefix = dir + "/calibration", trial_prefix = dir + "/walk";
    write_simulation(simulate(cal_cfg), cal_prefix);
    const SimResult trial = simulate(trial_cfg);
    write_simulation(trial, trial_prefix);
    print(fmt::format("1. simulated: {0}_thigh.txt, {0}_shank.txt (20 s calibration motion, random mounting, 1 % "
                      "packet loss) and {1}_thigh.txt, {1}_shank.txt (30 s walking), with truth files\n",
                      cal_prefix, trial_prefix));

    CalibrateParams cp;
    cp.input.thigh_path = cal_prefix + "_thigh.txt";
    cp.input.shank_path = cal_prefix + "_shank.txt";
    cp.calibration_path = dir + "/calibration.json";
    // The simulated leg: calibration.json records it, gait's strides carry it.
    const KneeSide side = cal_cfg.side == SimSide::Right ? KneeSide::right : KneeSide::left;
    cp.side = side;
    print(fmt::format("2. kneeimu calibrate --thigh {} --shank {} --side {} -o {}\n", cp.input.thigh_path,
                      cp.input.shank_path, to_string(side), cp.calibration_path));
    const Calibration cal = run_calibrate(cp);
    print(fmt::format("calibration written to {}\n", cp.calibration_path) + calibration_text(cal));
    print(fmt::format("   axis error against the simulated truth: thigh {:.2f} deg, shank {:.2f} deg\n",
                      axis_error_deg(cal.j_thigh, trial.truth.j_thigh), axis_error_deg(cal.j_shank, trial.truth.j_shank)));

    AngleParams ap;
    ap.input.thigh_path = trial_prefix + "_thigh.txt";
    ap.input.shank_path = trial_prefix + "_shank.txt";
    ap.calibration_path = cp.calibration_path;
    ap.angles_path = dir + "/angles.csv";
    ap.keep = true;
    print(fmt::format("3. kneeimu angle --calibration {0}/calibration.json --thigh {1} --shank {2} -o {0}/angles.csv\n",
                      dir, ap.input.thigh_path, ap.input.shank_path));
    const AngleResult run = run_angle(ap);
    for (const auto& n : run.notices) print(fmt::format("kneeimu: {}: {}\n", to_string(n.level), n.text), true);
    print(angle_result_text(ap.angles_path, run.stats));
    print(fmt::format("   knee flexion RMSE against the simulated truth: {:.2f} deg (whole trial), {:.2f} deg "
                      "(walking, after 4 s)\n",
                      rmse_deg(run, trial.truth, 0.0), rmse_deg(run, trial.truth, 4.0)));

    GaitRunParams gp;
    gp.angles_path = ap.angles_path;
    gp.gait_json_path = dir + "/gait.json";
    gp.side = side;
    print(fmt::format("4. kneeimu gait --angles {0}/angles.csv --side {1} -o {0}/gait.json\n", dir, to_string(side)));
    const GaitRunResult g = run_gait(gp);
    print(fmt::format("   {} strides ({} excluded), cadence {:.1f} steps/min, peak swing flexion {:.1f} deg; written to "
                      "{}/gait.json and {}/gait_strides.csv\n",
                      g.left.strides.size(), g.left.excluded.size(), g.left.cadence_steps_per_min,
                      g.left.peak_swing_flexion_deg.mean, dir, dir));

    print(fmt::format("5. kneeimu report --angles {0}/angles.csv --gait {0}/gait.json --calibration "
                      "{0}/calibration.json -o {0}/report.html\n   ",
                      dir));
    ReportInputs r;
    r.angles_csv = ap.angles_path;
    r.gait_json = gp.gait_json_path;
    r.calibration_json = cp.calibration_path;
    r.title = "kneeimu demo (simulated walking)";
    print(report_text(write_report(r, dir + "/report.html")));
    print(fmt::format("   open {}/report.html in a browser (works offline; print it for a PDF)\n", dir));
}

}  // namespace kneeimu
