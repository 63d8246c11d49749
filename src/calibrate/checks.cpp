// The checks of a calibration (issue 12): zero-pose geometry and the refusal reasons.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <tuple>

#include <fmt/format.h>

#include "calibrate/steps.hpp"
#include "kneeimu/calibration_limits.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu::detail {

using Eigen::Vector3d;

// NaN where the offset is too short (or up too close to the axis) to tell above from below.
double offset_cosine(const Vector3d& o, const Vector3d& up, const Vector3d& j, double min_offset_m) {
    const Vector3d op = perpendicular(o, j), upp = perpendicular(up, j);
    if (op.norm() < min_offset_m || upp.norm() < 0.5) return std::numeric_limits<double>::quiet_NaN();
    return op.dot(upp) / (op.norm() * upp.norm());
}

// Knee flexion of the zero pose from its geometry alone [rad]: the lines joint centre -> thigh
// sensor and joint centre -> shank sensor are antiparallel when the leg is straight, whatever the
// zero period claims. raw_zero_rad: the raw accelerometer angle of the zero pose (how the two joint
// planes are turned against each other about the axis). Only as good as "each sensor sits near its
// segment's line" (a few cm in front or behind give 10-20 deg); NaN unless both sensors lie at
// least min_offset_m from the axis.
double zero_pose_geometric_flexion_rad(const Calibration& c, double raw_zero_rad, double min_offset_m) {
    const JointPlanes p = JointPlanes::from(c.j_thigh, c.j_shank);
    const Vector3d o1 = perpendicular(c.o_thigh_m, c.j_thigh), o2 = perpendicular(c.o_shank_m, c.j_shank);
    if (o1.norm() < min_offset_m || o2.norm() < min_offset_m) return std::numeric_limits<double>::quiet_NaN();
    const double a1 = std::atan2(o1.dot(p.y1), o1.dot(p.x1)), a2 = std::atan2(o2.dot(p.y2), o2.dot(p.x2));
    return wrap_pi(a1 + raw_zero_rad - a2 - std::numbers::pi);
}

