// The project's own ground truth: a two-segment hinge (thigh, shank) with two simulated IMUs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "kneeimu/recording.hpp"

namespace kneeimu {

/// The simulated leg is a LEFT leg. Segment frames: x forward, y left (= lateral, the hinge
/// axis), z up along the segment. R_shank = R_thigh * Rot(y, theta): theta > 0 moves the foot
/// backward (anatomical flexion). Thigh length (hip to knee) 0.45 m, shank (knee to ankle) 0.43 m.
enum class SimMounting {
    /// As in the thesis: both sensors on the lateral side, sensor x up the segment, sensor z
    /// laterally outward (so j of both sensors is about (0,0,-1)), y forward; each with a
    /// misalignment of 1-4 deg about a random axis drawn from mounting_seed.
    Upright,
    /// As Upright (same misalignments) but the shank sensor turned 180 deg about its own z (in the
    /// plane of the skin): shank x points down the leg, y backward, z still laterally outward.
    UpsideDown,
    Random,  ///< uniformly random orientation of each sensor, drawn from mounting_seed
};

enum class SimMotion {
    Calibration,  ///< 2 s still straight-leg standing, then arbitrary 3D leg motion
    Walking,      ///< 2 s still standing, then steady straight walking
    SitToStand,   ///< repeated sit-to-stand from a chair (starts seated)
    StaticHold,   ///< a long hold at hold_flexion_deg (with slight sway)
    /// A stair course: 2 s still standing, then strides of stride_time_s each: 4 level-walking
    /// strides (the first two are Walking's start ramp), 6 stair-ascent strides, 4 level, 6
    /// stair-descent, then level to the end. Before a change of activity, the knee and thigh
    /// curves blend into the next stride's over the last 30 % of the stride (late swing: the leg
    /// reaches the step, so the first stair stride lands flexed, as on real stairs; C1 and
    /// smoother). A stair stride (two steps of 0.17 m) raises or lowers the hip by 0.34 m and
    /// moves it 0.56 m forward (level: 1.2 m/s); the hip velocity blends from the previous
    /// stride's over the first 30 % of a stride.
    Stairs,
};

enum class SimActivity : std::uint8_t { Level, StairAscent, StairDescent };
const char* to_string(SimActivity a);  ///< "level", "stair_ascent", "stair_descent"
const char* to_string(SimMotion m);    ///< "calibration", "walking", "sit_to_stand", "static_hold", "stairs"
const char* to_string(SimMounting m);  ///< "upright", "upside_down", "random"

/// One simulated stride: heel strike to the next heel strike of the simulated leg.
struct SimStride {
    double start_s = 0.0, end_s = 0.0;  ///< [s]
    SimActivity activity = SimActivity::Level;
    /// The next stride has another activity: this stride's last 30 % (its late swing) blends
    /// into that one's curves.
    bool transition = false;
};

/// Which leg is simulated. The right leg is the mirror image of the left in the walker's
/// sagittal plane (world y -> -y): the same motion, and each sensor at the mirrored place with
/// its housing mirrored too (sensor y reversed, so the frame stays right-handed; e.g. Upright:
/// x up, z laterally outward = the walker's right, y backward). See SimTruth for the signs.
enum class SimSide : std::uint8_t { Left, Right };
const char* to_string(SimSide s);  ///< "left", "right"

/// What the basic model leaves out: MEMS sensor errors beyond white noise and a drifting bias,
/// soft tissue between sensor and bone, sample-time jitter and stride-to-stride variability. All
/// are off (0) by default, so a default SimConfig gives the recordings it always gave (each item
/// draws from its own random stream, so turning one on changes nothing else). mtw() is the preset.
struct SimRealism {
    // --- sensor errors, drawn per sensor from noise_seed; added to SimConfig's gyr_noise_rad_s,
    // gyr_bias_rad_s, acc_noise_m_s2 ------------------------------------------------------------
    /// White gyroscope noise density. The output is the mean over the sample interval (Xsens SDI),
    /// so the per-sample std is density * sqrt(rate_hz / 2) [rad/s/sqrt(Hz)].
    double gyr_noise_density_rad_s_sqrt_hz = 0.0;
    /// White accelerometer noise density, per-sample std = density * sqrt(rate_hz / 2) [m/s^2/sqrt(Hz)].
    double acc_noise_density_m_s2_sqrt_hz = 0.0;
    /// In-run gyroscope bias: a first-order Gauss-Markov process of this stationary std per axis,
    /// correlation time bias_correlation_s [rad/s].
    double gyr_bias_instability_rad_s = 0.0;
    double acc_bias_m_s2 = 0.0;               ///< turn-on accelerometer bias, std per axis [m/s^2]
    double acc_bias_instability_m_s2 = 0.0;   ///< in-run accelerometer bias (as the gyroscope's) [m/s^2]
    double bias_correlation_s = 100.0;        ///< correlation time of both in-run biases [s]
    /// Scale-factor error of each axis, std (0.002 = 0.2 %); measured = C * true with C = I +
    /// diag(scale) + off-diagonal misalignment [-].
    double gyr_scale_error = 0.0, acc_scale_error = 0.0;
    /// Non-orthogonality of the sensing axes: std of each off-diagonal entry of C [rad].
    double axis_misalignment_rad = 0.0;

