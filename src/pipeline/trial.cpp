// The one trial run: read -> align -> calibrate or load -> angle (streamed) -> outputs, and the
// gait step on the angles.csv it wrote.
#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/gait_files.hpp"
#include "kneeimu/output_files.hpp"
#include "kneeimu/pipeline.hpp"

namespace fs = std::filesystem;

namespace kneeimu {

const char* to_string(Notice::Level level) { return level == Notice::Level::warning ? "warning" : "note"; }

TrialAngles::TrialAngles(ChunkSource source, const Calibration& calibration, double rate_hz,
                         const KneeAngleParams& params)
    : source_(std::move(source)), estimator_(calibration, rate_hz, params) {}

void TrialCounter::add(const AlignedSegment& seg, bool continues) {
    if (!continues) {
        if (stats.segments == 0) first_t0_s_ = seg.t0_s;
        ++stats.segments;
        segment_t0_s_ = seg.t0_s;
        segment_samples_ = 0;
    }
    segment_samples_ += seg.size();
    stats.rate_hz = seg.rate_hz;
    // The span as align() on the whole recording gives it: the last segment's end from its start.
    stats.duration_s = static_cast<double>(segment_samples_ - 1) / seg.rate_hz + segment_t0_s_ - first_t0_s_;
    stats.samples += seg.size();
    stats.lost_packets += count_flag(seg, kFlagLostPacket);
    stats.bad_values += count_flag(seg, kFlagBadValue);
}

TrialStats count_aligned(const ChunkSource& source) {
    TrialCounter c;
    std::vector<AlignedChunk> chunks;
    while (source(chunks))
        for (const auto& ch : chunks) c.add(ch.segment, ch.continues);
    return c.stats;
}

bool TrialAngles::next(const AngleSink& sink) {
    if (!source_(chunks_)) return false;
    for (const auto& ch : chunks_) {
        if (!ch.continues) estimator_.reset();  // a new segment starts afresh, as estimate_angles does
        counter_.add(ch.segment, ch.continues);
        estimate_angles(ch.segment, estimator_, angles_);
        for (const auto& a : angles_) counter_.stats.acc_undefined_samples += (a.flags & kFlagAccUndefined) ? 1 : 0;
        if (sink) sink(ch, angles_);
    }
    return true;
}

ChunkSource chunks_of(std::vector<AlignedSegment> segments) {
    auto segs = std::make_shared<std::vector<AlignedSegment>>(std::move(segments));
    auto next = std::make_shared<std::size_t>(0);
    return [segs, next](std::vector<AlignedChunk>& out) {
        out.clear();
        if (*next >= segs->size()) {
            segs->clear();
            return false;
        }
        out.push_back({std::move((*segs)[(*next)++]), false});
        return true;
    };
}

Calibration run_calibrate(const CalibrateParams& p) {
    const std::string& out = p.calibration_path;
    check_outputs({out}, {p.input.thigh_path, p.input.shank_path});
    const auto segs = read_aligned(p.input, {out});
    const Calibration cal = calibrate(longest(segs), p.options, {p.input.thigh_path, p.input.shank_path});
    save_calibration(out, cal);
    return cal;
}

bool is_mot_path(const std::string& path) {
    return path.size() >= 4 && path.compare(path.size() - 4, 4, ".mot") == 0;
}

namespace {
std::vector<std::string> angle_outputs(const AngleParams& p) {
    std::vector<std::string> outs{p.angles_path};
    outs.insert(outs.end(), p.other_outputs.begin(), p.other_outputs.end());
    return outs;
}
}  // namespace

AngleResult run_angle(const AngleParams& p) {
    check_outputs(angle_outputs(p), {p.input.thigh_path, p.input.shank_path, p.calibration_path});
    return run_angle(p, load_calibration(p.calibration_path));
}

AngleResult run_angle(const AngleParams& p, const Calibration& cal) {
    const std::string& out = p.angles_path;
    const bool mot = is_mot_path(out);
    const bool keep = p.keep || mot;  // the .mot writer needs the whole trial
    PairSources src = open_pair(p.input, angle_outputs(p));
    // Before anything is computed: a calibration of other sensors gives wrong angles silently.
    check_calibration_matches(cal, src.thigh_source(), src.shank_source(), p.calibration_path, p.force);
    AlignStream stream(*src.thigh, *src.shank, src.align);
    TrialAngles run([&stream](std::vector<AlignedChunk>& c) { return stream.next(c); }, cal, stream.rate_hz(),
                    p.angle);
    AngleResult res;
    res.calibration = cal;
    std::vector<std::vector<KneeAngleSample>> kept;
    std::string* rows = nullptr;
    const AngleSink sink = [&](const AlignedChunk& ch, const std::vector<KneeAngleSample>& angles) {
        if (rows) append_angles_csv_rows(*rows, ch.segment, angles);
        if (!keep) return;
        if (!ch.continues || res.segments.empty()) {
            res.segments.push_back(ch.segment);
            kept.push_back(angles);
        } else {
            append_segment(res.segments.back(), ch.segment);
            kept.back().insert(kept.back().end(), angles.begin(), angles.end());
        }
    };
    if (mot) {
        while (run.next(sink)) {
        }
    } else {
        write_angles_csv_streamed(out, [&](std::string& buf) {
            rows = &buf;
            return run.next(sink);
        });
    }
    for (std::size_t i = 0; i < res.segments.size(); ++i) res.tracks.push_back({&res.segments[i], std::move(kept[i])});
    if (mot) write_angles_mot(out, res.tracks, p.mot_side);  // OpenSim, flexion negative
    res.stats = run.stats();
    // After the output is written: a file that turns out bad halfway gives its one error line only.
    if (cal.quality.verdict != CalibrationVerdict::Good) {
        std::string why;
        for (const auto& problem : cal.quality.problems) why += (why.empty() ? "" : "; ") + problem;
        res.notices.push_back({Notice::Level::warning,
                               fmt::format("{}: the calibration is marked {} (kept with --force): {}", p.calibration_path,
                                           to_string(cal.quality.verdict), why.empty() ? "no reason recorded" : why)});
    }
    if (cal.rate_hz > 0 && std::abs(stream.rate_hz() - cal.rate_hz) > 0.01 * cal.rate_hz)
        res.notices.push_back({Notice::Level::note, fmt::format("trial at {:.1f} Hz, calibration recorded at {:.1f} Hz",
                                                                stream.rate_hz(), cal.rate_hz)});
    return res;
}

std::string strides_path_for(const std::string& json) {
    const fs::path p(json);
    return (p.parent_path() / (p.stem().string() + "_strides.csv")).string();
}

GaitRunResult run_gait(const GaitRunParams& p) {
    GaitRunResult r;
    r.strides_path = p.strides_path.empty() ? strides_path_for(p.gait_json_path) : p.strides_path;
    std::vector<std::string> outs{p.gait_json_path, r.strides_path};
    outs.insert(outs.end(), p.other_outputs.begin(), p.other_outputs.end());
    check_outputs(outs, {p.angles_path, p.angles_right_path});
    r.left = analyse_gait(load_gait_inputs(p.angles_path), p.gait, p.sts);
    r.left.source = p.angles_path;
    if (!p.angles_right_path.empty()) {
        r.right = analyse_gait(load_gait_inputs(p.angles_right_path), p.gait, p.sts);
        r.right->source = p.angles_right_path;
    }
    const GaitSide* right = r.right ? &*r.right : nullptr;
    // Both or neither: gait.json is not written when the strides file cannot be.
    detail::write_all_atomically(
        {gait_json_output(p.gait_json_path, r.left, right, p.gait), gait_strides_output(r.strides_path, r.left, right)});
    return r;
}

}  // namespace kneeimu
