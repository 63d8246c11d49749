// Align stage: two recordings in, one common, repaired, flagged sample grid out.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kneeimu/recording.hpp"

namespace kneeimu {

/// Per-sample flags, shared by the align and angle stages (bit mask).
enum SampleFlag : std::uint8_t {
    kFlagLostPacket = 1,    ///< a lost packet of either sensor was bridged by interpolation
    kFlagBadValue = 2,      ///< a NaN/Inf/blank value of either sensor was bridged by interpolation
    kFlagAccUndefined = 4,  ///< accelerometer angle undefined here: the gyroscope alone carried it
};
/// Either repair: the sample's values are interpolated, not measured.
inline constexpr std::uint8_t kFlagsRepaired = kFlagLostPacket | kFlagBadValue;

/// A sensor's row that repeats its previous row exactly, all six values, while its gyroscope reads
/// more than this and the other sensor's row does not repeat, is a held value (a logger or app
/// repeating its last sample for a lost one), not a measurement: a bad value, repaired as such. No
/// sensor in motion repeats six noisy values; both repeating is a still or rigidly turning leg (a
/// noise-free simulation), which is kept [rad/s].
inline constexpr double kHeldValueMinRate_rad_s = 0.1;

/// Xsens PacketCounter: a uint16, wrapping 65535 -> 0.
inline constexpr std::int64_t kCounterWrap = 65536;

struct AlignOptions {
    /// Longest run of lost or bad samples bridged by linear interpolation [s]. Longer runs are an
    /// error naming where they are, unless `split` is set.
    double max_gap_s = 0.25;
    /// Split at gaps longer than max_gap_s into separate segments instead of failing.
    bool split = false;
};

/// Where one sensor's samples came from: recorded in a calibration, checked against every trial.
struct SensorSource {
    std::string file;       ///< file the samples were read from (as given)
    std::string device_id;  ///< device id (Xsens DeviceId, APDM label); empty when the file has none
    double rate_hz = 0.0;   ///< sample rate of that file [Hz]
};

/// Thigh and shank samples on one grid: sample k of every vector belongs to the same instant.
struct AlignedSegment {
    double rate_hz = 0.0;
    double t0_s = 0.0;               ///< time of sample 0 since the first common sample [s]
    std::int64_t first_counter = 0;  ///< unwrapped packet counter of sample 0
    std::vector<Eigen::Vector3d> thigh_acc_m_s2, thigh_gyr_rad_s;
    std::vector<Eigen::Vector3d> shank_acc_m_s2, shank_gyr_rad_s;
    std::vector<std::uint8_t> flags;  ///< SampleFlag bits per sample
    SensorSource thigh_sensor, shank_sensor;  ///< provenance of each sensor's samples

