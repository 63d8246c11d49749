// Calibration stage: the knee hinge axis and joint centre in each sensor's own frame, from a few
// seconds of arbitrary leg motion (Seel et al. 2012/2014; thesis 4.5), and the zero of the angle.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/align.hpp"

namespace kneeimu {

/// How the joint axes are identified.
enum class AxisMethod {
    /// Seel's gyroscope constraint alone where it agrees with anatomy (both axes within
    /// max_level_tilt_deg of horizontal in the standing zero pose), else Level.
    Auto,
    /// Seel's gyroscope constraint |g1 x j1| = |g2 x j2| (thesis Eq. 4.2), axes free on the sphere.
    Hinge,
    /// The knee axis is horizontal when standing straight: each axis is sought in the plane
    /// perpendicular to gravity of the zero pose, as the direction about which that segment
    /// turns most (principal axis of its angular rate in that plane). For gait, where flexion
    /// dominates but the knee is no perfect hinge and the plain fit drifts tens of degrees.
    Level,
    /// Olsson et al. 2020: the gyroscope constraint and the accelerometer constraint a1.j1 = a2.j2
    /// in one weighted fit on selected samples (OlssonParams), started from the Hinge fit.
    Olsson,
    /// McGrath et al. 2018: each axis is the first principal component of its segment's angular
    /// rate (gait: the knee turns mostly about its flexion axis).
    Pca,
};

/// Olsson et al. 2020's weighting and sample selection (their defaults, as in qmt).
struct OlssonParams {
    /// w0 = w_gyr / w_acc, the weight of a gyroscope residual [rad/s] against an accelerometer
    /// residual [m/s^2]; w_gyr = sqrt(w0), w_acc = 1/sqrt(w0) [(m/s^2)/(rad/s)].
    double gyr_to_acc_weight = 50.0;
    /// Most samples per residual type after selection [samples].
    std::size_t max_samples = 1000;
    /// Window of the selection filters (21 samples at 100 Hz) [s].
    double window_s = 0.21;
    /// Accelerometer residuals only where both segments' mean squared rate over the window is
    /// below this (rotational accelerations small) [rad^2/s^2].
    double max_acc_energy_rad2_s2 = 1.0;
};

/// "auto", "hinge", "level", "olsson", "pca": the names of the command line and of calibration.json.
std::string_view to_string(AxisMethod m);
/// The method of a name given by to_string; nullopt for any other text.
std::optional<AxisMethod> axis_method_from_string(std::string_view name);

/// The leg a calibration, a trial's angles and its gait analysis belong to.
enum class KneeSide { left, right };
/// "left", "right": the words of --side, calibration.json, gait.json and the strides CSV.
std::string_view to_string(KneeSide s);
/// The side of a word given by to_string; nullopt for any other text.
std::optional<KneeSide> knee_side_from_string(std::string_view name);

/// Whether a calibration passed every check.
enum class CalibrationVerdict {
    Good,  ///< every check passed
    Poor,  ///< a check failed; kept only with CalibrationOptions::force
};
/// "good", "poor".
std::string_view to_string(CalibrationVerdict v);
/// The verdict of a name given by to_string; nullopt for any other text.
std::optional<CalibrationVerdict> verdict_from_string(std::string_view name);

/// The accelerometer angle is undefined (the gyroscope alone carries the angle) where the shifted
/// acceleration's part in the joint plane is below this fraction of its length, i.e. within
/// ~asin(0.2) = 11.5 deg of the axis. The default of CalibrationOptions and KneeAngleParams [-].
inline constexpr double kDefaultMinPlaneFraction = 0.2;

struct CalibrationOptions {
    /// Most samples used by each least-squares fit; longer recordings are subsampled evenly
    /// (Seel 2012: every 3rd-10th sample suffices) [samples].
    std::size_t max_fit_samples = 3000;
    /// Start directions per axis of the gyroscope fit, spread over the sphere; all pairs are
    /// tried and the lowest cost wins, so the result does not depend on a start value [-].
    int axis_start_directions = 3;
    /// Least motion needed: samples where a segment turns faster than still_gyr_rad_s [s].
    double min_motion_s = 3.0;
    /// Still, straight-leg period that defines 0 deg [s from the first aligned sample]. When
    /// unset, the first still period of at least `min_still_s` within `zero_search_s` is used.
    std::optional<std::pair<double, double>> zero_s;
    double min_still_s = 1.0;          ///< shortest still period accepted as the zero [s]
    double zero_search_s = 20.0;       ///< the still period must start within this time [s]
    double still_gyr_rad_s = 0.15;     ///< "still": |gyr| of both sensors below this [rad/s]
    double still_acc_dev_m_s2 = 0.6;   ///< "still": | |acc| - 9.81 | below this [m/s^2]
    AxisMethod axis_method = AxisMethod::Auto;
    OlssonParams olsson;  ///< the Olsson method's weighting and sample selection
    /// Huber loss of the accelerometer-constraint fit: residuals beyond this are weighted
    /// linearly, not squared (impacts, skin motion). 0 = plain least squares. Chosen with the
    /// accuracy benchmark: 0.1-0.5 all give real RMSE 4.8 deg against 5.26 for plain least squares,
    /// simulated unchanged [m/s^2].
    double position_huber_m_s2 = 0.5;
    /// Auto: largest tilt of a Hinge axis from the zero pose's horizontal plane still accepted [deg].
    double max_level_tilt_deg = 15.0;
    /// Refusal thresholds: a calibration beyond any of them is refused (kneeimu::Error) with the
    /// reason, unless `force`, which returns it marked "poor" with the reasons listed.
    double min_segment_motion_rad_s = 0.3;  ///< RMS angular rate each segment must reach [rad/s]
    double min_relative_motion_rad_s = 0.3; ///< RMS rate of the knee's own rotation [rad/s]
    /// The knee must bend for its axis to be observable: the knee's range over the recording
    /// (flexion_p98_deg - flexion_p02_deg) must reach this. Two sensors on one segment read a few
    /// degrees of wobble (real, both shank sensors of ../shared's walk: 5.8 deg; simulated rigid
    /// knees: at most 3.4 deg); simulated calibrations bending the knee a quarter as far as usual
    /// read 14.9 deg or more (bench_calibration, 40 cases) [deg].
    double min_knee_range_deg = 10.0;
    double max_axis_sd_deg = 3.0;           ///< largest 1-sigma axis uncertainty [deg]
    double max_position_sd_m = 0.03;        ///< largest 1-sigma position uncertainty [m]
    /// The hinge model must explain the motion: RMS gyroscope-constraint residual over RMS angular
    /// rate of the motion used. A rigid hinge leaves noise only (simulation: <= 0.05); real gait
    /// with skin motion about 0.46; a recording the model cannot describe 0.7 or more
    /// (README "What kneeimu checks") [-].
    double max_residual_ratio = 0.6;
    /// The relative axis sign needs evidence: the correlation of the joint-centre accelerations
    /// along the axis (CalibrationQuality::sign_agreement) must reach this [-].
    double min_sign_agreement = 0.5;
    /// The axis components of the joint-centre accelerations are low-passed over this window
    /// before the relative sign is decided (removes skin wobble after heel strikes) [s].
    double sign_lowpass_s = 0.1;
    /// Split-half check: the axes fitted to each half of the motion alone may differ by at most
    /// this [deg], the joint-centre positions (perpendicular to the axis) by at most this [m].
    double max_split_axis_deg = 10.0;
    double max_split_position_m = 0.05;
    /// The zero period must be still: at least this share of its samples still [-].
    double min_zero_still_fraction = 0.9;
    /// A straight-leg zero leaves little hyperextension: the 2nd percentile of the knee angle over
    /// the recording may lie at most this far below 0 [deg]. More means the zero period was not a
    /// straight leg (e.g. sitting) or the flexion sign is undetermined.
    double max_hyperextension_deg = 10.0;
    /// The knee's range (flexion_p02_deg, p98) is taken from the accelerometer angle smoothed over
    /// this window (centred circular mean), so skin wobble does not read as hyperextension [s].
    double range_smoothing_s = 0.2;
    /// Thigh/shank swap: the zero pose's geometry (joint centre below the thigh sensor, above the
    /// shank sensor) of the sensor farther from the knee must not contradict the given roles by
    /// more than this cosine [-]; see CalibrationQuality::thigh_sensor_above_knee. Measured:
    /// correct roles +0.96..+1.0, swapped -0.96..-1.0 (simulation and the real walk).
    double swap_geometry_cos = 0.5;
    /// Positions shorter than this (perpendicular to the axis) do not tell above from below [m].
    double min_geometry_offset_m = 0.05;
    /// Seated zero: where a sensor lies at least this far from the knee axis, its line from the
    /// joint centre must be within acos(min_upright_cos) of vertical in the zero pose [m], [-].
    double min_upright_offset_m = 0.10;
    double min_upright_cos = 0.5;
    /// Where both sensors lie at least min_upright_offset_m from the axis, the zero pose's own
    /// geometry (CalibrationQuality::zero_pose_flexion_deg) may show at most this flexion [deg].
    double max_zero_pose_flexion_deg = 25.0;
    /// Accelerometer angles of the zero and of the range checks: see kDefaultMinPlaneFraction [-].
    double min_plane_fraction = kDefaultMinPlaneFraction;
    bool force = false;                     ///< keep a poor calibration instead of refusing it
};

/// How well a calibration is determined, for the user and for the report.
struct CalibrationQuality {
    double axis_rms_rad_s = 0.0;         ///< RMS residual of the gyroscope constraint [rad/s]
    double motion_rms_rad_s = 0.0;       ///< RMS angular rate of the motion used [rad/s]
    double position_rms_m_s2 = 0.0;      ///< RMS residual of the accelerometer constraint [m/s^2]
    double j_thigh_sd_deg = 0.0;         ///< 1-sigma uncertainty of the thigh axis direction [deg]
    double j_shank_sd_deg = 0.0;         ///< 1-sigma uncertainty of the shank axis direction [deg]
    double o_thigh_sd_m = 0.0;           ///< 1-sigma uncertainty of the thigh position (max axis) [m]
    double o_shank_sd_m = 0.0;           ///< 1-sigma uncertainty of the shank position (max axis) [m]
    double sign_agreement = 0.0;         ///< correlation of a~1.j1 and a~2.j2 after the sign choice [-1..1]
    double thigh_motion_rms_rad_s = 0.0; ///< RMS angular rate of the thigh in the samples used [rad/s]
    double shank_motion_rms_rad_s = 0.0; ///< RMS angular rate of the shank in the samples used [rad/s]
    /// RMS of the rotation of shank relative to thigh (|g1 - R g2|, R the best constant rotation):
    /// near 0 when the leg moved as one rigid piece, i.e. the knee did not bend [rad/s].
    double relative_motion_rms_rad_s = 0.0;
    /// How the axes were found (Hinge or Level; Auto only when read from a file that does not say).
    AxisMethod axis_method = AxisMethod::Auto;
    double hinge_tilt_deg = 0.0;         ///< largest tilt of the plain hinge-fit axes from horizontal [deg]
    Eigen::Vector3d thigh_gyr_bias_rad_s = Eigen::Vector3d::Zero();  ///< removed, from the zero period
    Eigen::Vector3d shank_gyr_bias_rad_s = Eigen::Vector3d::Zero();  ///< removed, from the zero period
    CalibrationVerdict verdict = CalibrationVerdict::Good;  ///< Poor only with force
    std::vector<std::string> problems;   ///< why it is poor, in words for the user
    std::size_t samples_total = 0;       ///< aligned samples in the recording
    std::size_t samples_used = 0;        ///< samples that entered the fits
    double zero_start_s = 0.0, zero_end_s = 0.0;  ///< the period that defined 0 deg [s]
    double residual_ratio = 0.0;         ///< axis_rms_rad_s / motion_rms_rad_s [-]
    /// Split-half check: largest difference between the axes (deg) and positions (m, perpendicular
    /// to the axis) fitted to the first and to the second half of the motion alone.
    double split_axis_deg = 0.0;
    double split_position_m = 0.0;
    double zero_still_fraction = 1.0;    ///< share of the zero period's samples that are still [-]
    /// Knee angle over the whole recording with this calibration: 2nd and 98th percentile [deg].
    double flexion_p02_deg = 0.0, flexion_p98_deg = 0.0;
    /// Zero-pose geometry, cosine between "up" and the sensor's offset from the joint centre (in
    /// the joint plane): +1 = the thigh sensor right above the knee / the shank sensor right below
    /// it, as when standing; -1 the opposite (sensors swapped); NaN when the offset is too short.
    double thigh_sensor_above_knee = 0.0;
    double shank_sensor_below_knee = 0.0;
    /// Knee flexion of the zero pose from its geometry alone (the lines joint centre -> sensor of
    /// thigh and shank are antiparallel when straight), give or take how far each sensor sits off
    /// its segment's line; NaN unless both sensors are at least min_upright_offset_m from the axis [deg].
    double zero_pose_flexion_deg = 0.0;
    /// Distance of each sensor from the knee axis (the observable part of o_thigh_m, o_shank_m) [m].
    double thigh_offset_m = 0.0, shank_offset_m = 0.0;
    /// The relative axis sign is decided: clear acceleration evidence (sign_agreement), or weak
    /// evidence that the knee's range confirms (the other sign swings far beyond straight).
    bool relative_sign_confirmed = true;
    /// The acceleration evidence was weak and the knee's range chose the relative sign.
    bool relative_sign_from_range = false;
};

struct Calibration {
    Eigen::Vector3d j_thigh = Eigen::Vector3d::UnitZ();  ///< unit hinge axis, thigh sensor frame
    Eigen::Vector3d j_shank = Eigen::Vector3d::UnitZ();  ///< unit hinge axis, shank sensor frame
    Eigen::Vector3d o_thigh_m = Eigen::Vector3d::Zero();  ///< joint centre to thigh sensor [m]
    Eigen::Vector3d o_shank_m = Eigen::Vector3d::Zero();  ///< joint centre to shank sensor [m]
    /// Raw accelerometer angle in the zero pose; subtracted so that the straight leg reads 0 [rad].
    double zero_offset_rad = 0.0;
    double rate_hz = 0.0;              ///< rate of the calibration recording [Hz]
    std::vector<std::string> sources;  ///< files the calibration came from
    /// Each sensor of the calibration recording (file, device id, rate): a trial with other
    /// devices is refused (check_calibration_matches).
    SensorSource thigh_sensor, shank_sensor;
    /// The leg, when the user gave it (`calibrate --side`, a batch manifest's side column): it
    /// names the .mot column and gait's side. calibration.json has it only when known.
    std::optional<KneeSide> side;
    CalibrationQuality quality;
};

/// Result of the gyroscope-constraint fit (thesis Eq. 4.2), signs not yet decided.
struct AxisFit {
    Eigen::Vector3d j1, j2;
    double rms_rad_s = 0.0;  ///< RMS of e_i = |g1 x j1| - |g2 x j2| [rad/s]
    double j1_sd_deg = 0.0, j2_sd_deg = 0.0;
};

/// Axes as the principal rotation direction of each segment in the plane perpendicular to
/// up1 / up2 (gravity in each sensor in the zero pose), from the samples given. Signs not decided.
AxisFit fit_level_axes(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s,
                       const Eigen::Vector3d& up1, const Eigen::Vector3d& up2);

/// RMS of the gyroscope-constraint residual |g1 x j1| - |g2 x j2| at given axes [rad/s].
double hinge_rms_rad_s(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s,
                       const Eigen::Vector3d& j1, const Eigen::Vector3d& j2);

/// Olsson et al. 2020 from whole recordings (bias-removed gyr [rad/s], raw acc [m/s^2]) at rate_hz,
/// started from `start` (a Hinge fit) with either relative sign. Relative sign from the fit.
AxisFit fit_olsson_axes(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s,
                        std::span<const Eigen::Vector3d> acc1_m_s2, std::span<const Eigen::Vector3d> acc2_m_s2,
                        double rate_hz, const AxisFit& start, const OlssonParams& params = {});

/// McGrath et al. 2018: first principal component of each segment's angular rate. Signs not decided.
AxisFit fit_pca_axes(std::span<const Eigen::Vector3d> gyr1_rad_s, std::span<const Eigen::Vector3d> gyr2_rad_s);

/// Fits unit axes j1, j2 to  |g1(t) x j1| = |g2(t) x j2|  on the unit sphere (Levenberg-Marquardt,
/// analytic Jacobian), from start_directions^2 start pairs, the lowest cost winning; the result is
/// one of the four sign-equivalent minima.
AxisFit fit_joint_axes(std::span<const Eigen::Vector3d> gyr1_rad_s,
                       std::span<const Eigen::Vector3d> gyr2_rad_s, int start_directions = 3);

/// Full calibration from an aligned recording of leg motion: axes, signs, positions, zero.
/// Throws kneeimu::Error when the recording is too short or has no zero period.
Calibration calibrate(const AlignedSegment& seg, const CalibrationOptions& options = {},
                      std::vector<std::string> sources = {});

/// The joint plane of each sensor (thesis Eq. 4.10): x_i = j_i x c_i, y_i = j_i x x_i, with c_i
/// the sensor axis least aligned with j_i (so it is never parallel, whatever the mounting).
struct JointPlanes {
    Eigen::Vector3d x1, y1, x2, y2;
    static JointPlanes from(const Eigen::Vector3d& j1, const Eigen::Vector3d& j2);
};

/// Accelerometer angle of one sample before zeroing (thesis 4.6.2, signed, atan2) [rad, in
/// (-pi, pi]], or NaN where it is undefined: a shifted acceleration whose part in the joint plane
/// is below `min_plane_fraction` of its length (axis near vertical) or below 1 m/s^2.
/// dgyr is the angular acceleration [rad/s^2].
double raw_acc_angle_rad(const Calibration& c, const JointPlanes& planes,
                         const Eigen::Vector3d& acc1, const Eigen::Vector3d& gyr1,
                         const Eigen::Vector3d& dgyr1, const Eigen::Vector3d& acc2,
                         const Eigen::Vector3d& gyr2, const Eigen::Vector3d& dgyr2,
                         double min_plane_fraction);

/// Angle wrapped to (-pi, pi] [rad].
double wrap_pi(double a_rad);

/// Whether a trial's sensors are the calibration's: the problems in words (empty = they match or
/// cannot be compared). Device ids that differ, or thigh and shank exchanged, are problems; files
/// and rates are not (a calibration serves many trials).
std::vector<std::string> calibration_mismatch(const Calibration& c, const SensorSource& thigh,
                                              const SensorSource& shank);
/// Whether the device ids of calibration and trial show the roles are the calibration's: both
/// calibration ids known and the trial's the same. Otherwise only RoleCheck (role_check.hpp) can tell.
bool roles_confirmed_by_device_ids(const Calibration& c, const SensorSource& thigh, const SensorSource& shank);
/// Throws kneeimu::Error(calibration_path, ...) naming both sides when calibration_mismatch finds
/// a problem, unless `force`.
void check_calibration_matches(const Calibration& c, const SensorSource& thigh, const SensorSource& shank,
                               const std::string& calibration_path, bool force);

/// calibration.json: read and write (atomic). Errors name the file and the missing field.
void save_calibration(const std::string& path, const Calibration& c);
Calibration load_calibration(const std::string& path);

}  // namespace kneeimu