    // --- soft tissue: after every heel strike (Walking, Stairs) each sensor wobbles on its
    // segment, a damped oscillation of its position and orientation relative to the segment,
    // C3-smooth (onset over 15 ms, faded out after 4 decay times), seen by its own gyroscope and
    // accelerometer (the sensor's rate and acceleration are those of the wobbling sensor) --------
    /// Amplitude (envelope at the heel strike) of the displacement relative to the segment,
    /// along a random direction per sensor; each heel strike scales it by 0.7-1.3 [m].
    double tissue_displacement_m = 0.0;
    double tissue_rotation_rad = 0.0;    ///< the same for the rotation, about a random axis per sensor [rad]
    /// Frequency range of the wobble; each sensor draws its own frequency in it [Hz].
    double tissue_freq_lo_hz = 12.0, tissue_freq_hi_hz = 18.0;
    double tissue_decay_s = 0.05;        ///< e-folding time of the wobble's amplitude [s]

    // --- timing ---------------------------------------------------------------------------------
    /// Each sample is taken at t_k + jitter (std, clipped to +-0.4 sample periods; each sensor its
    /// own) while counters and time stamps stay nominal t_k = k / rate_hz [s].
    double sample_jitter_s = 0.0;

    // --- gait variability (Walking): smooth, from noise_seed ------------------------------------
    double stride_time_cv = 0.0;     ///< stride-to-stride variation of the stride time, relative std [-]
    double knee_amplitude_cv = 0.0;  ///< stride-to-stride variation of the knee curve's amplitude, relative std [-]

    /// An Xsens MTw Awinda-like sensor on a walker (figures and sources in simulate.cpp):
    /// gyroscope 0.01 deg/s/sqrt(Hz), in-run bias 10 deg/h; accelerometer 200 ug/sqrt(Hz), turn-on
    /// bias 5 mg, in-run 0.1 mg; scale 0.2 %, axes 0.1 deg; soft tissue 2 mm and 2 deg at 12-18 Hz
    /// decaying in 0.05 s; jitter 0.5 ms; stride time 3 %, knee amplitude 5 %.
    static SimRealism mtw();
};

struct SimConfig {
    SimMotion motion = SimMotion::Walking;
    double duration_s = 30.0;       ///< length of the recording [s]
    double rate_hz = 100.0;         ///< sample rate [Hz]
    SimMounting mounting = SimMounting::Upright;
    /// Seeds the mounting (sensor orientations and positions). The same seed gives the same
    /// mounting in every recording, so a calibration and a trial can share one.
    std::uint64_t mounting_seed = 1;
    std::uint64_t noise_seed = 1;   ///< seeds noise, bias and packet loss
    double gyr_noise_rad_s = 0.005;         ///< white gyroscope noise, std per axis [rad/s]
    double gyr_bias_rad_s = 0.005;          ///< initial gyroscope bias, std per axis [rad/s]
    double gyr_bias_walk_rad_s2 = 1e-4;     ///< bias random walk, std per axis per sqrt(s) [rad/s/sqrt(s)]
    double acc_noise_m_s2 = 0.05;           ///< white accelerometer noise, std per axis [m/s^2]
    double packet_loss = 0.0;               ///< probability that a packet of a sensor is lost [0..1]
    double start_flexion_deg = 0.0;         ///< Walking, Stairs: knee flexion while standing at the start [deg]
    double hold_flexion_deg = 55.0;         ///< StaticHold: knee flexion held [deg]
    double stride_time_s = 1.1;             ///< Walking, Stairs: duration of one gait cycle [s]
    /// Calibration: scale of the thigh's rotation and the hip's travel (0 = the thigh stays still
    /// while the shank swings) [-].
    double thigh_motion_scale = 1.0;
    /// Calibration: scale of the knee's bending (0 = the leg moves as one rigid piece); Walking:
    /// scale of the gait knee curve (e.g. 0.8: a stiffer knee, peak swing 50 instead of 62.5 deg) [-].
    double knee_motion_scale = 1.0;
    std::uint16_t first_counter = 65000;    ///< PacketCounter of the first sample (tests wrap-around)
    SimSide side = SimSide::Left;           ///< which leg (the right is the left's mirror image)
    SimRealism realism;                     ///< all off by default

