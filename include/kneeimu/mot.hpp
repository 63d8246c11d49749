// Angle stage: the knee angle as an OpenSim motion file (.mot), to load beside IK results.
#pragma once

#include <string>
#include <vector>

#include "kneeimu/angles_csv.hpp"
#include "kneeimu/calibration.hpp"  // KneeSide

namespace kneeimu {

/// Writes an OpenSim .mot (the layout of OpenSim's IK output, e.g. subject01_walk_IK.mot):
///
///     <file stem>
///     version=1
///     nRows=<N>
///     nColumns=2
///     inDegrees=yes
///     <blank, two comment lines, blank>
///     endheader
///     time<TAB>knee_angle_r        (knee_angle_l for KneeSide::left)
///     <time s><TAB><angle deg>     one row per aligned sample, all segments in time order
///
/// Sign: OpenSim's gait2392/gait2354 models define knee_angle_r/l with flexion NEGATIVE
/// (range about -120..10 deg), so the value written is -(kneeimu's flexion-positive fused angle).
/// Time is the segment time (s since the first common sample), 8 decimals, angles 8 decimals.
/// Atomic (temporary file, then rename).
void write_angles_mot(const std::string& path, const std::vector<AngleTrack>& tracks, KneeSide side = KneeSide::right);

}  // namespace kneeimu
