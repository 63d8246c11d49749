// Stream stage: samples as they arrive (a pipe, a wireless station) in, knee angle lines out.
//
// Three layers, each usable alone and none allocating per sample after construction:
//   1. line parsers (parse_stream_csv, parse_interleaved_line): one text line -> numbers;
//   2. assemblers (StreamAssembler: CsvStreamAssembler, InterleavedStreamAssembler): parsed
//      lines -> samples on one uniform grid, repaired by the align stage's GapBridge (the offline
//      rule: lost samples and bad components interpolated, bad lines flagged);
//   3. sinks (StreamAngleWriter, StreamCalibrator): grid samples -> KneeAngleEstimator::update()
//      -> output lines `time_s,knee_flexion_deg,flags`.
// run_stream() (`kneeimu stream`, docs/stream.md) wires them to stdin/stdout. Sources:
// src/stream/parse.cpp (1), assembler.cpp (2), sinks.cpp (3), run.cpp (the runner).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/recording.hpp"
#include "kneeimu/trial_checks.hpp"

namespace kneeimu {

/// What a parser made of one line.
enum class LineStatus : std::uint8_t {
    Ok,
    Skip,         ///< blank line, `#` comment or a header line (first field not a number): ignored
    FieldCount,   ///< wrong number of fields
    NotANumber,   ///< a field that is not a number
    NonFinite,    ///< NaN or Inf
    BadTime,      ///< CSV: time_s not increasing (duplicate or out of order)
    UnknownSensor,///< interleaved: a sensor that is neither the thigh's nor the shank's
    BadCounter,   ///< interleaved: packet counter not an integer in 0..65535
    Late,         ///< interleaved: counter older than the reorder window (already output)
    Duplicate,    ///< interleaved: this sensor already delivered this counter
    TooLong,      ///< line longer than the reader's buffer
    OutOfRange,   ///< a value beyond any sensor's range (kMaxAbsAcc_m_s2, kMaxAbsGyr_rad_s) or |time_s| > kStreamMaxAbsTime_s
    ShortStep,    ///< CSV: time_s increased by less than half a sample period (--rate too low?)
    TimeJump,     ///< CSV: time_s jumped beyond --max-gap and the next line did not follow it
};
const char* to_string(LineStatus s);

/// Plausible ranges of the stream's settings (checked by the assemblers and `kneeimu stream`):
inline constexpr double kStreamMinRateHz = kMinSampleRateHz;  ///< sample rate [Hz], lowest (as the readers)
inline constexpr double kStreamMaxRateHz = kMaxSampleRateHz;  ///< sample rate [Hz], highest (as the readers)
inline constexpr double kStreamMaxGapS = 10.0;        ///< --max-gap [s], longest bridged gap
/// |time_s| beyond this is a bad line [s] (~31 700 years: epoch seconds pass, 1e200 does not,
/// and every output line keeps its fixed width).
inline constexpr double kStreamMaxAbsTime_s = 1e12;

/// One line of the default CSV format (13 fields, m/s^2 and rad/s):
/// time_s,thigh_acc_x,thigh_acc_y,thigh_acc_z,thigh_gyr_x,thigh_gyr_y,thigh_gyr_z,
///        shank_acc_x,shank_acc_y,shank_acc_z,shank_gyr_x,shank_gyr_y,shank_gyr_z
struct StreamCsvSample {
    double time_s = 0.0;
    Eigen::Vector3d thigh_acc_m_s2, thigh_gyr_rad_s, shank_acc_m_s2, shank_gyr_rad_s;
};
inline constexpr std::string_view kStreamCsvHeader =
    "time_s,thigh_acc_x,thigh_acc_y,thigh_acc_z,thigh_gyr_x,thigh_gyr_y,thigh_gyr_z,"
    "shank_acc_x,shank_acc_y,shank_acc_z,shank_gyr_x,shank_gyr_y,shank_gyr_z";

/// Parses one CSV line (fields split on ',', spaces around fields and a trailing '\r' allowed).
/// On NotANumber/NonFinite/FieldCount/OutOfRange, `out.time_s` is the first field's value when
/// that is a finite number within kStreamMaxAbsTime_s, else NaN. On NonFinite/OutOfRange of
/// sensor values with a valid time, `out` holds the line's values with each bad component NaN:
/// the others are measurements, kept (usable_values()), as align() keeps a bad row's finite ones. Numbers: fast_float
/// (locale-independent, '.' decimal point). Sensor values beyond kMaxAbsAcc_m_s2 /
/// kMaxAbsGyr_rad_s (recording.hpp) are OutOfRange, as the file readers make them bad values.
/// `fields`, when given, receives the number of fields the line has (for messages).
LineStatus parse_stream_csv(std::string_view line, StreamCsvSample& out, std::size_t* fields = nullptr);
inline constexpr std::size_t kStreamCsvFields = 13;
/// A line whose parsed values are used (Ok; NonFinite or OutOfRange: bad components are NaN).
bool usable_values(LineStatus s);
inline constexpr std::size_t kStreamInterleavedFields = 8;

/// One line of the interleaved station format:
/// sensor_id_or_index,packet_counter,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z
struct SensorPacket {
    std::string_view sensor;     ///< first field, trimmed (points into the line)
    std::uint16_t counter = 0;   ///< Xsens PacketCounter (wraps at 65536)
    Eigen::Vector3d acc_m_s2, gyr_rad_s;
};
/// As parse_stream_csv: on NonFinite/OutOfRange values `out` holds the packet, bad components NaN.
LineStatus parse_interleaved_line(std::string_view line, SensorPacket& out, std::size_t* fields = nullptr);

/// A sample of both sensors on the stream's uniform grid.
struct GridSample {
    double time_s = 0.0;
    Eigen::Vector3d thigh_acc_m_s2 = Eigen::Vector3d::Zero(), thigh_gyr_rad_s = Eigen::Vector3d::Zero();
    Eigen::Vector3d shank_acc_m_s2 = Eigen::Vector3d::Zero(), shank_gyr_rad_s = Eigen::Vector3d::Zero();
    std::uint8_t flags = 0;  ///< kFlagLostPacket (bridged), kFlagBadValue (bad line here)
    bool restart = false;    ///< a gap longer than the bridge limit came before: start afresh
    bool written = false;    ///< a line for this instant was already written (a carried bad line)
};

/// Receives the assemblers' output, in time order.
class StreamSink {
public:
    virtual ~StreamSink() = default;
    /// A grid sample to estimate (and to write, unless s.written).
    virtual void sample(const GridSample& s) = 0;
    /// A bad line: write a line now at time_s with the last angle carried (NaN before any).
    virtual void carried(double time_s, std::uint8_t flags) = 0;
    /// End of input.
    virtual void finish() {}
};

/// Counts of what an assembler saw.
struct StreamCounts {
    std::uint64_t lines = 0;       ///< lines given to push_line (skipped ones included)
    std::uint64_t samples = 0;     ///< grid samples passed on (bridged ones included)
    std::uint64_t bridged = 0;     ///< grid samples with an interpolated component (lost or bad)
    std::uint64_t bad_lines = 0;   ///< lines rejected (any status but Ok and Skip)
    std::uint64_t restarts = 0;    ///< gaps longer than the bridge limit (new segments after the first)
    std::size_t last_fields = 0;   ///< fields of the last line (for "expected N, got M")
};

struct StreamOptions {
    double rate_hz = 0.0;    ///< sample rate [Hz], in [kStreamMinRateHz, kStreamMaxRateHz]
    /// Longest gap bridged by interpolation [s] (as AlignOptions::max_gap_s), in [0,
    /// kStreamMaxGapS]: so one line never makes more than kStreamMaxGapS * rate samples. After a
    /// longer gap the estimator restarts from the accelerometer angle (GridSample::restart).
    double max_gap_s = AlignOptions{}.max_gap_s;
    /// Interleaved format: how many packet counters a line may arrive late and still be used
    /// [packets]; a sample missing a sensor is output (bridged) once this many newer counters
    /// arrived, so a lost packet delays the output by at most this many sample periods.
    std::size_t reorder_window = 8;
};

/// Both live assemblers: text lines in, grid samples out to a StreamSink. Each parses its format
/// and hands every sample to the align stage's GapBridge, which repairs lost samples and bad
/// values exactly as align() does offline (per component; a stretch longer than max_gap_s
/// restarts: GridSample::restart).
class StreamAssembler : private BridgeSink {
public:
    ~StreamAssembler() override = default;
    StreamAssembler(const StreamAssembler&) = delete;
    StreamAssembler& operator=(const StreamAssembler&) = delete;
    virtual LineStatus push_line(std::string_view line) = 0;
    /// End of input: what waits is handed out (or trimmed, as offline), then the sink's finish().
    void finish();
    const StreamCounts& counts() const { return counts_; }
    /// A line found bad only after a later one arrived (CSV: a glitched time): its 1-based index
    /// among the lines pushed and its status. False when there is none; each is given once.
    virtual bool take_deferred(std::uint64_t& line_index, LineStatus& status);
    /// Fields a line of this format has (for "expected N, got M").
    virtual std::size_t fields_expected() const = 0;

protected:
    StreamAssembler(const StreamOptions& options, StreamSink& sink);
    /// Before the bridge is finished (interleaved: the reorder window is emptied).
    virtual void drain() {}
    /// The format's part of a grid sample: its time and flags.
    virtual void complete(const BridgedSample& b, GridSample& g) = 0;
    StreamOptions opt_;
    StreamSink* sink_;
    std::int64_t max_bridge_;  ///< max_gap_s in samples
    GapBridge bridge_;
    StreamCounts counts_;
    bool started_output_ = false;  ///< a sample was handed out

private:
    void bridged(const BridgedSample& b) override;
};

/// Default format: one line per sample with its time. A time step of n sample periods puts the
/// line n slots after the last one: the slots between are lost samples. A line with NaN/Inf or
/// impossible sensor values (and a valid time) keeps its finite components; a line that cannot
/// be read at all stands for the next slot, all its values bad. Either is passed on at once as
/// carried() (a line written now, last angle) and its repaired sample later (written = true).
///
/// A time that jumps (beyond max_gap_s ahead, or not forward) is held for one line: if the next
/// line continues from the time before it, it was one glitched time, i.e. one bad line (reported
/// through take_deferred()); if the next line continues from it, the clock really jumped and the
/// estimator restarts there (flag kFlagLostPacket). A glitch therefore never freezes the stream.
///
/// The first 64 time steps are checked against the rate: a median step outside [0.75, 1.5]
/// sample periods means the times disagree with the rate (e.g. --rate 50 on a 100 Hz stream);
/// that is an Error naming the rate the times show, not a stream of bad lines.
class CsvStreamAssembler final : public StreamAssembler {
public:
    CsvStreamAssembler(const StreamOptions& options, StreamSink& sink);
    LineStatus push_line(std::string_view line) override;
    bool take_deferred(std::uint64_t& line_index, LineStatus& status) override;
    std::size_t fields_expected() const override { return kStreamCsvFields; }

private:
    void drain() override;
    void complete(const BridgedSample& b, GridSample& g) override;
    void bad(double time_s, bool slot);
    bool successor(const StreamCsvSample& from, const StreamCsvSample& to) const;
    void accept(const StreamCsvSample& s, bool restart, bool partial);
    void check_rate(double step_s);
    void glitch();
    double dt_s_;
    bool have_last_ = false;
    StreamCsvSample last_, cur_;
    std::int64_t last_slot_ = 0;
    std::int64_t pending_bad_ = 0;  // unreadable lines since last_: the slots after it
    bool have_candidate_ = false, candidate_partial_ = false;
    StreamCsvSample candidate_;
    std::uint64_t candidate_line_ = 0;
    std::uint64_t deferred_line_ = 0;
    LineStatus deferred_status_ = LineStatus::Ok;
    std::array<double, 64> steps_{};
    std::size_t n_steps_ = 0;
};

/// Which sensor is which in the interleaved format: a line's first field is compared with
/// these ids (exactly, then case-insensitively); "0"/"thigh" always mean the thigh and
/// "1"/"shank" the shank. Unset ids are taken in order of first appearance (thigh first).
struct SensorIds {
    std::string thigh, shank;
};

/// Xsens device ids of the calibration's sources (device_id_from_file_name, thigh first).
SensorIds sensor_ids_from_sources(const std::vector<std::string>& sources);

/// Interleaved format: packets of both sensors paired by packet counter (wrap-aware) in a
/// reorder window; a counter leaves the window (to the GapBridge) once both sensors delivered
/// it or `reorder_window` newer counters arrived. A counter only one sensor delivered is a lost
/// packet of the other, bridged when its next packet arrives. Lines older than the window
/// (Late), duplicates and unreadable lines are dropped and flag the next sample output with
/// kFlagBadValue; a packet with NaN/Inf or impossible values keeps its finite components.
/// Sample time = (counter - first counter output) / rate.
class InterleavedStreamAssembler final : public StreamAssembler {
public:
    InterleavedStreamAssembler(const StreamOptions& options, SensorIds ids, StreamSink& sink);
    LineStatus push_line(std::string_view line) override;
    std::size_t fields_expected() const override { return kStreamInterleavedFields; }
    const SensorIds& ids() const { return ids_; }

private:
    struct Slot {
        std::int64_t counter = -1;
        bool has[2] = {false, false};
        SensorReading reading[2];
    };
    int sensor_index(std::string_view id);
    Slot& slot(std::int64_t c) { return ring_[static_cast<std::size_t>(c) % ring_.size()]; }
    void emit(std::int64_t c);
    void drain() override;
    void complete(const BridgedSample& b, GridSample& g) override;

