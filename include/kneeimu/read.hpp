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
///
/// - Delimiter: the most frequent of tab, ';', ',' in the header line (the first non-`//`,
///   non-blank line), else a single space. Fields are split on that one character, so consecutive
///   delimiters are empty fields. CRLF line endings, a UTF-8 BOM and blank lines are accepted.
/// - Values: blank, NaN, Inf (any case/sign) are stored as NaN. With a delimiter other than ','
///   a decimal comma ("9,81") is accepted. Any other unreadable Acc_/Gyr_ field is an error.
/// - Rate: the `// Update Rate:` line; else SampleTimeFine (10 kHz ticks, uint32 wrap): median
///   ticks per packet, refined as the mean over the steps within 5% of it; else options.rate_hz.
///   If the file gives a rate and options.rate_hz differs from it by more than 1%, that is an error.
/// - device_id: the `DeviceId:` header line, else `_XXXXXXXX.txt` (8 hex digits) in the file
///   name, else empty.
ImuRecording read_xsens_text(const std::string& path, const XsensReadOptions& options = {});

/// Writes `rec` as an MT Manager 4.x style text export (tab-delimited, `// Update Rate:` header,
/// zero-padded wrapping PacketCounter, SampleTimeFine in 10 kHz ticks). Atomic: written to a
/// temporary file, then renamed over `path`.
/// Values are written with 9 significant digits ("%.9g"), non-finite values as `NaN`. The device
/// id is not written into the file (MT Manager 4.x headers have no DeviceId line): name the file
/// `..._XXXXXXXX.txt` to keep it.
void write_xsens_text(const std::string& path, const ImuRecording& rec);

}  // namespace kneeimu
