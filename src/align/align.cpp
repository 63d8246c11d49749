// Align stage: thigh and shank on one packet-counter grid, short holes bridged and flagged.
#include "kneeimu/align.hpp"

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "align/align_internal.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu {
namespace {

std::string at_line(const ImuRecording& r, std::size_t row) {
    if (row < r.line.size() && r.line[row] > 0) return r.source + ":" + std::to_string(r.line[row]);
    return r.source;
}

void check_recording(const ImuRecording& r, const char* role) {
    const std::size_t n = r.counter.size();
    if (r.acc_m_s2.size() != n || r.gyr_rad_s.size() != n)
        throw Error(r.source, fmt::format("{} recording has {} counters but {} acc and {} gyr samples", role, n,
                                          r.acc_m_s2.size(), r.gyr_rad_s.size()));
    if (n == 0) throw Error(r.source, fmt::format("{} recording has no samples", role));
    if (!std::isfinite(r.rate_hz) || r.rate_hz <= 0.0)
        throw Error(r.source, fmt::format("{} recording has no valid sample rate ({} Hz)", role, r.rate_hz));
    for (std::size_t i = 1; i < n; ++i)
        if (r.counter[i] <= r.counter[i - 1])
            throw Error(at_line(r, i), fmt::format("packet counter {} does not increase (previous row {})",
                                                   r.counter[i], r.counter[i - 1]));
}

}  // namespace

namespace {

bool same_file(const std::string& a, const std::string& b) {
    if (a.empty() || b.empty()) return false;
    std::error_code ec;
    const bool eq = std::filesystem::equivalent(a, b, ec);
    return ec ? a == b : eq;
}

// One sensor given twice yields a knee that never bends, or (same file, other ids) garbage: said
// at once instead of computing an angle from it.
void check_two_sensors(const ImuRecording& thigh, const ImuRecording& shank) {
    if (!thigh.device_id.empty() && thigh.device_id == shank.device_id) {
        throw Error(thigh.source, fmt::format("thigh and shank are the same sensor (device id {} in both {} and {}): "
                                              "give the thigh's and the shank's own recordings",
                                              thigh.device_id, thigh.source, shank.source));
    }
    if (thigh.device_id.empty() && shank.device_id.empty() && same_file(thigh.source, shank.source)) {
        throw Error(thigh.source, "the same file is given as thigh and as shank: give the thigh's and the shank's "
                                  "own recordings");
    }
}

}  // namespace

namespace detail {
double common_rate(const ImuRecording& thigh, const ImuRecording& shank) {
    check_two_sensors(thigh, shank);
    const double rt = thigh.rate_hz, rs = shank.rate_hz;
    if (std::abs(rt - rs) > 0.005 * std::min(rt, rs))
        throw Error(thigh.source, fmt::format("sample rate {:g} Hz differs from {:g} Hz of {} by more than 0.5%: "
                                              "thigh and shank must be recorded together at one rate",
                                              rt, rs, shank.source));
    return 0.5 * (rt + rs);
}

}  // namespace detail

std::vector<AlignedSegment> align(const ImuRecording& thigh, const ImuRecording& shank,
                                  const AlignOptions& options, AlignTrim* trimmed) {
    check_recording(thigh, "thigh");
    check_recording(shank, "shank");
    RecordingView t(thigh), s(shank);
    AlignStream stream(t, s, options, std::numeric_limits<std::size_t>::max());
    std::vector<AlignedSegment> out;
    std::vector<AlignedChunk> part;
    while (stream.next(part))
        for (auto& ch : part) {
            if (ch.continues && !out.empty())
                append_segment(out.back(), ch.segment);
            else
                out.push_back(std::move(ch.segment));
        }
    if (trimmed) *trimmed = stream.trimmed();
    return out;
}

}  // namespace kneeimu
