// The text the commands print about their results (the library formats, the command prints).
#include <csignal>
#include <algorithm>
#include <filesystem>
#include <cmath>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/pipeline.hpp"

namespace kneeimu {
namespace {

std::string fmt_sd_deg(double x) { return std::isfinite(x) ? fmt::format("{:.2f} deg", x) : "undetermined"; }
std::string fmt_sd_cm(double x) { return std::isfinite(x) ? fmt::format("{:.2f} cm", 100 * x) : "undetermined"; }
std::string json_num(double v) { return std::isfinite(v) ? fmt::format("{}", v) : "null"; }

}  // namespace

std::string calibration_text(const Calibration& c) {
    const auto& q = c.quality;
    std::string s;
    auto out = std::back_inserter(s);
    // "noise": the SD is the fit's noise alone; a bias (soft tissue, a walk's single-axis motion)
    // is not in it (README, "What the checks do not see").
    fmt::format_to(out, "  axis thigh  [{:+.4f} {:+.4f} {:+.4f}]  +- {} (1 SD, noise)\n", c.j_thigh.x(), c.j_thigh.y(),
                   c.j_thigh.z(), fmt_sd_deg(q.j_thigh_sd_deg));
    fmt::format_to(out, "  axis shank  [{:+.4f} {:+.4f} {:+.4f}]  +- {} (1 SD, noise)\n", c.j_shank.x(), c.j_shank.y(),
                   c.j_shank.z(), fmt_sd_deg(q.j_shank_sd_deg));
    fmt::format_to(out, "  pos thigh   [{:+.1f} {:+.1f} {:+.1f}] cm  +- {}\n", 100 * c.o_thigh_m.x(),
                   100 * c.o_thigh_m.y(), 100 * c.o_thigh_m.z(), fmt_sd_cm(q.o_thigh_sd_m));
    fmt::format_to(out, "  pos shank   [{:+.1f} {:+.1f} {:+.1f}] cm  +- {}\n", 100 * c.o_shank_m.x(),
                   100 * c.o_shank_m.y(), 100 * c.o_shank_m.z(), fmt_sd_cm(q.o_shank_sd_m));
    fmt::format_to(out, "  residual    gyroscope {:.3f} rad/s of {:.3f} rad/s motion, accelerometer {:.3f} m/s^2\n",
                   q.axis_rms_rad_s, q.motion_rms_rad_s, q.position_rms_m_s2);
    fmt::format_to(out, "  motion      thigh {:.2f} rad/s, shank {:.2f} rad/s, knee's own rotation {:.2f} rad/s (RMS)\n",
                   q.thigh_motion_rms_rad_s, q.shank_motion_rms_rad_s, q.relative_motion_rms_rad_s);
    fmt::format_to(out, "  used        {} of {} samples ({:.0f} %); zero from {:.2f} s to {:.2f} s\n", q.samples_used,
                   q.samples_total,
                   100.0 * static_cast<double>(q.samples_used) / static_cast<double>(q.samples_total), q.zero_start_s,
                   q.zero_end_s);
    fmt::format_to(out, "  axes by     {} ({})\n", to_string(q.axis_method),
                   q.axis_method == AxisMethod::Level
                       ? fmt::format("the plain hinge fit tilted {:.0f} deg from horizontal in standing: not anatomical",
                                     q.hinge_tilt_deg)
                       : std::string("Seel's gyroscope constraint"));
    fmt::format_to(out,
                   "  checks      hinge residual {:.0f} % of the motion; halves of the motion agree within {:.1f} deg "
                   "(axes) and {:.1f} cm (positions); relative sign {} (agreement {:.2f}); zero period {:.0f} % still; "
                   "knee range {:.0f} to {:.0f} deg\n",
                   100 * q.residual_ratio, q.split_axis_deg, 100 * q.split_position_m,
                   !q.relative_sign_confirmed   ? "undetermined"
                   : q.relative_sign_from_range ? "from the knee's range"
                                                : "from the accelerations",
                   q.sign_agreement, 100 * q.zero_still_fraction, q.flexion_p02_deg, q.flexion_p98_deg);
    fmt::format_to(out, "  verdict     {}\n", to_string(q.verdict));
    for (const auto& p : q.problems) fmt::format_to(out, "    - {}\n", p);
    return s;
}

namespace {

/// A trial without an accepted stride: say so and what was found instead, never "cadence nan".
std::string no_walking_text(const GaitSide& s, const std::string& name) {
    const auto swings = static_cast<std::size_t>(std::count_if(
        s.events.begin(), s.events.end(), [](const GaitEvent& e) { return e.type == GaitEventType::MidSwing; }));
    std::string t = fmt::format("{}no walking bout found ({} swing peak(s) passed --min-swing-peak and "
                                "--min-swing-flexion{}); ",
                                name, swings,
                                s.excluded.empty() ? "" : fmt::format(", {} stride(s) excluded", s.excluded.size()));
    const std::size_t reps = s.sit_to_stand.repetitions.size();
    if (reps > 0) t += fmt::format("found instead: {} sit-to-stand repetition(s)", reps);
    else t += "no sit-to-stand repetition either: a still or non-walking trial";
    if (reps >= 5) t += fmt::format(", five-times sit-to-stand {:.1f} s", s.sit_to_stand.five_times_sit_to_stand_s);
    return t + "\n";
}

}  // namespace

std::string gait_side_text(const GaitSide& s, const std::string& name) {
    if (s.strides.empty()) return no_walking_text(s, name);
    std::string t = fmt::format(
        "{}{} strides in {} walking bout(s) ({} excluded), cadence {:.1f} steps/min, stride time {:.3f} s, "
        "stance {:.1f} %, peak swing flexion {:.1f} deg; {} sit-to-stand repetition(s)\n",
        name, s.strides.size(), s.bout_count, s.excluded.size(), s.cadence_steps_per_min, s.stride_time_s.mean,
        s.stance_percent.mean, s.peak_swing_flexion_deg.mean, s.sit_to_stand.repetitions.size());
    if (s.strides.size() != static_cast<std::size_t>(s.level_stride_count))
        t += fmt::format("{}summaries over the {} level strides; {} stair-ascent, {} stair-descent stride(s)\n", name,
                         s.level_stride_count, s.stair_ascent.stride_count, s.stair_descent.stride_count);
    for (const auto& b : s.stair_bouts)
        t += fmt::format("{}{} {:.2f}-{:.2f} s: {} strides, peak flexion {:.1f} deg\n", name, to_string(b.type),
                         b.start_s, b.end_s, b.stride_count, b.peak_flexion_deg);
    return t;
}

std::vector<Notice> gait_notices(const GaitSide& s, const GaitParams& params, const std::string& prefix) {
    // A stance bump may pass the swing tests now and then; strides shorter than min_stride_s make
    // every other peak such a one (0.55 s strides had read as 33 stair descents of 1.1 s).
    constexpr double kCloseShare = 0.2;  // close peaks per mid-swing beyond which it is the gait [-]
    std::vector<Notice> out;
    const auto swings = std::count_if(s.events.begin(), s.events.end(),
                                      [](const GaitEvent& e) { return e.type == GaitEventType::MidSwing; });
    if (s.close_swing_peaks >= 3 && static_cast<double>(s.close_swing_peaks) >= kCloseShare * static_cast<double>(swings))
        out.push_back({Notice::Level::warning,
                       fmt::format("{}{} swing peaks came within --min-stride ({:g} s) of the swing before and were not "
                                   "taken as swings ({} were): strides shorter than {:g} s (running, a very fast "
                                   "cadence) are not analysed, and each stride reported may span two; if these are "
                                   "strides, lower --min-stride",
                                   prefix, s.close_swing_peaks, params.min_stride_s, swings, params.min_stride_s)});
    if (params.polarity == SwingPolarity::Auto && s.polarity == SwingPolarity::Negative)
        out.push_back({Notice::Level::note,
                       fmt::format("{}the shank rate's swing peaks point down, so it was analysed with --polarity "
                                   "negative (kneeimu's angles have them up for either leg: an angles.csv of another "
                                   "sign convention?)",
                                   prefix)});
    return out;
}

std::optional<Notice> rate_mismatch_notice(double trial_rate_hz, const Calibration& cal) {
    if (!(cal.rate_hz > 0) || !(std::abs(trial_rate_hz - cal.rate_hz) > 0.01 * cal.rate_hz)) return std::nullopt;
    return Notice{Notice::Level::note,
                  fmt::format("trial at {:.1f} Hz, calibration recorded at {:.1f} Hz", trial_rate_hz, cal.rate_hz)};
}

std::optional<Notice> pairing_notice(const AlignTrim& t, const std::string& thigh_file,
                                     const std::string& shank_file) {
    std::string first_rows;
    if (t.paired_from_first_rows)
        first_rows = fmt::format("{} has {} and {} {}: they share no time, so their first rows were taken as "
                                 "simultaneous (if one sensor started later, its samples are paired at the wrong "
                                 "instants)",
                                 thigh_file, counter_origin_name(t.thigh_origin), shank_file,
                                 counter_origin_name(t.shank_origin));
    std::vector<std::string> parts;
    // "the first 0.50 s (50 packets) of S.txt (before T.txt starts)"
    auto part = [&](std::int64_t packets, const char* which, const std::string& file, const char* when,
                    const std::string& other, const char* does) {
        if (packets <= 0 || static_cast<double>(packets) / t.rate_hz < kPartialOverlapNoteMin_s) return;
        parts.push_back(fmt::format("the {} {:.2f} s ({} packet{}) of {} ({} {} {})", which,
                                    static_cast<double>(packets) / t.rate_hz, packets, packets == 1 ? "" : "s", file,
                                    when, other, does));
    };
    if (t.any() && t.rate_hz > 0) {
        part(t.thigh_start_packets, "first", thigh_file, "before", shank_file, "starts");
        part(t.shank_start_packets, "first", shank_file, "before", thigh_file, "starts");
        part(t.thigh_end_packets, "last", thigh_file, "after", shank_file, "ends");
        part(t.shank_end_packets, "last", shank_file, "after", thigh_file, "ends");
    }
    if (parts.empty() && first_rows.empty()) return std::nullopt;
    std::string text = first_rows;
    if (!parts.empty()) {
        std::string list;
        for (std::size_t i = 0; i < parts.size(); ++i)
            list += (i == 0 ? "" : i + 1 == parts.size() ? " and " : ", ") + parts[i];
        const bool one = parts.size() == 1;
        text += fmt::format("{}{} {} not in both recordings and {} left out; time 0 is the first sample of both",
                            text.empty() ? "" : "; ", list, one ? "is" : "are", one ? "was" : "were");
    }
    return Notice{Notice::Level::note, std::move(text)};
}

std::string angle_result_text(const std::string& angles_path, const TrialStats& s) {
    return fmt::format("angles written to {}: {} samples in {} segment(s); {} lost packets and {} bad values "
                       "interpolated; {} samples gyroscope-only\n",
                       angles_path, s.samples, s.segments, s.lost_packets, s.bad_values, s.acc_undefined_samples);
}

std::string report_text(const ReportFiles& f) {
    return fmt::format("report written to {} (figures {}{}{})\n", f.html, f.angle_svg, f.cycle_svg.empty() ? "" : ", ",
                       f.cycle_svg);
}

// By hand, not nlohmann-json: `info --json`'s numbers are the shortest round-trip text ("100", not
// "100.0") and its layout is what scripts already parse.
std::string json_string(const std::string& s) {
    std::string r = "\"";
    for (unsigned char c : s) {
        if (c == '"') r += "\\\"";
        else if (c == '\\') r += "\\\\";
        else if (c == '\n') r += "\\n";
        else if (c == '\t') r += "\\t";
        else if (c < 0x20) r += fmt::format("\\u{:04x}", c);
        else r += static_cast<char>(c);
    }
    return r + "\"";
}

std::string file_summary_json(const FileSummary& s) {
    std::string j = fmt::format("{{\"path\": {}, \"format\": {}, \"notes\": [", json_string(s.path),
                                json_string(format_name(s.format)));
    for (std::size_t i = 0; i < s.notes.size(); ++i) j += (i ? ", " : "") + json_string(s.notes[i]);
    j += "], \"devices\": [";
    for (std::size_t i = 0; i < s.devices.size(); ++i) {
        const auto& d = s.devices[i];
        j += fmt::format("{}{{\"device_id\": {}, \"label\": {}, \"rate_hz\": {}, \"rate_origin\": {}, \"channels\": [",
                         i ? ", " : "", json_string(d.device_id), json_string(d.label), json_num(d.rate_hz),
                         json_string(d.rate_origin));
        for (std::size_t k = 0; k < d.channels.size(); ++k) j += (k ? ", " : "") + json_string(d.channels[k]);
        j += fmt::format("], \"samples\": {}, \"first_counter\": {}, \"last_counter\": {}, \"duration_s\": {}, "
                         "\"lost_packets\": {}, \"bad_values\": {}, \"readable\": {}, \"note\": {}}}",
                         d.samples, d.first_counter, d.last_counter, json_num(d.duration_s), d.lost_packets,
                         d.bad_values, d.readable ? "true" : "false", json_string(d.note));
    }
    return j + "]}";
}

std::string file_summary_text(const FileSummary& s) {
    // Every text from the file printable(): a header holding terminal escapes does not reach the terminal.
    const auto& P = printable;
    std::string t = fmt::format("{}: {}, {} device(s)\n", P(s.path), format_name(s.format), s.devices.size());
    for (const auto& n : s.notes) t += fmt::format("  {}\n", P(n));
    for (const auto& d : s.devices) {
        t += fmt::format("  device {}{}: {:g} Hz{}\n", d.device_id.empty() ? "(no id)" : P(d.device_id),
                         d.label.empty() || d.label == d.device_id ? "" : " \"" + P(d.label) + "\"", d.rate_hz,
                         d.rate_origin.empty() ? "" : " (from " + P(d.rate_origin) + ")");
        for (const auto& c : d.channels) t += fmt::format("    channel: {}\n", P(c));
        t += fmt::format("    samples: {}, counters {}..{}, time span {:.3f} s\n", d.samples, d.first_counter,
                         d.last_counter, d.duration_s);
        t += fmt::format("    lost packets: {}, bad values (NaN/Inf): {}\n", d.lost_packets, d.bad_values);
        if (!d.readable) t += "    NOT readable for angles\n";
        if (!d.note.empty()) t += fmt::format("    note: {}\n", P(d.note));
    }
    return t;
}

namespace {
std::size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t k = 0; k <= b.size(); ++k) row[k] = k;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t k = 1; k <= b.size(); ++k) {
            const std::size_t up = row[k];
            row[k] = std::min({row[k] + 1, row[k - 1] + 1, diag + (a[i - 1] == b[k - 1] ? 0 : 1)});
            diag = up;
        }
    }
    return row[b.size()];
}

}  // namespace

