// Internal to the align stage.
#pragma once

#include <vector>

#include "kneeimu/align.hpp"

namespace kneeimu::detail {

/// The rate of the aligned grid (the mean); throws when the two differ by more than 0.5%.
double common_rate(const ImuRecording& thigh, const ImuRecording& shank);

}  // namespace kneeimu::detail
