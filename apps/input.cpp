// Shared input handling of the command line: read -> align.
#include <cmath>
#include <filesystem>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"

namespace fs = std::filesystem;

namespace kneeimu::cli {

void add_input_options(CLI::App* cmd, InputOptions& in) {
    cmd->add_option("--thigh", in.thigh, "Thigh sensor file (Xsens MT Manager text export)")->required();
    cmd->add_option("--shank", in.shank, "Shank sensor file (Xsens MT Manager text export)")->required();
    cmd->add_option("--rate", in.rate_hz, "Sample rate [Hz] for files that do not state it");
    cmd->add_option("--max-gap", in.max_gap_s, "Longest run of lost/bad samples to interpolate [s]")
        ->check(CLI::NonNegativeNumber);
    cmd->add_flag("--split", in.split, "Split at longer gaps instead of failing");
}

// An output must never overwrite an input.
void check_output(const std::string& out, const std::vector<std::string>& inputs) {
    std::error_code ec;
    const auto o = fs::weakly_canonical(out, ec);
    for (const auto& in : inputs) {
        if (!in.empty() && fs::exists(in) && fs::weakly_canonical(in, ec) == o) {
            throw Error(out, "the output would overwrite the input file " + in);
        }
    }
}

std::vector<AlignedSegment> read_pair(const InputOptions& in) {
    XsensReadOptions ro;
    ro.rate_hz = in.rate_hz;
    const ImuRecording thigh = read_xsens_text(in.thigh, ro);
    const ImuRecording shank = read_xsens_text(in.shank, ro);
    AlignOptions ao;
    ao.max_gap_s = in.max_gap_s;
    ao.split = in.split;
    return align(thigh, shank, ao);
}

std::size_t count_flag(const AlignedSegment& s, std::uint8_t f) {
    std::size_t n = 0;
    for (auto x : s.flags) n += (x & f) ? 1 : 0;
    return n;
}

const AlignedSegment& longest(const std::vector<AlignedSegment>& segs) {
    const AlignedSegment* best = &segs.front();
    for (const auto& s : segs) {
        if (s.size() > best->size()) best = &s;
    }
    return *best;
}

}  // namespace kneeimu::cli