/// The closest of `names` to `word`: the only one it is a prefix of, else the nearest by edit
/// distance if that is small (at most 2, or a third of the word); "" if none is close.
std::string closest_name(const std::string& word, const std::vector<std::string>& names) {
    std::vector<std::string> prefixed;
    for (const auto& n : names)
        if (n.size() > word.size() && n.compare(0, word.size(), word) == 0) prefixed.push_back(n);
    if (prefixed.size() == 1) return prefixed.front();
    std::string best;
    std::size_t best_d = std::max<std::size_t>(2, word.size() / 3) + 1;
    for (const auto& n : names) {
        const std::size_t d = edit_distance(word, n);
        if (d < best_d) best_d = d, best = n;
    }
    return best;
}

std::string batch_trial_line(const BatchTrialDone& d) {
    if (!d.ok) return fmt::format("{} (row {}) failed: {}", d.trial->name, d.trial->row, d.message);
    const auto get = [&](const char* k) { return d.row->count(k) ? d.row->at(k) : std::string(); };
    const std::string cad = get("cadence_steps_per_min");
    std::string line = fmt::format("{} ok: {} strides, cadence {} steps/min, calibration {}", d.trial->name,
                                   get("stride_count"), cad.empty() ? "-" : fmt::format("{:.1f}", std::stod(cad)),
                                   get("calibration_verdict"));
    if (d.resumed) line += " (kept from the earlier run: --resume)";
    return line;
}

}  // namespace kneeimu

