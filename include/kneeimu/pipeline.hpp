// Pipeline stage: the top of the toolkit. One trial run read -> align -> calibrate or load ->
// angle -> gait -> outputs, streamed in bounded memory; input resolution (files, a multi-sensor
// recording, a mapping file); the study manifest and its summary (batch); the demo's sequence.
// The command line (apps/) only parses options and prints what these functions return: nothing
// here prints, and nothing here keeps state between calls.
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/html_report.hpp"
#include "kneeimu/mot.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/trial_checks.hpp"
#include "kneeimu/angles_csv.hpp"

namespace kneeimu {

// ---- Messages ----------------------------------------------------------------------------------

/// Something the user should read that is not an error (the command prints "kneeimu: LEVEL: TEXT").
struct Notice {
    enum class Level { note, warning } level = Level::note;
    std::string text;
};
const char* to_string(Notice::Level level);  ///< "note", "warning"
/// Ends left out shorter than this get no note: sensors of one recording start and stop a few
/// packets apart (real Awinda pairs in ../shared: 0-1 packets), and a note on every trial would
/// teach users to skip notes [s].
inline constexpr double kPartialOverlapNoteMin_s = 0.5;
/// The note on how the two recordings were paired (AlignTrim): that their first rows were taken
/// as simultaneous because their counters share no time (a packet counter, a time column, row
/// order), and what of which file was left out at which end where they only partly overlap (each
/// part of at least kPartialOverlapNoteMin_s); nullopt when neither.
std::optional<Notice> pairing_notice(const AlignTrim& trimmed, const std::string& thigh_file,
                                     const std::string& shank_file);
/// The note when a trial's rate differs from its calibration's by more than 1 %; nullopt otherwise
/// (or when the calibration states none).
std::optional<Notice> rate_mismatch_notice(double trial_rate_hz, const Calibration& calibration);

/// What a long step is doing now, in words ("reading and aligning the recording", "01:00:00 of the
/// recording"), for a progress line (the command shows it on a terminal only). May be empty.
using ProgressFn = std::function<void(const std::string& doing)>;

// ---- Inputs ------------------------------------------------------------------------------------

/// Where a trial's thigh and shank samples come from: two files, or one recording of several
/// sensors with device ids (given, or from a mapping file).
struct TrialInput {
    std::string thigh_path, shank_path;  ///< one sensor file each (any format, detected from content)
    std::string recording;               ///< Xsens PREFIX (PREFIX-000_<ID>.txt) or one multi-device file
    std::string thigh_id, shank_id;      ///< device id (or APDM label) of each in `recording`
    std::string mapping_path;            ///< file with thigh=ID, shank=ID [, recording=PREFIX], or JSON
    ReadOptions read;                    ///< rate, generic-CSV columns and units (device set per sensor)
    AlignOptions align;                  ///< longest bridged gap [s], split at longer ones
};

/// One sensor's samples: a file, and the device in it (empty: the file's only device).
struct SensorFile {
    std::string path, device;
};
struct SensorPair {
    SensorFile thigh, shank;
};

/// The thigh and shank files of `in`. Errors (kneeimu::Error) for missing or contradicting
/// inputs, the same device twice, a device not in the recording, and a resolved input that is one
/// of `outputs` (the command's output paths: an output never overwrites an input).
SensorPair resolve_inputs(const TrialInput& in, const std::vector<std::string>& outputs = {});

/// Reads both sensors whole and aligns them (for calibrate(), which needs the whole motion).
std::vector<AlignedSegment> read_aligned(const TrialInput& in, const std::vector<std::string>& outputs = {});
/// The same for a pair resolve_inputs(in, ...) gave (the caller needs the files' names too);
/// `trimmed` (if given) receives what align() left out at the ends.
std::vector<AlignedSegment> read_aligned(const TrialInput& in, const SensorPair& files, AlignTrim* trimmed = nullptr);

/// Both sensors as row sources (Xsens text exports stream in bounded memory), for AlignStream.
struct PairSources {
    std::unique_ptr<ImuRowSource> thigh, shank;
    AlignOptions align;
    SensorSource thigh_source() const;  ///< file, device id, rate: for check_calibration_matches
    SensorSource shank_source() const;
};
PairSources open_pair(const TrialInput& in, const std::vector<std::string>& outputs = {});

/// Throws kneeimu::Error(out, ...) when `out` names one of `inputs` (by path or inode).
void check_not_input(const std::string& out, const std::vector<std::string>& inputs);
/// Before anything is computed: the outputs (empty ones skipped) are distinct files, none is an
/// input, each is replaceable (nothing, or a regular file the user may write).
void check_outputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs);

