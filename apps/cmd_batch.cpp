// kneeimu batch: a study, not a trial (issue 7): every manifest row through the library's trial
// run (kneeimu/pipeline.hpp, docs/batch.md); here the options, the progress and the exit status.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"

namespace kneeimu::cli {
namespace {

/// A bar on a terminal (stderr a TTY), else one plain line per finished trial.
class Progress {
public:
    explicit Progress(std::size_t total) : total_(total), tty_(::isatty(::fileno(stderr)) != 0) {
        if (tty_) draw(0, 0);
    }
    void done(const BatchTrialDone& d) {
        const std::string line = batch_trial_line(d);
        if (tty_) {
            // Failures stay on the screen above the bar; successes only move the bar.
            if (!d.ok) fmt::print(stderr, "\r\033[K{}\n", line);
            draw(d.done, d.failed);
            if (d.done == total_) fmt::print(stderr, "\n");
        } else {
            fmt::print(stderr, "[{}/{}] {}\n", d.done, total_, line);
        }
        std::fflush(stderr);
    }
    double elapsed_s() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }

private:
    void draw(std::size_t done, std::size_t failed) const {
        fmt::print(stderr, "\r\033[K{}", batch_progress_bar(done, total_, failed, elapsed_s()));
    }
    std::size_t total_;
    bool tty_;
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

struct Options {
    std::string manifest, method = "auto";
    bool summarize = false, count = false;
    BatchParams p;
};

void run(Options& o) {
    const Manifest m = read_manifest(o.manifest);
    if (o.count) {  // for a scheduler: the number of rows (--only-row 1..N)
        fmt::print("{}\n", m.trials.size());
        return;
    }
    BatchParams& p = o.p;
    if (p.outdir.empty()) p.outdir = default_batch_outdir(o.manifest);
    prepare_batch_outdir(m, p.outdir);
    if (!m.ignored_columns.empty()) {
        std::string cols;
        for (const auto& c : m.ignored_columns) cols += (cols.empty() ? "" : ", ") + c;
        fmt::print(stderr, "kneeimu: note: manifest columns not used by batch: {}\n", cols);
    }
    if (o.summarize) {
        const BatchResult r = summarize_batch(m, p.outdir);
        for (const auto& row : r.rows)
            if (row.at("status") != "ok")
                fmt::print(stderr, "{} (row {}) failed: {}\n", row.at("trial"), row.at("row"), row.at("error"));
        fmt::print("batch: {} of {} trials ok, {} failed; summary written to {}\n", r.total - r.failed, r.total,
                   r.failed, r.summary_path);
        if (r.failed) throw CLI::RuntimeError(1);
        return;
    }
    // Ctrl-C (or SIGTERM from a scheduler): the running trials stop at their next step and leave
    // no temporary behind, nothing more starts, and what finished is summarised.
    const StopOnSignals stop;
    p.stop = &stop.flag();
    Progress progress(p.only_row ? 1 : m.trials.size());
    const BatchResult r = run_batch(m, p, [&](const BatchTrialDone& d) { progress.done(d); });
    if (r.stopped_by != 0) {
        fmt::print(stderr, "\nkneeimu: {}\n", batch_interrupted_text(r));
        throw CLI::RuntimeError(128 + r.stopped_by);
    }
    fmt::print("{}\n", batch_end_text(m, p, r, progress.elapsed_s()));
    if (r.failed) throw CLI::RuntimeError(1);
}

}  // namespace

void register_batch(CLI::App& app) {
    auto* cmd = app.add_subcommand(
        "batch", "Every trial of a study from a manifest CSV (patient,visit,thigh,shank,calibration), on all cores");
    auto o = std::make_shared<Options>();  // owned by the callback: lives as long as the command
    BatchSettings& s = o->p.settings;
    cmd->add_option("manifest", o->manifest,
                    "Manifest CSV: header patient,visit,thigh,shank[,calibration | ,calibration_thigh,calibration_shank]"
                    "; paths relative to its folder (docs/batch.md)")
        ->required();
    cmd->add_option("-o,--output", o->p.outdir, "Output folder [default: MANIFEST_results beside the manifest]");
    cmd->add_option("--jobs", o->p.jobs, "Trials processed at once [default 0: one per core]")->check(in_range(0, 1024));
    cmd->add_option("--only-row", o->p.only_row,
                    "Process only this data row (1 = first row after the header), e.g. $SLURM_ARRAY_TASK_ID; writes "
                    "its folder, not summary.csv")
        ->check(in_range(1, 1e9));
    cmd->add_flag("--summarize", o->summarize,
                  "Process nothing: collect every row's OUTDIR/<patient>_<visit>/trial_summary.csv into "
                  "OUTDIR/summary.csv (after --only-row runs)");
    cmd->add_flag("--count", o->count, "Process nothing: print the number of trial rows N (--only-row takes 1..N)");
    cmd->add_flag("--resume", o->p.resume,
                  "Skip trials whose outputs are complete and were made from the same manifest row, settings and "
                  "input files (after an interrupted run)");
    cmd->add_option("--rate", s.read.rate_hz, "Sample rate [Hz] for files that do not state it")
        ->check(rate_option());
    cmd->add_option("--max-gap", s.align.max_gap_s, "Longest run of lost/bad samples to interpolate [s]")
        ->capture_default_str()->check(in_range(0.0, 60.0, "s"));
    cmd->add_flag("--split", s.align.split, "Split at longer gaps instead of failing the trial");
    cmd->add_flag("--report", s.report,
                  "Also write each trial's report.html (and report_angle.svg, report_cycle.svg) in its folder, titled "
                  "with the manifest's patient and visit");
    cmd->add_option("--method", o->method, "Axis identification of trials calibrated here: auto | hinge | level")
        ->capture_default_str()->check(one_of({"auto", "hinge", "level"}));
    cmd->add_flag("--force", s.calibration.force,
                  "Keep calibrations that fail the quality checks (verdict poor), or that other sensors or the other "
                  "roles seem to fit, instead of failing the trial");
    cmd->add_option("--time-constant", s.angle.fusion_time_constant_s, "Fusion time constant [s]")
        ->capture_default_str()->check(in_range(0.0, 60.0, "s"));
    cmd->callback([o] {
        if (int(o->summarize) + int(o->p.only_row > 0) + int(o->count) > 1)
            throw UsageError("", "give at most one of --summarize, --only-row and --count");
        if (o->p.resume && (o->summarize || o->count))
            throw UsageError("", "--resume processes trials: not with --summarize or --count");
        o->p.settings.calibration.axis_method = axis_method_of(o->method);
        run(*o);
    });
}

}  // namespace kneeimu::cli