    std::size_t size() const { return flags.size(); }
    double time_s(std::size_t k) const { return t0_s + static_cast<double>(k) / rate_hz; }
};

/// What the align stage leaves out when the two recordings only partly overlap: each sensor's
/// packets before the first common PacketCounter and after the last one (their counter span, lost
/// packets included). Time 0 of the aligned grid is the first common packet.
struct AlignTrim {
    double rate_hz = 0.0;  ///< the aligned rate: packets / rate_hz is the time left out [s]
    std::int64_t thigh_start_packets = 0, thigh_end_packets = 0;
    std::int64_t shank_start_packets = 0, shank_end_packets = 0;
    /// The two recordings' counters were of different kinds (ImuRecording::counter_origin: a
    /// packet counter, a time column, row order), which share no time, so their first rows were
    /// paired; what each one's counters were.
    bool paired_from_first_rows = false;
    CounterOrigin thigh_origin = CounterOrigin::packet_counter, shank_origin = CounterOrigin::packet_counter;
    bool any() const { return thigh_start_packets + thigh_end_packets + shank_start_packets + shank_end_packets > 0; }
};

/// Aligns by packet counter (wrap-aware), keeps the samples both sensors cover, and repairs lost
/// packets and non-finite values by linear interpolation with a flag. Throws kneeimu::Error for
/// mismatched rates, no overlap, or a gap longer than options.max_gap_s (unless options.split).
///
/// - Thigh and shank must be two sensors: the same device id, or the same file without device
///   ids, or identical samples, is an error.
/// - Rates must agree within 0.5%; the segments get their mean.
/// - Two packet counters: the shank's counters are shifted by the multiple of 65536 that brings its
///   first counter closest to the thigh's (two files unwrapped from first values on either side of
///   a 65535 -> 0 wrap); first_counter is on the thigh's counter scale. Two time columns: paired on
///   their clocks (clock_start_s). Counters of different kinds (CounterOrigin), or two files of
///   row order alone: paired from their first rows (AlignTrim::paired_from_first_rows says so for
///   different kinds).
/// - Repair (GapBridge, the same for the live stream): a missing counter of one sensor is a lost
///   packet (kFlagLostPacket), a non-finite acc/gyr component a bad value (kFlagBadValue), and so
///   is every component of a held row (kHeldValueMinRate_rad_s). Each
///   component is interpolated linearly between the nearest finite values of that component of
///   that sensor; the finite components of a bad row are kept (they are measurements). Every
///   segment starts and ends on a sample where both sensors are fully finite.
/// - Between two such samples at most max_gap_s * rate samples are bridged. A longer stretch is
///   an error naming the file, line and counters; with options.split the grid is cut there
///   instead and every part of at least 2 samples is returned. An empty result is an error.
/// - `trimmed` (if given) receives what was left out at the ends (AlignTrim).
/// Built on AlignStream (one chunk): the streamed and the in-memory path are one code.
std::vector<AlignedSegment> align(const ImuRecording& thigh, const ImuRecording& shank,
                                  const AlignOptions& options = {}, AlignTrim* trimmed = nullptr);

/// Appends `more` (which starts one sample period after `to` ends, e.g. an AlignedChunk that
/// continues) to `to`.
void append_segment(AlignedSegment& to, const AlignedSegment& more);

// ---- The one gap-bridging mechanism: offline align(), AlignStream and the live stream -------

/// One sensor's reading at one grid slot, as it arrives. NaN/Inf components are bad values.
struct SensorReading {
    Eigen::Vector3d acc_m_s2 = Eigen::Vector3d::Zero(), gyr_rad_s = Eigen::Vector3d::Zero();
    std::size_t line = 0;  ///< its line in the input (0: unknown), for messages
    bool valid() const { return acc_m_s2.allFinite() && gyr_rad_s.allFinite(); }
};

/// A sample of both sensors on the grid as GapBridge hands it out: repaired, in slot order.
struct BridgedSample {
    std::int64_t slot = 0;  ///< grid index (e.g. packet counter - first common counter)
    double time_s = 0.0;    ///< the time pushed with this slot, else interpolated (NaN if none given)
    Eigen::Vector3d thigh_acc_m_s2, thigh_gyr_rad_s, shank_acc_m_s2, shank_gyr_rad_s;
    std::uint8_t flags = 0;       ///< kFlagLostPacket, kFlagBadValue (of either sensor)
    bool repaired = false;        ///< some component was interpolated
    bool starts_segment = false;  ///< the first sample, or the first after a gap too long to bridge
};

/// One sensor's run of consecutive slots without a fully finite reading.
struct HoleRun {
    std::int64_t first = 0, last = -1;  ///< slots
    bool lost = false, bad = false;     ///< it holds missing readings / readings with NaN/Inf (or held)
    bool held = false;                  ///< some of its bad readings are held values (kHeldValueMinRate_rad_s)
    std::size_t line_before = 0;        ///< line of this sensor's valid reading just before it
    std::size_t first_bad_line = 0, last_bad_line = 0;
    std::int64_t length() const { return last - first + 1; }
};

/// A stretch between two fully valid samples longer than the limit, for a message.
struct LongGap {
    std::int64_t first = 0, last = 0;  ///< its slots (no sample of both sensors valid in them)
    /// The sensor (0 thigh, 1 shank) whose own run in it is longer than the limit (the earliest
    /// such); -1: each sensor's runs are short, they only follow each other.
    int sensor = -1;
    HoleRun run;                      ///< that sensor's run
    std::size_t line_before[2] = {0, 0};  ///< each sensor's line of the valid sample before
    std::int64_t length() const { return last - first + 1; }
};

/// Receives GapBridge's output.
class BridgeSink {
public:
    virtual ~BridgeSink() = default;
    virtual void bridged(const BridgedSample& s) = 0;
    /// A gap too long to bridge ended a segment; called before the next segment's first sample.
    virtual void long_gap(const LongGap& gap) { (void)gap; }
};

/// Fed one grid slot at a time in increasing slot order, with each sensor's reading or none
/// (a lost packet; slots never pushed are lost packets of both). A sample is handed out as soon
/// as its repair is known: at once when both sensors are fully finite and nothing waits, else
/// when the next slot with both sensors fully finite arrives, every component of the slots in
/// between interpolated from its own nearest finite values. That is causal: each value is
/// final once the next valid value of its own component exists. A stretch of more than
/// max_gap_samples slots without both sensors valid is not bridged: its slots are dropped and
/// the next valid slot starts a new segment (after long_gap()). Memory: at most
/// max_gap_samples + 1 waiting slots; no allocation per slot once those were reserved.
class GapBridge {
public:
    GapBridge(std::int64_t max_gap_samples, BridgeSink& sink);
    /// thigh/shank: nullptr for a lost packet. time_s: the slot's time if known (else NaN).
    void push(std::int64_t slot, const SensorReading* thigh, const SensorReading* shank,
              double time_s = std::numeric_limits<double>::quiet_NaN());
    /// What waits is dropped and the next valid slot starts a new segment (a clock jump).
    void break_segment();
    /// End of input: slots after the last valid one are dropped (trimmed, as at the start).
    void finish() { break_segment(); }
    bool started() const { return started_; }
    std::int64_t max_gap_samples() const { return max_gap_; }

private:
    struct Waiting {
        std::int64_t slot = 0;
        double time_s = 0.0;
        double v[2][6];  // per sensor acc xyz, gyr xyz; NaN where missing or bad
        std::uint8_t flags = 0;
    };
    void extend_run(int sensor, std::int64_t from, std::int64_t to, const SensorReading* r, bool held = false);
    void close_run(int sensor);
    void interpolate_waiting(const Waiting& next);
    void emit(const Waiting& e, bool repaired, bool starts);
    /// r repeats sensor k's previous reading while turning (kHeldValueMinRate_rad_s); remembers r.
    bool repeats(int k, const SensorReading& r);
    std::int64_t max_gap_;
    BridgeSink* sink_;
    bool started_ = false, cutting_ = false, forced_ = false;
    Waiting last_{};                 // the last slot pushed with both sensors valid
    std::size_t last_line_[2] = {0, 0};     // line of each sensor's last valid reading
    std::size_t line_at_last_[2] = {0, 0};  // ... as it was at last_
    BridgedSample out_;
    std::int64_t next_slot_ = 0;     // the slot after the last one pushed
    std::vector<Waiting> waiting_;   // slots after last_, not handed out yet
    HoleRun run_[2];                 // each sensor's current run (empty: last < first)
    bool have_long_[2] = {false, false};
    HoleRun long_[2];                // each sensor's first long run since last_
    double previous_[2][6] = {};     // each sensor's last reading as pushed (acc, gyr)
    bool have_previous_[2] = {false, false};
};

/// A part of the aligned recording handed out by AlignStream.
struct AlignedChunk {
    AlignedSegment segment;
    /// The segment continues the previous chunk's last segment without a gap: estimate on with
    /// the same state (t0_s is one sample period after its last sample).
    bool continues = false;
};

/// align() over two row sources in chunks of bounded size, so that a recording of any length is
/// aligned in bounded memory, with the same grid, repairs, flags, errors and times as align() on
/// the whole recordings (align() is this with one chunk). Rows are paired by packet counter and
/// fed to a GapBridge as they are read; a chunk is handed out once it holds chunk_samples
/// samples. Memory: about chunk_samples samples plus max_gap_s of waiting rows.
class AlignStream {
public:
    AlignStream(ImuRowSource& thigh, ImuRowSource& shank, const AlignOptions& options = {},
                std::size_t chunk_samples = 16384);
    ~AlignStream();
    AlignStream(const AlignStream&) = delete;
    AlignStream& operator=(const AlignStream&) = delete;
    /// The next chunk's segments (one; more with options.split), in time order; false at the end.
    /// Throws kneeimu::Error as align() does (a too long gap, no common packets, ...).
    bool next(std::vector<AlignedChunk>& out);
    double rate_hz() const { return rate_hz_; }
    /// What was left out at the ends (AlignTrim); known once next() returned false (the rows of
    /// the longer recording are read to its end for it).
    const AlignTrim& trimmed() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    double rate_hz_ = 0.0;
};

}  // namespace kneeimu