const AlignedSegment& longest(const std::vector<AlignedSegment>& segments);
std::size_t count_flag(const AlignedSegment& segment, std::uint8_t flag);

// ---- One trial, streamed -------------------------------------------------------------------------

/// What a trial's aligned recording held, counted as it streamed past.
struct TrialStats {
    double rate_hz = 0.0;               ///< aligned sample rate [Hz]
    double duration_s = 0.0;            ///< first to last aligned sample, gaps between segments included [s]
    std::size_t samples = 0;            ///< aligned samples (all segments)
    std::size_t segments = 0;           ///< segments (more than 1 only with AlignOptions::split)
    std::size_t lost_packets = 0;       ///< samples with kFlagLostPacket
    std::size_t bad_values = 0;         ///< samples with kFlagBadValue
    std::size_t acc_undefined_samples = 0;  ///< samples with kFlagAccUndefined (gyroscope only)
};

/// Aligned chunks in time order (AlignStream::next, or segments already in memory); false at the end.
using ChunkSource = std::function<bool(std::vector<AlignedChunk>& chunks)>;
/// Called with each chunk's segment and its angles, in time order.
using AngleSink = std::function<void(const AlignedChunk& chunk, const std::vector<KneeAngleSample>& angles)>;

/// Counts TrialStats over the chunks of a recording as they pass (acc_undefined_samples aside).
class TrialCounter {
public:
    void add(const AlignedSegment& segment, bool continues);  ///< continues: AlignedChunk::continues
    TrialStats stats;

private:
    double first_t0_s_ = 0.0, segment_t0_s_ = 0.0;
    std::size_t segment_samples_ = 0;
};
/// A recording's stats without its angles (acc_undefined_samples 0): every chunk of `source`.
TrialStats count_aligned(const ChunkSource& source);

/// The angle step of the one trial run: chunk by chunk, the estimator restarting at each new
/// segment (as estimate_angles does), memory bounded by the chunk size.
class TrialAngles {
public:
    /// check_roles: judge thigh and shank against the calibration's joint centre (RoleCheck); off
    /// where device ids already confirm them, or with --force. check_timing: judge the instants
    /// they are paired at (TimingCheck) and the gyroscopes' scale (GyrScaleCheck); off with --force.
    TrialAngles(ChunkSource source, const Calibration& calibration, double rate_hz, const KneeAngleParams& params,
                bool check_roles = true, bool check_timing = true);
    /// One step of the source; false at the end. Throws what the source throws, and at the end
    /// TrialChecks' Error (accelerometer scale, a flexion no knee reaches, thigh and shank
    /// paired at different instants or exchanged), before the caller commits anything.
    bool next(const AngleSink& sink);
    const TrialStats& stats() const { return counter_.stats; }
    /// TrialChecks' warnings once the trial is done (next() returned false): said, not refused.
    std::vector<std::string> warnings() const { return checks_.warnings(); }

private:
    ChunkSource source_;
    KneeAngleEstimator estimator_;
    TrialCounter counter_;
    TrialChecks checks_;  // judged at the end
    std::vector<AlignedChunk> chunks_;
    std::vector<KneeAngleSample> angles_;
};

/// Segments already in memory as a ChunkSource (each a new segment); they are moved out.
ChunkSource chunks_of(std::vector<AlignedSegment> segments);

struct CalibrateParams {
    TrialInput input;
    CalibrationOptions options;
    std::string calibration_path;  ///< calibration.json to write
    std::optional<KneeSide> side;  ///< the leg, recorded in calibration.json (unknown if unset)
    ProgressFn progress;           ///< told each step (reading, fitting)
};
/// read -> align -> calibrate (the longest segment) -> calibration.json. `notices` (if given)
/// receives what the user should read (recordings that only partly overlap).
Calibration run_calibrate(const CalibrateParams& params, std::vector<Notice>* notices = nullptr);

