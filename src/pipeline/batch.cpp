// A study: every manifest row through the one trial run on a pool of threads, each trial's
// outputs committed together in its folder, a failure reported without stopping the others, and
// one summary of all (docs/batch.md).
#include <signal.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/gait_files.hpp"
#include "kneeimu/html_report.hpp"
#include "kneeimu/output_files.hpp"
#include "pipeline/batch_internal.hpp"

namespace fs = std::filesystem;

namespace kneeimu {
namespace {

constexpr const char* kTrialSummary = "trial_summary.csv";  // one trial's row, in its folder
constexpr const char* kSummary = "summary.csv";             // every trial's row, in OUTDIR

/// The files kneeimu writes in a trial's folder; anything else there is the user's and stays.
const std::vector<std::string>& trial_outputs() {
    static const std::vector<std::string> names{"calibration.json", "angles.csv",       "gait.json",
                                                "gait_strides.csv", kTrialSummary,      "report.html",
                                                "report_angle.svg", "report_cycle.svg"};
    return names;
}
/// batch --report's files (with trial_outputs: replaced, and removed when the trial fails).
bool is_report_output(const std::string& name) { return name.rfind("report", 0) == 0; }

/// Removes an earlier run's outputs from a trial's folder (all of them but trial_summary.csv, or
/// only the report's): regular files only, and a report file only where kneeimu wrote it, since
/// "report.html" is a name a user may have chosen too.
void remove_earlier_outputs(const fs::path& dir, bool report_only) {
    for (const auto& n : trial_outputs()) {
        if (n == kTrialSummary || (report_only && !is_report_output(n))) continue;
        const std::string f = (dir / n).string();
        struct stat st {};
        const bool ours = is_report_output(n) ? is_kneeimu_report_file(f)
                                              : ::lstat(f.c_str(), &st) == 0 && S_ISREG(st.st_mode);
        std::error_code ec;
        if (ours) fs::remove(f, ec);
    }
}

/// batch --report replaces only a report kneeimu wrote: a file of a report's name that kneeimu did not
/// write (or a link, or a folder) fails the trial rather than being replaced.
void refuse_foreign_report_files(const fs::path& dir) {
    for (const auto& n : trial_outputs()) {
        if (!is_report_output(n)) continue;
        const std::string f = (dir / n).string();
        struct stat st {};
        if (::lstat(f.c_str(), &st) != 0 || is_kneeimu_report_file(f)) continue;
        throw Error(f, "exists and was not written by kneeimu: not replaced by --report (move it away)");
    }
}

/// A calibration recording shared by several trials is calibrated once (per run_batch).
class CalibrationCache {
public:
    Calibration get(const std::string& key, const std::function<Calibration()>& make) {
        std::shared_future<Calibration> f;
        std::optional<std::promise<Calibration>> mine;
        {
            std::lock_guard lock(m_);
            auto it = map_.find(key);
            if (it == map_.end()) {
                mine.emplace();
                f = mine->get_future().share();
                map_.emplace(key, f);
            } else {
                f = it->second;
            }
        }
        if (mine) {
            try {
                mine->set_value(make());
            } catch (...) {
                mine->set_exception(std::current_exception());
            }
        }
        return f.get();
    }

private:
    std::mutex m_;
    std::map<std::string, std::shared_future<Calibration>> map_;
};

struct Interrupted {};  ///< thrown at a trial's next step after a stop request

struct TrialRun {
    const BatchSettings& s;
    fs::path outdir;
    CalibrationCache& cache;
    const std::atomic<int>* stop;
    void stop_point() const {
        if (stop && stop->load() != 0) throw Interrupted{};
    }
};

TrialInput trial_input(const std::string& thigh, const std::string& shank, const BatchSettings& s) {
    TrialInput in;
    in.thigh_path = thigh;
    in.shank_path = shank;
    in.read = s.read;
    in.align = s.align;
    return in;
}

/// What a trial's result depends on: its manifest row, the settings, and each input file's
/// path, size and modification time. Kept in trial_summary.csv; --resume skips a trial whose
/// outputs are complete and whose fingerprint is unchanged.
std::string fingerprint(const BatchTrial& t, const BatchSettings& s) {
    std::string f = fmt::format("v2;patient={};visit={};rate={};max_gap={};split={};method={};force={};tau={}",
                                t.patient, t.visit, s.read.rate_hz, s.align.max_gap_s, s.align.split ? 1 : 0,
                                static_cast<int>(s.calibration.axis_method), s.calibration.force ? 1 : 0,
                                s.angle.fusion_time_constant_s);
    const std::pair<const char*, const std::string*> files[] = {{"thigh", &t.thigh_path},
                                                                 {"shank", &t.shank_path},
                                                                 {"calibration", &t.calibration_path},
                                                                 {"calibration_thigh", &t.cal_thigh_path},
                                                                 {"calibration_shank", &t.cal_shank_path}};
    if (t.side) f += fmt::format(";side={}", to_string(*t.side));  // absent when unknown: older results stay valid
    for (const auto& [name, path] : files) {
        struct stat st {};
        if (path->empty()) continue;
        if (::stat(path->c_str(), &st) != 0) {
            f += fmt::format(";{}={}:missing", name, *path);
            continue;
        }
        f += fmt::format(";{}={}:{}:{}.{:09d}", name, *path, static_cast<long long>(st.st_size),
                         static_cast<long long>(st.st_mtim.tv_sec), static_cast<long>(st.st_mtim.tv_nsec));
    }
    return f;
}

/// A trial's trial_summary.csv as column -> value (the fingerprint too); throws Error.
SummaryRow read_trial_summary(const fs::path& f) {
    std::error_code ec;
    if (!fs::exists(f, ec)) throw Error(f.string(), "not processed (no trial_summary.csv)");
    const auto recs =
        detail::parse_csv(read_input_file(f.string(), "trial summary", std::size_t{64} << 20), f.string());
    if (recs.size() != 2 || recs[0].fields.size() != recs[1].fields.size())
        throw Error(f.string(), "not a header and one row");
    SummaryRow got;
    for (std::size_t i = 0; i < recs[0].fields.size(); ++i) got[recs[0].fields[i]] = recs[1].fields[i];
    return got;
}

void take_summary_columns(SummaryRow& to, SummaryRow& from) {
    for (const auto& c : summary_columns())
        if (from.count(c)) to[c] = from[c];
}

/// The trial's row from an earlier run, if every output is there and the fingerprint matches.
std::optional<SummaryRow> earlier_result(const BatchTrial& t, const BatchSettings& s, const fs::path& outdir) {
    const fs::path dir = outdir / t.name;
    try {
        SummaryRow got = read_trial_summary(dir / kTrialSummary);
        if (got["status"] != "ok" || got["fingerprint"] != fingerprint(t, s)) return std::nullopt;
        for (const auto& n : trial_outputs())
            if ((s.report || !is_report_output(n)) && !fs::is_regular_file(dir / n)) return std::nullopt;
        SummaryRow r = detail::base_row(t);
        take_summary_columns(r, got);
        return r;
    } catch (const Error&) {
        return std::nullopt;
    }
}

struct TrialOutcome {
    SummaryRow row;
    bool ok = false;
    bool finished = false;  ///< false: interrupted (or not started) before its result was written
    bool resumed = false;   ///< taken from an earlier run (--resume)
    std::string message;    ///< the one line reported for a failure
};

/// A failed row shows what its recording held, as when batch read the whole trial first
/// (acc_undefined_samples is known only with the angles).
void fill_recording_before_angles(SummaryRow& row, const TrialStats& st) {
    detail::fill_recording(row, st);
    row.erase("acc_undefined_samples");
}

/// A trial's calibration from a calibration.json (checked against the trial's sensors) or a
/// calibration recording (calibrated once however many trials share it), staged as its output.
Calibration trial_calibration(const BatchTrial& t, const TrialRun& ctx, const PairSources& src,
                              detail::StagedOutputs& staged) {
    const std::string cal_out = (ctx.outdir / t.name / "calibration.json").string();
    std::error_code ec;
    if (!t.calibration.empty()) {
        Calibration cal = load_calibration(t.calibration_path);
        check_calibration_matches(cal, src.thigh_source(), src.shank_source(), t.calibration_path,
                                  ctx.s.calibration.force);
        // No one reads a notice among a study's lines: the other leg's calibration fails the trial.
        if (t.side && cal.side && *t.side != *cal.side)
            throw Error(t.where, fmt::format("side {}, but {} is the {} leg's calibration", to_string(*t.side),
                                             t.calibration, to_string(*cal.side)));
        if (!cal.side) cal.side = t.side;
        staged.stage_file(cal_out, [&](const std::string& tmp) {
            fs::copy_file(t.calibration_path, tmp, fs::copy_options::overwrite_existing, ec);
            if (ec) throw Error(cal_out, "cannot copy the calibration: " + ec.message());
        });
        return cal;
    }
    const std::string key = fs::weakly_canonical(t.cal_thigh_path, ec).string() + "\n" +
                            fs::weakly_canonical(t.cal_shank_path, ec).string();
    Calibration cal = ctx.cache.get(key, [&] {
        return calibrate(longest(read_aligned(trial_input(t.cal_thigh_path, t.cal_shank_path, ctx.s))),
                         ctx.s.calibration, {t.cal_thigh_path, t.cal_shank_path});
    });
    cal.side = t.side;
    staged.stage_file(cal_out, [&](const std::string& tmp) { save_calibration(tmp, cal); });
    return cal;
}

/// batch --report: the trial's report from its staged outputs, shown under their own names and
/// titled by the manifest row; committed with them.
void stage_report(const BatchTrial& t, detail::StagedOutputs& staged, const std::string& angles_tmp,
                  const std::string& gait_json, const std::string& cal_json, const std::string& html) {
    ReportInputs in;
    in.angles_csv = angles_tmp;
    in.gait_json = staged.staged_path(gait_json);
    in.calibration_json = staged.staged_path(cal_json);
    in.shown = {"angles.csv", "gait.json", "calibration.json"};
    in.title = fmt::format("patient {}, visit {}", t.patient, t.visit);
    if (t.side) in.side = to_string(*t.side);
    for (const auto& f : report_outputs(in, html)) staged.stage(f.path, f.write);
}

/// One trial: calibration (a calibration.json, a calibration recording calibrated once however
/// many trials share it, or the trial itself: its still standing start is the zero), then the
/// streamed angle run into angles.csv, then gait from the angles.csv just written (the numbers of
/// `kneeimu angle` followed by `kneeimu gait`). Outputs go to temporaries in OUTDIR/<trial>/ and
/// are renamed over kneeimu's own files there together at the end, so the folder always holds
/// one complete result and whatever else the user keeps in it; a failed trial's folder holds its
/// trial_summary.csv (status failed, the error) and no other kneeimu output.
TrialOutcome run_batch_trial(const BatchTrial& t, const TrialRun& ctx) {
    const BatchSettings& s = ctx.s;
    TrialOutcome res;
    res.row = detail::base_row(t);
    SummaryRow& row = res.row;
    const fs::path final_dir = ctx.outdir / t.name;
    auto out = [&](const std::string& name) { return (final_dir / name).string(); };
    std::error_code ec;
    try {
        if (!t.error.empty()) throw Error(t.where, t.error);
        ctx.stop_point();
        for (const auto* in : {&t.thigh_path, &t.shank_path, &t.calibration_path, &t.cal_thigh_path, &t.cal_shank_path})
            for (const auto& n : trial_outputs())
                if (!in->empty() && detail::same_file(*in, out(n)))
                    throw Error(*in, fmt::format("the input is the trial's output {}, which batch replaces", out(n)));
        struct stat st {};
        if (::lstat(final_dir.c_str(), &st) == 0 && !fs::is_directory(final_dir, ec))
            throw Error(final_dir.string(),
                        "exists and is not a folder: batch writes the trial's results into a folder of this name");
        fs::create_directories(final_dir, ec);
        if (ec) throw Error(final_dir.string(), "cannot create the trial's folder: " + ec.message());
        for (const auto& n : trial_outputs()) detail::check_replaceable(out(n));

        detail::StagedOutputs staged;
        const std::string cal_out = out("calibration.json");
        const TrialInput input = trial_input(t.thigh_path, t.shank_path, s);
        Calibration cal;
        ChunkSource chunks;
        PairSources src;
        std::optional<AlignStream> stream;
        double rate_hz = 0.0;
        // What `angle` would say beside the numbers: no one reads a study's terminal lines, so the
        // row's notes column holds it.
        std::vector<std::string> notes;
        auto note_trim = [&](const AlignTrim& trim) {
            if (auto n = pairing_notice(trim, t.thigh, t.shank)) notes.push_back(detail::one_line(n->text));
        };
        if (t.calibration.empty() && t.cal_thigh.empty()) {
            // From the trial itself: calibrate() needs its whole motion in memory anyway.
            AlignTrim trim;
            auto segs = read_aligned(input, resolve_inputs(input), &trim);
            note_trim(trim);
            TrialCounter counted;
            for (const auto& seg : segs) counted.add(seg, false);
            fill_recording_before_angles(row, counted.stats);
            ctx.stop_point();
            cal = calibrate(longest(segs), s.calibration, {t.thigh_path, t.shank_path});
            cal.side = t.side;
            staged.stage_file(cal_out, [&](const std::string& tmp) { save_calibration(tmp, cal); });
            rate_hz = segs.front().rate_hz;
            chunks = chunks_of(std::move(segs));
        } else {
            src = open_pair(input);
            try {
                cal = trial_calibration(t, ctx, src, staged);
            } catch (const Error&) {
                // The trial's own errors come first and a failed row still shows what its
                // recording held, as when batch read the whole trial before its calibration.
                AlignStream all(*src.thigh, *src.shank, src.align);
                fill_recording_before_angles(row, count_aligned([&](std::vector<AlignedChunk>& c) { return all.next(c); }));
                throw;
            }
            stream.emplace(*src.thigh, *src.shank, src.align);
            rate_hz = stream->rate_hz();
            chunks = [&stream](std::vector<AlignedChunk>& c) { return stream->next(c); };
        }
        detail::fill_calibration(row, cal);
        ctx.stop_point();

        // A trial calibrated from itself has the roles it was calibrated with.
        const bool self_calibrated = t.calibration.empty() && t.cal_thigh.empty();
        const bool check_roles = !self_calibrated && !s.calibration.force &&
                                 !roles_confirmed_by_device_ids(cal, src.thigh_source(), src.shank_source());
        // Its calibration's fit was made on its own pairing too.
        TrialAngles angles(std::move(chunks), cal, rate_hz, s.angle, check_roles,
                           !self_calibrated && !s.calibration.force);
        const std::string angles_tmp = staged.stage(out("angles.csv"), [&](std::ostream& o) {
            o << kAnglesCsvHeader;
            std::string rows;
            while (angles.next([&](const AlignedChunk& ch, const std::vector<KneeAngleSample>& a) {
                append_angles_csv_rows(rows, ch.segment, a);
            })) {
                o << rows;
                rows.clear();
                ctx.stop_point();
            }
        });
        detail::fill_recording(row, angles.stats());
        for (const auto& w : angles.warnings()) notes.push_back(detail::one_line(w));
        if (stream) note_trim(stream->trimmed());
        if (auto n = rate_mismatch_notice(rate_hz, cal)) notes.push_back(n->text);
        for (const auto& n : notes) row["notes"] += (row["notes"].empty() ? "" : "; ") + n;
        ctx.stop_point();
        GaitSide side = analyse_gait(load_gait_inputs(angles_tmp), s.gait, s.sts);
        side.source = "angles.csv";  // beside gait.json: the folder can be moved or copied
        side.side = cal.side;        // the manifest's, else the calibration file's
        for (const auto& n : gait_notices(side, s.gait, ""))
            row["notes"] += (row["notes"].empty() ? "" : "; ") + detail::one_line(n.text);
        const auto gait_json = gait_json_output(out("gait.json"), side, nullptr, s.gait);
        staged.stage(gait_json.path, gait_json.write);
        const auto strides = gait_strides_output(out("gait_strides.csv"), side, nullptr);
        staged.stage(strides.path, strides.write);
        detail::fill_gait(row, side);
        if (s.report) {
            refuse_foreign_report_files(final_dir);
            stage_report(t, staged, angles_tmp, gait_json.path, cal_out, out("report.html"));
        }

        row["status"] = "ok";
        const std::string summary = detail::trial_summary_text(row, fingerprint(t, s));
        staged.stage(out(kTrialSummary), [&](std::ostream& o) { o << summary; });
        ctx.stop_point();
        // No report asked for: an earlier run's would show other outputs than these (before the
        // commit, so that the folder never holds the new outputs beside the old report).
        if (!s.report) remove_earlier_outputs(final_dir, true);
        staged.commit();
        res.ok = true;
        res.finished = true;
        return res;
    } catch (const Interrupted&) {
        return res;  // its temporaries are gone with `staged`; the folder is as it was
    } catch (const Error& e) {
        res.message = detail::one_line(e.what());
    } catch (const std::exception& e) {
        res.message = detail::one_line(std::string("internal error: ") + e.what());
    } catch (...) {
        res.message = "internal error";
    }
    res.finished = true;
    // Failed: the folder holds the trial's row (so that a rerun's failure replaces an earlier
    // success and --summarize sees it) and none of kneeimu's other outputs; the user's files stay.
    row["status"] = "failed";
    row["error"] = res.message;
    if (!t.owns_folder) return res;  // the folder is the earlier row's
    try {
        struct stat st {};
        if (::lstat(final_dir.c_str(), &st) == 0 && !fs::is_directory(final_dir, ec)) return res;
        fs::create_directories(final_dir, ec);
        if (ec) throw Error(final_dir.string(), "cannot create the trial's folder: " + ec.message());
        const std::string text = detail::trial_summary_text(row, "");
        detail::write_atomically((final_dir / kTrialSummary).string(), [&](std::ostream& o) { o << text; });
        remove_earlier_outputs(final_dir, false);
    } catch (const std::exception& e) {
        res.message += fmt::format(" (and its trial_summary.csv could not be written: {})", detail::one_line(e.what()));
    }
    return res;
}

std::string write_summary(const fs::path& outdir, const std::vector<SummaryRow>& rows) {
    const fs::path p = outdir / kSummary;
    const std::string text = summary_csv(rows);
    detail::write_atomically(p.string(), [&](std::ostream& o) { o << text; });
    return p.string();
}

}  // namespace

std::string default_batch_outdir(const std::string& manifest) {
    const fs::path p(manifest);
    return (p.parent_path() / (p.stem().string() + "_results")).string();
}

void prepare_batch_outdir(const Manifest& m, const std::string& outdir) {
    std::error_code ec;
    fs::create_directories(outdir, ec);
    if (ec) throw Error(outdir, "cannot create the output folder: " + ec.message());
    check_not_input((fs::path(outdir) / kSummary).string(), {m.path});
}

BatchResult summarize_batch(const Manifest& m, const std::string& outdir) {
    BatchResult res;
    for (const auto& t : m.trials) {
        SummaryRow r = detail::base_row(t);
        const fs::path f = fs::path(outdir) / t.name / kTrialSummary;
        try {
            if (!t.error.empty()) throw Error(t.where, t.error);
            SummaryRow got = read_trial_summary(f);
            if (got["patient"] != t.patient || got["visit"] != t.visit)
                throw Error(f.string(), fmt::format("holds patient {} visit {}, the manifest row {} patient {} visit {}",
                                                    got["patient"], got["visit"], t.row, t.patient, t.visit));
            take_summary_columns(r, got);
            r["row"] = std::to_string(t.row);
            if (r["status"] != "ok" && r["status"] != "failed") throw Error(f.string(), "no status ok/failed");
        } catch (const Error& e) {
            r["status"] = "failed";
            r["error"] = detail::one_line(e.what());
        }
        res.failed += r["status"] != "ok";
        res.rows.push_back(std::move(r));
    }
    res.total = res.finished = res.rows.size();
    res.summary_path = write_summary(outdir, res.rows);
    return res;
}

BatchResult run_batch(const Manifest& m, const BatchParams& p, const std::function<void(const BatchTrialDone&)>& done) {
    std::vector<const BatchTrial*> todo;
    if (p.only_row) {
        if (p.only_row > m.trials.size())
            throw Error(m.path, fmt::format("--only-row {}: the manifest has {} trial row(s) (1..{})", p.only_row,
                                            m.trials.size(), m.trials.size()));
        todo.push_back(&m.trials[p.only_row - 1]);
    } else {
        for (const auto& t : m.trials) todo.push_back(&t);
    }
    unsigned jobs = p.jobs ? p.jobs : std::max(1u, std::thread::hardware_concurrency());
    jobs = static_cast<unsigned>(std::min<std::size_t>(jobs, todo.size()));

    std::vector<TrialOutcome> results(todo.size());
    CalibrationCache cache;
    const TrialRun ctx{p.settings, fs::path(p.outdir), cache, p.stop};
    std::mutex report_mutex;
    std::size_t n_done = 0, n_failed = 0;
    auto report = [&](std::size_t i) {
        std::lock_guard lock(report_mutex);
        ++n_done;
        n_failed += results[i].ok ? 0 : 1;
        if (done)
            done({todo[i], &results[i].row, results[i].ok, results[i].resumed, results[i].message, n_done,
                  todo.size(), n_failed});
    };
    auto stopped = [&] { return p.stop && p.stop->load() != 0; };
    std::atomic<std::size_t> next{0};
    auto worker = [&] {
        for (std::size_t i; !stopped() && (i = next.fetch_add(1)) < todo.size();) {
            if (p.resume) {
                if (auto earlier = earlier_result(*todo[i], p.settings, p.outdir)) {
                    results[i].row = std::move(*earlier);
                    results[i].ok = results[i].finished = results[i].resumed = true;
                    report(i);
                    continue;
                }
            }
            results[i] = run_batch_trial(*todo[i], ctx);
            if (results[i].finished) report(i);
        }
    };
    std::vector<std::thread> pool;
    for (unsigned k = 1; k < jobs; ++k) pool.emplace_back(worker);
    worker();
    for (auto& th : pool) th.join();

    BatchResult res;
    res.total = todo.size();
    res.jobs = jobs;
    res.failed = n_failed;
    res.stopped_by = p.stop ? p.stop->load() : 0;
    for (const auto& r : results)
        if (r.finished || res.stopped_by == 0) res.rows.push_back(r.row), res.finished += r.finished ? 1 : 0;
    // One Slurm array task (--only-row) writes its trial's folder only; --summarize the summary.
    if (!p.only_row) res.summary_path = write_summary(p.outdir, res.rows);
    return res;
}

// ---- Stop on SIGINT/SIGTERM -------------------------------------------------------------------------

namespace {
// A signal handler can reach nothing but static storage: the one flag of the live StopOnSignals.
std::atomic<int> g_stop_signal{0};

extern "C" void on_batch_signal(int sig) {
    // The first signal asks to stop; a second removes the temporaries and ends the process at once.
    if (g_stop_signal.exchange(sig) != 0) {
        detail::remove_live_temporaries();
        ::signal(sig, SIG_DFL);
        ::raise(sig);
    }
}
struct sigaction g_previous[2];
}  // namespace

StopOnSignals::StopOnSignals() {
    g_stop_signal.store(0);
    struct sigaction sa {};
    sa.sa_handler = on_batch_signal;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGINT, &sa, &g_previous[0]);
    ::sigaction(SIGTERM, &sa, &g_previous[1]);
}

StopOnSignals::~StopOnSignals() {
    ::sigaction(SIGINT, &g_previous[0], nullptr);
    ::sigaction(SIGTERM, &g_previous[1], nullptr);
}

const std::atomic<int>& StopOnSignals::flag() const { return g_stop_signal; }

}  // namespace kneeimu
