// Reading stage: sensor files in, ImuRecording out.
#pragma once

#include <string>

#include "kneeimu/recording.hpp"

namespace kneeimu {

struct XsensReadOptions {
    /// Sample rate to use when the file does not state it [Hz]; 0 = must come from the file
    /// (`// Update Rate:` line, else the SampleTimeFine column).
    double rate_hz = 0.0;
};

/// Reads an Xsens MT Manager text export (any delimiter: tab, comma, semicolon, space; old and
/// new headers). Columns are found by name. Throws kneeimu::Error naming the file and line for a
/// malformed file, a missing Acc_/Gyr_ column, or a rate that cannot be known.
ImuRecording read_xsens_text(const std::string& path, const XsensReadOptions& options = {});

/// Writes `rec` as an MT Manager 4.x style text export (tab-delimited, `// Update Rate:` header,
/// zero-padded wrapping PacketCounter, SampleTimeFine in 10 kHz ticks). Atomic: written to a
/// temporary file, then renamed over `path`.
void write_xsens_text(const std::string& path, const ImuRecording& rec);

}  // namespace kneeimu