struct AngleParams {
    TrialInput input;
    std::string calibration_path;  ///< calibration.json to use (loaded unless one is given to run_angle)
    KneeAngleParams angle;         ///< fusion settings
    std::string angles_path;       ///< angles.csv, or NAME.mot for OpenSim (flexion negative)
    /// The leg (--side): overrides the calibration's (with a note when they differ). It names the
    /// .mot column (knee_angle_l / knee_angle_r); angles.csv has no side (a note says so when
    /// given). A .mot of unknown side is knee_angle_r, with a warning naming the column.
    std::optional<KneeSide> side;
    bool keep = false;             ///< also return every segment and angle (the demo compares with truth)
    bool force = false;            ///< use a calibration made with other sensors (device ids)
    std::vector<std::string> other_outputs;  ///< the command's other outputs (a report): never an input
    ProgressFn progress;           ///< told the recording time done, after each chunk
};
struct AngleResult {
    TrialStats stats;
    Calibration calibration;
    /// With `keep` (or a .mot output): the segments and their angles (tracks point into segments:
    /// move the result, never copy it).
    std::vector<AlignedSegment> segments;
    std::vector<AngleTrack> tracks;
    /// a calibration marked poor, a rate other than the calibration's, recordings that only partly overlap
    std::vector<Notice> notices;
    std::optional<KneeSide> side;  ///< params.side, else the calibration's
};
bool is_mot_path(const std::string& path);
/// read -> align -> angle -> angles.csv (or .mot), streamed: memory bounded whatever the length
/// (except for .mot and `keep`, which hold the trial).
AngleResult run_angle(const AngleParams& params);
/// The same with a calibration in hand (params.calibration_path names it in messages).
AngleResult run_angle(const AngleParams& params, const Calibration& calibration);

struct GaitRunParams {
    std::string angles_path;        ///< angles.csv (one leg; the left one when angles_right_path is set)
    std::string angles_right_path;  ///< angles.csv of the other leg (optional): both sides and symmetry
    std::string gait_json_path;     ///< gait.json to write
    std::string strides_path;       ///< strides CSV; empty: NAME_strides.csv beside gait.json
    /// The leg of a one-leg analysis (gait.json "side", the strides CSV's side column; empty there
    /// when unset). With angles_right_path the sides are left and right, and this must be unset.
    std::optional<KneeSide> side;
    GaitParams gait;
    SitToStandParams sts;
    std::vector<std::string> other_outputs;  ///< the command's other outputs (a report)
    ProgressFn progress;                     ///< told each step (reading a leg, its analysis, writing)
};
struct GaitRunResult {
    GaitSide left;
    std::optional<GaitSide> right;
    std::vector<Notice> notices;  ///< gait_notices of each leg
    std::string strides_path;  ///< the strides CSV written
};
std::string strides_path_for(const std::string& gait_json_path);  ///< gait.json -> gait_strides.csv
/// angles.csv -> gait.json + strides CSV, written together (neither without the other).
GaitRunResult run_gait(const GaitRunParams& params);

// ---- Text of results (the command prints it) -----------------------------------------------------

std::string calibration_text(const Calibration& c);                ///< `kneeimu calibrate`'s table
std::string gait_side_text(const GaitSide& s, const std::string& prefix);  ///< `kneeimu gait`'s lines
/// What a leg's gait analysis needs said beside its numbers: a warning where many swing peaks came
/// within min_stride_s of the swing before (kGaitCloseSwingPeaksShare; strides shorter than that,
/// each reported stride spanning two), a note where `params.polarity` was auto and the data's was
/// negative. `prefix` names the leg ("right: ").
std::vector<Notice> gait_notices(const GaitSide& s, const GaitParams& params, const std::string& prefix);
std::string angle_result_text(const std::string& angles_path, const TrialStats& s);  ///< "angles written to ..."
std::string report_text(const ReportFiles& f);                     ///< "report written to ..."
std::string file_summary_text(const FileSummary& s);               ///< `kneeimu info`
std::string file_summary_json(const FileSummary& s);               ///< `kneeimu info --json`, one file
std::string json_string(const std::string& s);                     ///< a JSON string literal
/// The closest of `names` to a mistyped `word`: the only one it is a prefix of, else the nearest
/// by edit distance if that is small (at most 2, or a third of the word); "" if none is close.
std::string closest_name(const std::string& word, const std::vector<std::string>& names);

// ---- The demo ----------------------------------------------------------------------------------

/// Where the demo's lines go as they happen: `text` (whole lines), `notice` true for a warning
/// or note (the command prints those on stderr).
struct DemoPrint {
    std::function<void(const std::string& text, bool notice)> to;
    void operator()(const std::string& text, bool notice = false) const { to(text, notice); }
};
/// Simulate a calibration and a walk, calibrate, angles against the truth, gait, report into `dir`.
void run_demo(const std::string& dir, const DemoPrint& print);

// ---- A study: the manifest, one trial per row, the summary -----------------------------------------

