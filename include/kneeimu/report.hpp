// Write stage: results to files a researcher can load.
#pragma once

#include <string>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"

namespace kneeimu {

/// One aligned segment and its angles.
struct AngleTrack {
    const AlignedSegment* segment = nullptr;
    std::vector<KneeAngleSample> angles;
};

/// angles.csv: header `time_s,knee_flexion_deg,gyr_only_deg,acc_only_deg,shank_rate_deg_s,flags`,
/// one row per aligned sample; time from the trial's first sample; degrees, flexion positive;
/// acc_only_deg empty where undefined; flags = SampleFlag bits. Atomic.
void write_angles_csv(const std::string& path, const std::vector<AngleTrack>& tracks);

}  // namespace kneeimu
