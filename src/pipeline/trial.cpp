// The one trial run: read -> align -> calibrate or load -> angle (streamed) -> outputs, and the
// gait step on the angles.csv it wrote.
#include <algorithm>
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
#include "kneeimu/units.hpp"
#include "read/text_util.hpp"

namespace fs = std::filesystem;

namespace kneeimu {

namespace {
void tell(const ProgressFn& progress, const std::string& doing) {
    if (progress) progress(doing);
}

// "01:02:03 of the recording (372300 samples)".
std::string recording_done_text(const TrialStats& s) {
    const auto t = static_cast<long long>(s.duration_s);
    return fmt::format("{:02d}:{:02d}:{:02d} of the recording ({} samples)", t / 3600, t / 60 % 60, t % 60, s.samples);
}
}  // namespace

const char* to_string(Notice::Level level) { return level == Notice::Level::warning ? "warning" : "note"; }

namespace {
// The pairing note of a pair (pairing_notice), naming the device where both are in one file.
std::optional<Notice> pairing_notice_of(const AlignTrim& t, const SensorSource& thigh, const SensorSource& shank) {
    if (thigh.file != shank.file) return pairing_notice(t, thigh.file, shank.file);
    return pairing_notice(t, fmt::format("{} (device {})", thigh.file, thigh.device_id),
                          fmt::format("{} (device {})", shank.file, shank.device_id));
}
}  // namespace

TrialAngles::TrialAngles(ChunkSource source, const Calibration& calibration, double rate_hz,
                         const KneeAngleParams& params, bool check_roles, bool check_timing)
    : source_(std::move(source)),
      estimator_(calibration, rate_hz, params),
      checks_(calibration, rate_hz, check_roles, check_timing) {}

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
    if (!source_(chunks_)) {
        checks_.finish();
        checks_.check();  // before the caller commits anything
        return false;
    }
    for (const auto& ch : chunks_) {
        if (!ch.continues) estimator_.reset();  // a new segment starts afresh, as estimate_angles does
        counter_.add(ch.segment, ch.continues);
        estimate_angles(ch.segment, estimator_, angles_);
        checks_.add(ch.segment, ch.continues, angles_);
        for (const KneeAngleSample& a : angles_)
            counter_.stats.acc_undefined_samples += (a.flags & kFlagAccUndefined) ? 1 : 0;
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

Calibration run_calibrate(const CalibrateParams& p, std::vector<Notice>* notices) {
    const std::string& out = p.calibration_path;
    check_outputs({out}, {p.input.thigh_path, p.input.shank_path});
    // The files resolved (also from --recording or --mapping): calibration.json's sources and
    // the file messages name.
    const SensorPair files = resolve_inputs(p.input, {out});
    tell(p.progress, "reading and aligning the recording");
    AlignTrim trimmed;
    const auto segs = read_aligned(p.input, files, &trimmed);
    if (auto n = pairing_notice_of(trimmed, {files.thigh.path, files.thigh.device, 0.0},
                                {files.shank.path, files.shank.device, 0.0});
        n && notices)
        notices->push_back(std::move(*n));
    tell(p.progress, "fitting the joint axes and positions");
    Calibration cal = calibrate(longest(segs), p.options, {files.thigh.path, files.shank.path});
    cal.side = p.side;
    save_calibration(out, cal);
    return cal;
}

bool is_mot_path(const std::string& path) {
    // Any case: "T.MOT" written as angles.csv (flexion positive) would be misread as a .mot.
    return path.size() >= 4 && detail::iequals(std::string_view(path).substr(path.size() - 4), ".mot");
}

namespace {
// Samples per aligned chunk of `angle`: a chunk, its angles and its rows stay in the cache between
// the stages (16384, AlignStream's default, did not: 4 % more cpu on the one-hour walk).
constexpr std::size_t kAngleChunkSamples = 2048;

std::vector<std::string> angle_outputs(const AngleParams& p) {
    std::vector<std::string> outs{p.angles_path};
    outs.insert(outs.end(), p.other_outputs.begin(), p.other_outputs.end());
    return outs;
}
// What the side does here, said before anything is computed: a given side that contradicts the
// calibration's, one that angles.csv cannot hold, a .mot column chosen without a side.
void side_notices(const AngleParams& p, const Calibration& cal, bool mot, std::vector<Notice>& notices) {
    if (p.side && cal.side && *p.side != *cal.side)
        notices.push_back({Notice::Level::warning,
                           fmt::format("--side {} overrides the side of {} ({}): is it the other leg's calibration?",
                                       to_string(*p.side), p.calibration_path, to_string(*cal.side))});
    if (!mot && p.side)
        notices.push_back({Notice::Level::note,
                           fmt::format("--side {}: angles.csv has no side column, the side is not recorded in {} "
                                       "(it names the .mot column; for the strides give gait --side)",
                                       to_string(*p.side), p.angles_path)});
    if (mot && !p.side && !cal.side)
        notices.push_back({Notice::Level::warning,
                           fmt::format("{}: the side is unknown (no --side, none in {}): the column is knee_angle_r; "
                                       "give --side left for knee_angle_l",
                                       p.angles_path, p.calibration_path)});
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
    AlignStream stream(*src.thigh, *src.shank, src.align, kAngleChunkSamples);
    TrialAngles run([&stream](std::vector<AlignedChunk>& c) { return stream.next(c); }, cal, stream.rate_hz(),
                    p.angle, !p.force && !roles_confirmed_by_device_ids(cal, src.thigh_source(), src.shank_source()),
                    !p.force);
    AngleResult res;
    res.calibration = cal;
    res.side = p.side ? p.side : cal.side;
    side_notices(p, cal, mot, res.notices);
    std::vector<std::vector<KneeAngleSample>> kept;
    AnglesCsvRows* rows = nullptr;
    const AngleSink sink = [&](const AlignedChunk& ch, const std::vector<KneeAngleSample>& angles) {
        if (rows) rows->add(ch.segment, angles);  // formatted and written on the writer's thread
        if (p.progress) p.progress(recording_done_text(run.stats()));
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
        write_angles_csv_overlapped(out, [&](AnglesCsvRows& r) {
            rows = &r;
            return run.next(sink);
        });
    }
    for (std::size_t i = 0; i < res.segments.size(); ++i) res.tracks.push_back({&res.segments[i], std::move(kept[i])});
    if (mot) write_angles_mot(out, res.tracks, res.side.value_or(KneeSide::right));  // OpenSim, flexion negative
    res.stats = run.stats();
    for (auto& w : run.warnings()) res.notices.push_back({Notice::Level::warning, std::move(w)});
    if (auto n = pairing_notice_of(stream.trimmed(), src.thigh_source(), src.shank_source()))
        res.notices.push_back(std::move(*n));
    // After the output is written: a file that turns out bad halfway gives its one error line only.
    if (cal.quality.verdict != CalibrationVerdict::Good) {
        std::string why;
        for (const auto& problem : cal.quality.problems) why += (why.empty() ? "" : "; ") + problem;
        res.notices.push_back({Notice::Level::warning,
                               fmt::format("{}: the calibration is marked {} (kept with --force): {}", p.calibration_path,
                                           to_string(cal.quality.verdict), why.empty() ? "no reason recorded" : why)});
    }
    if (auto n = rate_mismatch_notice(stream.rate_hz(), cal)) res.notices.push_back(std::move(*n));
    return res;
}

std::string strides_path_for(const std::string& json) {
    const fs::path p(json);
    return (p.parent_path() / (p.stem().string() + "_strides.csv")).string();
}

namespace {

std::pair<double, double> time_span(const std::vector<GaitInput>& tracks) {
    if (tracks.empty() || tracks.front().time_s.empty()) return {0.0, 0.0};
    return {tracks.front().time_s.front(), tracks.back().time_s.back()};
}

// Both legs of one walk cover the same time (one station, or recorders started together, give or
// take the alignment of each pair); the symmetry of two different walks means nothing.
constexpr double kSameWalkTolerance_s = 2.0, kSameWalkFraction = 0.1;

void check_same_walk(const GaitRunParams& p, std::pair<double, double> left, std::pair<double, double> right) {
    const double longer = std::max(left.second - left.first, right.second - right.first);
    const double overlap = std::min(left.second, right.second) - std::max(left.first, right.first);
    if (longer - overlap <= std::max(kSameWalkTolerance_s, kSameWalkFraction * longer)) return;
    throw Error(p.angles_right_path,
                fmt::format("covers {:.1f}-{:.1f} s, --angles {} covers {:.1f}-{:.1f} s: not one walk recorded on both "
                            "legs (their times must agree within {:g} s or {:g} %), and the symmetry of two walks "
                            "means nothing",
                            right.first, right.second, p.angles_path, left.first, left.second, kSameWalkTolerance_s,
                            100 * kSameWalkFraction));
}

}  // namespace

GaitRunResult run_gait(const GaitRunParams& p) {
    GaitRunResult r;
    r.strides_path = p.strides_path.empty() ? strides_path_for(p.gait_json_path) : p.strides_path;
    std::vector<std::string> outs{p.gait_json_path, r.strides_path};
    outs.insert(outs.end(), p.other_outputs.begin(), p.other_outputs.end());
    check_outputs(outs, {p.angles_path, p.angles_right_path});
    const bool two = !p.angles_right_path.empty();
    if (two && p.side)
        throw UsageError("--side", "not with --angles-right: the two legs are --angles (left) and --angles-right (right)");
    tell(p.progress, fmt::format("reading {}", p.angles_path));
    std::vector<GaitInput> in = load_gait_inputs(p.angles_path);
    const auto left_span = time_span(in);
    tell(p.progress, fmt::format("gait events and strides of {}", p.angles_path));
    r.left = analyse_gait(in, p.gait, p.sts);
    in = {};  // one leg in memory at a time
    r.left.source = p.angles_path;
    r.left.side = two ? KneeSide::left : p.side;
    if (two) {
        tell(p.progress, fmt::format("reading {}", p.angles_right_path));
        in = load_gait_inputs(p.angles_right_path);
        check_same_walk(p, left_span, time_span(in));
        tell(p.progress, fmt::format("gait events and strides of {}", p.angles_right_path));
        r.right = analyse_gait(in, p.gait, p.sts);
        r.right->source = p.angles_right_path;
        r.right->side = KneeSide::right;
    }
    r.notices = gait_notices(r.left, p.gait, r.left.side ? fmt::format("{}: ", to_string(*r.left.side)) : "");
    if (r.right)
        for (auto& n : gait_notices(*r.right, p.gait, "right: ")) r.notices.push_back(std::move(n));
    tell(p.progress, "writing");
    const GaitSide* right = r.right ? &*r.right : nullptr;
    // Both or neither: gait.json is not written when the strides file cannot be.
    detail::write_all_atomically(
        {gait_json_output(p.gait_json_path, r.left, right, p.gait), gait_strides_output(r.strides_path, r.left, right)});
    return r;
}

}  // namespace kneeimu