namespace kneeimu {

std::string batch_progress_bar(std::size_t done, std::size_t total, std::size_t failed, double elapsed_s) {
    constexpr int width = 30;
    const int fill = total ? static_cast<int>(width * done / total) : width;
    std::string eta;
    if (done > 0 && done < total)
        eta = fmt::format(", ~{:.0f} s left",
                          elapsed_s / static_cast<double>(done) * static_cast<double>(total - done));
    return fmt::format("[{}{}] {}/{} trials, {} failed, {:.0f} s{}", std::string(fill, '#'),
                       std::string(width - fill, '.'), done, total, failed, elapsed_s, eta);
}

std::string batch_interrupted_text(const BatchResult& r) {
    const std::string where = r.summary_path.empty() ? "no summary.csv (--only-row)"
                                                     : "summary of the finished trials written to " + r.summary_path;
    return fmt::format("batch interrupted by {}: {} of {} trials finished ({} failed); {}; rerun with --resume to "
                       "process the rest",
                       r.stopped_by == SIGINT ? "SIGINT" : "SIGTERM", r.finished, r.total, r.failed, where);
}

std::string batch_end_text(const Manifest& m, const BatchParams& p, const BatchResult& r, double elapsed_s) {
    if (p.only_row) {  // one Slurm array task: the trial's folder only; --summarize writes summary.csv
        const auto& t = m.trials[p.only_row - 1];
        return fmt::format("batch: row {} ({}) {}; results in {}", p.only_row, t.name, r.failed ? "failed" : "ok",
                           (std::filesystem::path(p.outdir) / t.name).string());
    }
    return fmt::format("batch: {} of {} trials ok, {} failed ({:.1f} s, {} job(s)); summary written to {}",
                       r.total - r.failed, r.total, r.failed, elapsed_s, r.jobs, r.summary_path);
}

}  // namespace kneeimu
