// Per-recording choice among the axis methods (issue 13.1) by a criterion that needs no reference:
// the agreement of the axes fitted to the two halves of the recording, or the agreement of the
// knee angles the methods give.
#pragma once

#include <string>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/calibration.hpp"

namespace kneeimu {

enum class AxisSelectCriterion {
    /// The method whose axes fitted to each half of the motion alone agree best
    /// (CalibrationQuality::split_axis_deg): a method the data pins down gives the same axes twice.
    SplitHalf,
    /// The method whose knee angle (causal default fusion) lies nearest the others' (the medoid:
    /// least median offset-removed RMS difference to the other methods' angles).
    Consensus,
};

struct AxisCandidate {
    AxisMethod method = AxisMethod::Hinge;
    bool ok = false;       ///< calibrate gave a good verdict
    double score = 0.0;    ///< the criterion's value, lower is better [deg]
    std::string problem;   ///< why it is not ok
};

struct AxisSelection {
    Calibration calibration;             ///< the chosen method's
    std::vector<AxisCandidate> candidates;
};

/// Calibrates with every method of `methods` and keeps the one the criterion prefers among those
/// with a good verdict (with options.force: among all, if none is good). Throws kneeimu::Error as
/// calibrate does when none is good and force is off.
AxisSelection calibrate_selecting_axes(const AlignedSegment& seg, const CalibrationOptions& options,
                                       AxisSelectCriterion criterion,
                                       const std::vector<AxisMethod>& methods = {AxisMethod::Hinge, AxisMethod::Level,
                                                                                 AxisMethod::Olsson, AxisMethod::Pca},
                                       std::vector<std::string> sources = {});

}  // namespace kneeimu