/// One row of the study manifest.
struct BatchTrial {
    std::size_t row = 0;   ///< 1-based data row (what --only-row and the Slurm array index count)
    std::string where;     ///< MANIFEST:LINE
    std::string patient, visit;
    std::string thigh, shank, calibration, cal_thigh, cal_shank;  ///< as written in the manifest
    std::string thigh_path, shank_path, calibration_path, cal_thigh_path, cal_shank_path;  ///< resolved
    std::optional<KneeSide> side;  ///< the manifest's optional side column (left / right)
    std::string name;      ///< output folder name, <patient>_<visit>
    std::string error;     ///< a problem of the row itself (the trial fails with it)
    bool owns_folder = true;  ///< false for a row repeating an earlier row's patient and visit
};
struct Manifest {
    std::string path;
    std::vector<BatchTrial> trials;
    std::vector<std::string> ignored_columns;  ///< header columns batch does not use
};
/// The manifest CSV (RFC 4180; ',' ';' or tab; '#' comments; paths relative to its folder).
/// Errors of the whole file throw kneeimu::Error("FILE[:LINE]", ...); a bad row gets `error`.
Manifest read_manifest(const std::string& path);
Manifest parse_manifest(const std::string& text, const std::string& path);

/// One summary row: column name -> text (missing = empty).
using SummaryRow = std::map<std::string, std::string>;
/// The columns of summary.csv and trial_summary.csv, in order.
const std::vector<std::string>& summary_columns();
std::string summary_csv(const std::vector<SummaryRow>& rows);  ///< header + one line per row

/// Settings every trial of a batch shares.
struct BatchSettings {
    ReadOptions read;
    AlignOptions align;
    CalibrationOptions calibration;
    KneeAngleParams angle;
    GaitParams gait;
    SitToStandParams sts;
    bool report = false;  ///< also each trial's report.html (and its SVG figures), titled from the manifest
};

struct BatchParams {
    std::string outdir;         ///< output folder (created); see default_batch_outdir
    unsigned jobs = 0;          ///< trials at once; 0 = one per core
    std::size_t only_row = 0;   ///< process only this 1-based row (0 = all); no summary.csv then
    bool resume = false;        ///< keep trials whose outputs are complete and fingerprint unchanged
    BatchSettings settings;
    /// Set (to the signal number) by whoever wants the batch to stop: the running trials stop at
    /// their next step, nothing more starts. May be null.
    const std::atomic<int>* stop = nullptr;
};
/// One trial's outcome as it finishes (for progress lines).
struct BatchTrialDone {
    const BatchTrial* trial = nullptr;
    const SummaryRow* row = nullptr;
    bool ok = false;
    bool resumed = false;     ///< kept from an earlier run (--resume)
    std::string message;      ///< the failure, one line
    std::size_t done = 0, total = 0, failed = 0;  ///< counts so far
};
struct BatchResult {
    std::vector<SummaryRow> rows;  ///< finished trials, in manifest order
    std::size_t total = 0;         ///< trials to process
    std::size_t finished = 0, failed = 0;
    unsigned jobs = 0;
    int stopped_by = 0;            ///< the stop value seen (0: ran to the end)
    std::string summary_path;      ///< summary.csv written (empty with only_row)
};
std::string default_batch_outdir(const std::string& manifest_path);  ///< MANIFEST_results beside it
/// Creates the output folder and checks summary.csv may be written there.
void prepare_batch_outdir(const Manifest& m, const std::string& outdir);
/// Every trial (or only_row) on a pool of threads; a failing trial is reported and the others
/// go on. `done` is called once per finished trial, one call at a time.
BatchResult run_batch(const Manifest& m, const BatchParams& params,
                      const std::function<void(const BatchTrialDone&)>& done = {});
/// The rows of trials processed earlier (each folder's trial_summary.csv) into summary.csv.
BatchResult summarize_batch(const Manifest& m, const std::string& outdir);
/// "NAME ok: N strides, cadence C steps/min, calibration V" or "NAME (row R) failed: WHY".
std::string batch_trial_line(const BatchTrialDone& d);
/// "[####....] D/T trials, F failed, S s, ~E s left" (a terminal's progress bar).
std::string batch_progress_bar(std::size_t done, std::size_t total, std::size_t failed, double elapsed_s);
/// "batch interrupted by SIGINT: ..." (after a stop).
std::string batch_interrupted_text(const BatchResult& r);
/// "batch: N of T trials ok, ..." or, with only_row, "batch: row R (NAME) ok; results in DIR".
std::string batch_end_text(const Manifest& m, const BatchParams& p, const BatchResult& r, double elapsed_s);

/// SIGINT and SIGTERM set `flag` while this lives (a second signal removes the live temporary
/// files and ends the process); the previous handlers come back after.
class StopOnSignals {
public:
    StopOnSignals();
    ~StopOnSignals();
    StopOnSignals(const StopOnSignals&) = delete;
    StopOnSignals& operator=(const StopOnSignals&) = delete;
    const std::atomic<int>& flag() const;
};

}  // namespace kneeimu
