// Internal to the align stage.
#pragma once

#include <vector>

#include "kneeimu/align.hpp"

namespace kneeimu::detail {

/// The rate of the aligned grid (the mean); throws when the two differ by more than 0.5%.
double common_rate(const ImuRecording& thigh, const ImuRecording& shank);

/// align(); with allow_empty, no part of >= 2 samples is an empty result instead of an error
/// (AlignStream: a chunk after a cut may hold only the cut's sample and trailing holes).
std::vector<AlignedSegment> align_segments(const ImuRecording& thigh, const ImuRecording& shank,
                                           const AlignOptions& options, bool allow_empty);

}  // namespace kneeimu::detail