    /// The default configuration with realistic MTw-like sensors (SimRealism::mtw(), turn-on
    /// gyroscope bias 0.5 deg/s std per axis, no legacy per-sample noise or bias random walk).
    static SimConfig realistic();
};

/// What the simulated recordings really hold, in each sensor's own frame.
struct SimTruth {
    /// Unit hinge axis in each sensor frame, signed so that the flexion rate is
    /// gyr_thigh . j_thigh - gyr_shank . j_shank (kneeimu's convention) [-].
    Eigen::Vector3d j_thigh, j_shank;
    Eigen::Vector3d o_thigh_m, o_shank_m;  ///< joint centre to sensor [m]
    std::vector<double> time_s;            ///< time of every sample from the first [s]
    std::vector<double> knee_flexion_rad;  ///< true knee flexion at every sample [rad]
    std::vector<double> heel_strike_s;     ///< Walking, Stairs: true initial contacts [s]
    /// Stairs (and Walking, all level): every stride between consecutive heel_strike_s.
    std::vector<SimStride> strides;
    std::vector<double> stand_up_s;        ///< SitToStand: times each stand-up starts [s]
    /// Mounting rotations: segment frame from sensor frame (M1, M2) [-]. The hinge axis is the
    /// segments' y axis, so j_thigh = -M1^T e_y, j_shank = -M2^T e_y.
    /// Right leg (SimSide::Right): the segment frames are the left's mirrored, P R P with
    /// P = diag(1,-1,1) (x forward, y to the walker's left = medial, z up), the mounting is
    /// M' = P M Q with Q = diag(1,-1,1) (M the left leg's from the same mounting_seed), so the
    /// same formulas hold: j' = -M'^T e_y = -Q j, o' = Q o, gyr' = -Q gyr, acc' = Q acc, and the
    /// flexion (rate gyr_thigh . j_thigh - gyr_shank . j_shank) is positive on both legs. On both
    /// legs j points to the walker's right (medial on the left leg, lateral on the right).
    /// With soft tissue these are the sensor's rest mounting; it wobbles about it.
    Eigen::Matrix3d thigh_from_sensor, shank_from_sensor;
    /// World from sensor orientation of each sensor at every sample (incl. lost ones), at the
    /// nominal time_s, wobble included [-]. World frame: z up, gravity (0,0,-9.81) m/s^2, walking
    /// along +x.
    std::vector<Eigen::Quaterniond> thigh_orientation, shank_orientation;
    /// World position of each sensor at the nominal time_s, wobble included [m].
    std::vector<Eigen::Vector3d> thigh_position_m, shank_position_m;
    /// When each sample was really taken (time_s plus the jitter) [s].
    std::vector<double> thigh_sample_time_s, shank_sample_time_s;
    /// Each sensor's constant errors (SimRealism; identity and zero when off): measured =
    /// sensitivity * true + bias + in-run bias + noise. The gyroscope bias includes
    /// SimConfig::gyr_bias_rad_s's turn-on draw, before any random walk or in-run drift [-], [rad/s], [m/s^2].
    Eigen::Matrix3d thigh_gyr_sensitivity, shank_gyr_sensitivity, thigh_acc_sensitivity, shank_acc_sensitivity;
    Eigen::Vector3d thigh_gyr_bias_rad_s, shank_gyr_bias_rad_s, thigh_acc_bias_m_s2, shank_acc_bias_m_s2;
    SimConfig config;  ///< the configuration that produced this recording
};

struct SimResult {
    ImuRecording thigh, shank;  ///< lost packets are absent rows (counter gaps)
    SimTruth truth;
};

SimResult simulate(const SimConfig& config);

/// Writes PREFIX_thigh.txt and PREFIX_shank.txt (Xsens text), PREFIX_truth.csv
/// (time_s,knee_flexion_deg) and PREFIX_truth.json (axes and positions in each sensor frame).
void write_simulation(const SimResult& sim, const std::string& prefix);

}  // namespace kneeimu