    SensorIds ids_;
    std::vector<Slot> ring_;
    bool started_ = false;
    std::int64_t base_ = 0, newest_ = 0, first_ = -1;
    bool bad_pending_ = false;
    std::int64_t late_run_ = 0;
};

/// One output line `time_s,knee_flexion_deg,flags` ("%.4f,%.4f,%u\n"; angle `nan` when there is
/// none) appended to `out` without allocating while out.capacity() suffices.
void append_stream_line(std::string& out, double time_s, double knee_flexion_rad, std::uint8_t flags);
inline constexpr std::string_view kStreamOutputHeader = "time_s,knee_flexion_deg,flags";

/// `--columns full`: angles.csv's header and rows (`kneeimu angle`'s columns and formats), so
/// that `kneeimu gait` reads a live session's output.
inline constexpr std::string_view kStreamFullOutputHeader =
    "time_s,knee_flexion_deg,gyr_only_deg,acc_only_deg,shank_rate_deg_s,flags";
void append_stream_full_line(std::string& out, double time_s, const KneeAngleSample& a);

/// What a StreamAngleWriter writes per sample.
enum class StreamColumns : std::uint8_t {
    Basic,  ///< time_s,knee_flexion_deg,flags; a bad line is written at once (last angle carried)
    Full,   ///< angles.csv's columns; bad lines are not written, their instants come as the
            ///< repaired samples (flag 2) with the next good line: the rows of `kneeimu angle`
};

/// Called after every update() of a StreamAngleWriter (e.g. to feed a GaitEventDetector).
using StreamSampleHook = std::function<void(const GridSample&, const KneeAngleSample&)>;

/// Runs KneeAngleEstimator::update() on every grid sample and appends the output lines to a
/// string the caller drains (clear()) whenever it likes; reserve() it once at start-up.
/// The trial's physics (TrialChecks) are judged every kLiveCheckInterval_s and at the end, and at
/// once, before its line, on a flexion no knee reaches; they throw kneeimu::Error naming <stdin>.
/// check_roles: thigh and shank against the calibration's joint centre (RoleCheck, and the
/// instants they are paired at: TimingCheck), where no device ids tell them apart (a CSV line
/// holds both sensors as its producer paired them).
class StreamAngleWriter : public StreamSink {
public:
    StreamAngleWriter(const Calibration& calibration, double rate_hz, const KneeAngleParams& params,
                      std::string& out, StreamColumns columns = StreamColumns::Basic, bool check_roles = true);
    void sample(const GridSample& s) override;
    void carried(double time_s, std::uint8_t flags) override;
    void finish() override {
        checks_.finish();
        checks_.check();
    }
    const KneeAngleSample& last() const { return last_; }
    KneeAngleEstimator& estimator() { return est_; }
    /// Optional; called after the sample's line was appended.
    StreamSampleHook on_sample;

private:
    KneeAngleEstimator est_;
    TrialChecks checks_;
    std::string* out_;
    StreamColumns columns_;
    KneeAngleSample last_;
    bool have_ = false;
};

/// --calibrate-seconds range [s] and the most samples buffered for it (72 MB of GridSamples).
inline constexpr double kStreamMinCalibrateS = 1.0;
inline constexpr double kStreamMaxCalibrateS = 600.0;
inline constexpr std::size_t kStreamMaxCalibrateSamples = 600000;

/// --calibrate-seconds: buffers the first `seconds` of grid samples, then calibrates on them
/// (kneeimu::calibrate: the same checks; it throws kneeimu::Error on refusal) and replays
/// everything buffered into a StreamAngleWriter, so the output has a line for the calibration
/// samples too; from then on samples go straight through. At end of input before `seconds`,
/// calibrates on what was buffered. Memory is bounded: at most seconds * rate samples (checked
/// against kStreamMaxCalibrateSamples), and bad lines before the calibration are counted, not
/// kept (their instants are written as the repaired samples, flag 2; a repeated time gets no
/// line). seconds in [kStreamMinCalibrateS, kStreamMaxCalibrateS], rate in
/// [kStreamMinRateHz, kStreamMaxRateHz]; else Error naming the option.
class StreamCalibrator : public StreamSink {
public:
    StreamCalibrator(double seconds, double rate_hz, const CalibrationOptions& copt,
                     const KneeAngleParams& params, std::string& out, StreamColumns columns = StreamColumns::Basic);
    void sample(const GridSample& s) override;
    void carried(double time_s, std::uint8_t flags) override;
    void finish() override;
    /// The calibration, once made.
    const std::optional<Calibration>& calibration() const { return cal_; }
    /// Samples buffered so far (before calibrating), and how many the calibration waits for.
    std::size_t buffered() const { return samples_; }
    std::size_t needed() const { return n_; }
    /// Called once right after calibrating (e.g. to save and print it).
    std::function<void(const Calibration&)> on_calibrated;
    /// Given to the StreamAngleWriter made after calibrating.
    StreamSampleHook on_sample;

private:
    void calibrate_now(bool at_end);
    double rate_hz_;
    std::size_t n_ = 0, samples_ = 0;
    std::uint64_t bad_lines_ = 0;
    CalibrationOptions copt_;
    KneeAngleParams params_;
    std::string* out_;
    StreamColumns columns_;
    std::vector<GridSample> buf_;
    std::optional<Calibration> cal_;
    std::optional<StreamAngleWriter> writer_;
};

/// Splits a byte stream into lines without allocating: feed() what read(2) returned, then take
/// lines with next() until it returns false. Lines longer than the capacity are cut (reported
/// once as TooLong by the caller via truncated()). A line ends at LF, CR LF or a lone CR (CR-only
/// line ends of old Mac files; a CR LF split across two reads is still one line end).
class LineSplitter {
public:
    explicit LineSplitter(std::size_t capacity = 1 << 16);
    /// Space to read into: call write_ptr() (it compacts) before write_space(); then commit().
    char* write_ptr();
    std::size_t write_space() const { return buf_.size() - end_; }
    void commit(std::size_t n) { end_ += n; }
    /// The next complete line (without '\n'); at_eof: also the last unterminated one.
    bool next(std::string_view& line, bool at_eof = false);
    bool truncated() { const bool t = truncated_; truncated_ = false; return t; }

private:
    std::vector<char> buf_;
    std::size_t begin_ = 0, end_ = 0;
    bool truncated_ = false, skip_ = false, skip_lf_ = false;
};

/// What `kneeimu stream` was asked (docs/stream.md: each option's meaning and range).
struct StreamRunOptions {
    std::string calibration_path;       ///< --calibration: calibration.json, or empty with calibrate_s
    double calibrate_s = 0.0;           ///< --calibrate-seconds [s]: calibrate on the stream's start instead
    std::string save_calibration_path;  ///< --save-calibration: with calibrate_s, where to write it
    std::string output_path;            ///< -o: the angle lines into this file; empty: stdout
    std::string format = "csv";         ///< --format: csv | xsens-interleaved
    std::string columns = "basic";      ///< --columns: basic | full
    std::string thigh_id, shank_id;     ///< --thigh-id/--shank-id (xsens-interleaved)
    bool force = false;                 ///< --force: ids other than the calibration's accepted
    double rate_hz = 0.0;               ///< --rate [Hz]; 0: the calibration's
    double max_gap_s = StreamOptions{}.max_gap_s;                 ///< --max-gap [s]
    std::size_t reorder_window = StreamOptions{}.reorder_window;  ///< --window [packets]
    KneeAngleParams params;             ///< --time-constant and the estimator's defaults
    bool events = false;                ///< --events: gait event lines too
};

/// Every option in its range and the combinations allowed, before anything is read: an Error
/// naming the option otherwise. (The output files' own checks are the caller's.)
void check_stream_options(const StreamRunOptions& o);

/// `kneeimu stream`: stdin to the output until end of input, SIGINT/SIGTERM or a closed output;
/// every line written before waiting for more input; messages and the summary on stderr.
void run_stream(const StreamRunOptions& o);

}  // namespace kneeimu
