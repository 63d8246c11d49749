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

/// One simulated stride: heel strike to the next heel strike of the simulated leg.
struct SimStride {
    double start_s = 0.0, end_s = 0.0;  ///< [s]
    SimActivity activity = SimActivity::Level;
    /// The next stride has another activity: this stride's last 30 % (its late swing) blends
    /// into that one's curves.
    bool transition = false;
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
    Eigen::Matrix3d thigh_from_sensor, shank_from_sensor;
    /// World from sensor orientation of each sensor at every sample (incl. lost ones) [-].
    /// World frame: z up, gravity (0,0,-9.81) m/s^2, walking along +x.
    std::vector<Eigen::Quaterniond> thigh_orientation, shank_orientation;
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
