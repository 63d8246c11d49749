// Internal: outputs are written to a temporary file beside the target, then renamed, so a
// failure never leaves a half-written or half-overwritten file.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace kneeimu::detail {

/// Calls `write` with a stream on PATH.tmp-XXXX, then renames it to `path`. On any failure the
/// temporary file is removed and kneeimu::Error is thrown naming `path`.
void write_atomically(const std::string& path, const std::function<void(std::ostream&)>& write);

}  // namespace kneeimu::detail