namespace {

std::string fmt_deg_or_unbounded(double x) {
    return std::isfinite(x) ? fmt::format("{:.1f} deg", x) : std::string("unbounded");
}

// Refusal reasons, in words a clinician can act on. The limits on a figure of the fit are
// kneeimu/calibration_limits.hpp's (the report shows the same); the order here is the messages'.
std::vector<std::string> problems_of(const CalibrationQuality& q, double motion_s, const CalibrationOptions& opt) {
    namespace L = calibration_limits;
    std::vector<std::string> p;
    if (motion_s < opt.min_motion_s) {
        p.push_back(fmt::format("only {:.1f} s of leg motion (at least {:.1f} s needed): repeat the calibration, "
                                "moving the whole leg for longer",
                                motion_s, opt.min_motion_s));
    }
    if (!L::thigh_motion.kept(q, opt)) {
        p.push_back("the thigh barely moved: repeat the calibration moving the whole leg, not only the lower leg");
    }
    if (!L::shank_motion.kept(q, opt)) {
        p.push_back("the shank barely moved: repeat the calibration moving the lower leg too");
    }
    if (!L::relative_motion.kept(q, opt)) {
        p.push_back("the knee hardly bent (the leg moved as one piece): repeat the calibration, bending and "
                    "straightening the knee while moving the leg");
    }
    if (!L::knee_range.kept(q, opt)) {
        p.push_back(fmt::format("the knee bent only {:.1f} deg during the recording (at least {:.0f} deg needed to find "
                                "its axis): the two sensors may be on one segment rather than on the thigh and the "
                                "shank, or the knee was kept straight; repeat the calibration bending and "
                                "straightening the knee",
                                L::knee_range.value(q), L::knee_range.limit(opt)));
    }
    if (!L::axis_sd.kept(q, opt)) {
        p.push_back(fmt::format("the knee axis is poorly determined (uncertainty {}): repeat the calibration with "
                                "more varied leg motion",
                                fmt_deg_or_unbounded(L::axis_sd.value(q))));
    }
    if (!L::position_sd.kept(q, opt)) {
        const double pos_sd = L::position_sd.value(q);
        p.push_back(fmt::format("the joint centre is poorly determined (uncertainty {}): repeat the calibration "
                                "with faster, more varied leg motion",
                                std::isfinite(pos_sd) ? fmt::format("{:.1f} cm", kCmPerM * pos_sd)
                                                      : std::string("unbounded")));
    }
    if (!L::residual_ratio.kept(q, opt)) {
        p.push_back(fmt::format("the knee hinge model does not fit this motion (gyroscope residual {:.2f} rad/s of "
                                "{:.2f} rad/s motion, {:.0f} % > {:.0f} %): the sensors may have slipped, the motion "
                                "may be too fast for the sensors, or they are not on one leg's thigh and shank",
                                q.axis_rms_rad_s, q.motion_rms_rad_s, kPercent * L::residual_ratio.value(q),
                                kPercent * L::residual_ratio.limit(opt)));
    }
    if (!L::split_axis.kept(q, opt)) {
        p.push_back(fmt::format("the knee axis differs by {} between the two halves of the motion (at most {:.0f} "
                                "deg): the motion did not determine it; repeat the calibration with more varied leg "
                                "motion",
                                fmt_deg_or_unbounded(L::split_axis.value(q)), L::split_axis.limit(opt)));
    }
    if (!L::split_position.kept(q, opt)) {
        p.push_back(fmt::format("the joint centre differs by {:.1f} cm between the two halves of the motion (at most "
                                "{:.0f} cm): repeat the calibration with faster, more varied leg motion",
                                kCmPerM * L::split_position.value(q), kCmPerM * L::split_position.limit(opt)));
    }
    if (!(q.zero_still_fraction >= opt.min_zero_still_fraction)) {
        p.push_back(fmt::format("the zero period {:.2f}-{:.2f} s is not still ({:.0f} % of it still): name a period "
                                "of standing still with the leg straight with --zero START:END",
                                q.zero_start_s, q.zero_end_s, kPercent * q.zero_still_fraction));
    }
    if (!q.relative_sign_confirmed) {
        p.push_back(fmt::format("the direction of the shank's axis relative to the thigh's is undetermined (sign "
                                "agreement {:.2f} < {:.2f}, and the knee's range does not decide it): repeat the "
                                "calibration with faster leg motion",
                                q.sign_agreement, opt.min_sign_agreement));
    }
    if (!(q.flexion_p02_deg >= -opt.max_hyperextension_deg)) {
        p.push_back(fmt::format("the knee reads {:.0f} deg beyond straight during the recording: the zero period "
                                "{:.2f}-{:.2f} s was not a straight leg (sitting or bent?) or the direction of "
                                "flexion is undetermined; name a period of standing still with the leg straight "
                                "with --zero START:END",
                                -q.flexion_p02_deg, q.zero_start_s, q.zero_end_s));
    }
    if (std::abs(q.zero_pose_flexion_deg) > opt.max_zero_pose_flexion_deg) {
        p.push_back(fmt::format("the zero period {:.2f}-{:.2f} s does not look like a straight leg (the lines from the "
                                "joint centre to the two sensors are {:.0f} deg from straight): name a period of "
                                "standing still with the leg straight with --zero START:END",
                                q.zero_start_s, q.zero_end_s, std::abs(q.zero_pose_flexion_deg)));
    }
    // A seated (or lying) zero pose: a segment whose line from the joint centre is long enough to
    // trust lies far from vertical. Standing puts both within ~25 deg (sensors in front of or
    // behind the bone's line); sitting puts the thigh near horizontal.
    for (const auto& [name, cosine, offset] : {std::tuple{"thigh", q.thigh_sensor_above_knee, q.thigh_offset_m},
                                               std::tuple{"shank", q.shank_sensor_below_knee, q.shank_offset_m}}) {
        if (offset >= opt.min_upright_offset_m && std::abs(cosine) < opt.min_upright_cos) {
            p.push_back(fmt::format("the {} is not upright in the zero period {:.2f}-{:.2f} s (about {:.0f} deg from "
                                    "vertical: sitting?): 0 deg needs a straight leg; name a period of standing "
                                    "still with --zero START:END, or calibrate from a recording that starts standing",
                                    name, q.zero_start_s, q.zero_end_s,
                                    std::acos(std::min(1.0, std::abs(cosine))) * kDegPerRad));
        }
    }
    // The sensor farther from the joint centre gives the clearer line (on the real walk in
    // ../shared the shank's offset is 26 cm, the thigh's 7 cm and far off the thigh's line).
    const double cos_far = q.thigh_offset_m >= q.shank_offset_m ? q.thigh_sensor_above_knee : q.shank_sensor_below_knee;
    if (cos_far < -opt.swap_geometry_cos) {
        p.push_back("thigh and shank appear swapped: in the still zero pose the sensor given as the thigh is below "
                    "the knee or the one given as the shank above it; exchange --thigh and --shank");
    }
    return p;
}

}  // namespace

void judge_calibration(CalibrationQuality& q, double motion_s, const CalibrationOptions& opt, const std::string& where) {
    q.problems = problems_of(q, motion_s, opt);
    if (q.problems.empty()) return;
    q.verdict = CalibrationVerdict::Poor;
    if (!opt.force) {
        std::string all;
        for (const auto& p : q.problems) all += (all.empty() ? "" : "; ") + p;
        throw Error(where, "calibration refused: " + all + " (--force keeps it, marked poor)");
    }
}

}  // namespace kneeimu::detail
