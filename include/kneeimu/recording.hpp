// One sensor's recording as read from a file, before alignment and repair.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace kneeimu {

/// Physically impossible sensor values: a component beyond these is read as a bad value (NaN,
/// then repaired and flagged like a blank field), never passed on, so no inf reaches an angle.
/// Generous margins over the widest full-scale ranges of body-worn IMUs: Xsens MTw +-160 m/s^2
/// and +-2000 deg/s (34.9 rad/s), high-g sensors (APDM Opal) +-200 g = 1961 m/s^2, the widest
/// gyroscopes +-4000 deg/s (69.8 rad/s).
inline constexpr double kMaxAbsAcc_m_s2 = 2000.0;  ///< [m/s^2] (204 g)
inline constexpr double kMaxAbsGyr_rad_s = 100.0;  ///< [rad/s] (5730 deg/s)

/// The sample rates kneeimu reads [Hz]: a rate a reader takes from a file (its header, time
/// stamps or time column) or from --rate outside [kMinSampleRateHz, kMaxSampleRateHz] is an
/// error, never a recording (a time column in milliseconds read as seconds is 0.1 Hz, seconds
/// read as milliseconds 100 kHz). The floor is also `kneeimu simulate --rate`'s and `kneeimu
/// stream --rate`'s, the ceiling `stream`'s and a calibration's rate_hz's.
inline constexpr double kMinSampleRateHz = 1.0;
inline constexpr double kMaxSampleRateHz = 10000.0;
/// Within [kMinSampleRateHz, kMaxSampleRateHz] (false for NaN).
inline bool readable_rate(double rate_hz) { return rate_hz >= kMinSampleRateHz && rate_hz <= kMaxSampleRateHz; }

/// A component beyond the sensor ranges above (or NaN/Inf): the value a reader stores as NaN.
inline bool impossible_acc(double a_m_s2) { return !(std::abs(a_m_s2) <= kMaxAbsAcc_m_s2); }
inline bool impossible_gyr(double g_rad_s) { return !(std::abs(g_rad_s) <= kMaxAbsGyr_rad_s); }

/// An accelerometer reading of exactly (0, 0, 0) is no measurement: on Earth a sensor reads gravity,
/// and even in free fall its noise moves each axis off zero. Movella DOT exports (and loggers that pad
/// rows) write such rows as placeholders; read as data they gave 56 deg errors. Such a row's
/// acceleration, and its angular rate when that is exactly (0, 0, 0) too, become NaN (a bad value,
/// repaired and flagged like a blank field).
template <class V>
void drop_placeholder_row(V& acc, V& gyr) {
    if (!(acc[0] == 0.0 && acc[1] == 0.0 && acc[2] == 0.0)) return;
    const bool gyr_zero = gyr[0] == 0.0 && gyr[1] == 0.0 && gyr[2] == 0.0;
    for (int k = 0; k < 3; ++k) {
        acc[k] = std::numeric_limits<double>::quiet_NaN();
        if (gyr_zero) gyr[k] = std::numeric_limits<double>::quiet_NaN();
    }
}

/// What a recording's counters count, which says whether two recordings' counters can be compared
/// (the align stage pairs on them only when both are of one kind; else from their first rows).
enum class CounterOrigin : std::uint8_t {
    packet_counter,  ///< the device's own packet counter (PacketCounter), shared by one system's sensors
    time_column,     ///< made from a time column or time stamps; ImuRecording::clock_start_s is that clock
    row_number,      ///< the file's row order: no time of its own
};
/// What the counters are, for messages.
inline const char* counter_origin_name(CounterOrigin o) {
    switch (o) {
        case CounterOrigin::packet_counter: return "a packet counter";
        case CounterOrigin::time_column: return "a time column or time stamps";
        case CounterOrigin::row_number: return "only its row order (no counter or time column)";
    }
    return "?";
}

/// The raw samples of one IMU. Rows are in file order; values that were blank, NaN or Inf in the
/// file, or beyond kMaxAbsAcc_m_s2 / kMaxAbsGyr_rad_s, are stored as NaN (never as zero) so that
/// the align stage can repair and flag them.
struct ImuRecording {
    std::string source;     ///< file the samples came from (for messages)
    std::string device_id;  ///< Xsens DeviceId from the header or file name; may be empty
    double rate_hz = 0.0;   ///< sample rate [Hz]
    /// Packet counter of each row, unwrapped (uint16 wrap at 65536 removed) so it increases
    /// strictly; a jump of more than one means lost packets. Rows without a counter column get
    /// 0, 1, 2, ...
    std::vector<std::int64_t> counter;
    std::vector<Eigen::Vector3d> acc_m_s2;   ///< specific force incl. gravity, sensor frame [m/s^2]
    std::vector<Eigen::Vector3d> gyr_rad_s;  ///< angular rate, sensor frame [rad/s]
    std::vector<std::size_t> line;           ///< 1-based line number of each row in `source`
    /// Time of the first row on the file's clock (its time column), where the counters were made
    /// from that column [s]: two such files are aligned on their clocks, not from their first
    /// rows. NaN when the counters are the file's own (PacketCounter) or its row numbers.
    double clock_start_s = std::numeric_limits<double>::quiet_NaN();
    /// What `counter` counts (time_column exactly where clock_start_s is finite).
    CounterOrigin counter_origin = CounterOrigin::packet_counter;

    std::size_t size() const { return counter.size(); }
};

/// One row of an ImuRecording, for the streaming path.
struct ImuRow {
    std::int64_t counter = 0;  ///< unwrapped packet counter, as ImuRecording::counter
    Eigen::Vector3d acc_m_s2 = Eigen::Vector3d::Zero(), gyr_rad_s = Eigen::Vector3d::Zero();
    std::size_t line = 0;      ///< 1-based line number in source(); 0 when unknown
};

/// One sensor's rows in file order, one at a time: what the streaming path (align_stream, the
/// `angle` command) reads, so that a recording never has to be in memory as a whole.
class ImuRowSource {
public:
    virtual ~ImuRowSource() = default;
    /// The next row; false at the end of the file. Throws kneeimu::Error "FILE:LINE: reason".
    virtual bool next(ImuRow& row) = 0;
    /// The next rows as the source holds them at hand (at least one; empty at the end of the
    /// file), valid until the next call of next() or next_rows(): what next() would give one by
    /// one, the error included (thrown once the rows before it were handed out). A source that
    /// reads in blocks (read_ahead) hands out a block without a copy or a call per row; this
    /// default is one row, read with next() into `scratch`.
    virtual std::span<const ImuRow> next_rows(ImuRow& scratch) {
        if (!next(scratch)) return {};
        return {&scratch, 1};
    }
    virtual const std::string& source() const = 0;
    virtual const std::string& device_id() const = 0;
    /// Sample rate [Hz]; known before the first row.
    virtual double rate_hz() const = 0;
    /// ImuRecording::clock_start_s of the rows; known before the first row.
    virtual double clock_start_s() const { return std::numeric_limits<double>::quiet_NaN(); }
    /// ImuRecording::counter_origin of the rows; known before the first row.
    virtual CounterOrigin counter_origin() const { return CounterOrigin::packet_counter; }
};

/// The rows of a recording in memory, without copying it (the recording must outlive the view).
class RecordingView final : public ImuRowSource {
public:
    explicit RecordingView(const ImuRecording& rec) : rec_(rec) {}
    bool next(ImuRow& row) override {
        if (i_ >= rec_.size()) return false;
        row.counter = rec_.counter[i_];
        row.acc_m_s2 = rec_.acc_m_s2[i_];
        row.gyr_rad_s = rec_.gyr_rad_s[i_];
        row.line = i_ < rec_.line.size() ? rec_.line[i_] : 0;
        ++i_;
        return true;
    }
    const std::string& source() const override { return rec_.source; }
    const std::string& device_id() const override { return rec_.device_id; }
    double rate_hz() const override { return rec_.rate_hz; }
    double clock_start_s() const override { return rec_.clock_start_s; }
    CounterOrigin counter_origin() const override { return rec_.counter_origin; }

private:
    const ImuRecording& rec_;
    std::size_t i_ = 0;
};

/// The rows of a recording it owns (formats without a streaming reader; tests): a view of its own copy.
class RecordingRows final : public ImuRowSource {
public:
    explicit RecordingRows(ImuRecording rec) : rec_(std::move(rec)), view_(rec_) {}
    RecordingRows(const RecordingRows&) = delete;  // view_ refers to this object's rec_
    RecordingRows& operator=(const RecordingRows&) = delete;
    bool next(ImuRow& row) override { return view_.next(row); }
    const std::string& source() const override { return rec_.source; }
    const std::string& device_id() const override { return rec_.device_id; }
    double rate_hz() const override { return rec_.rate_hz; }
    double clock_start_s() const override { return rec_.clock_start_s; }
    CounterOrigin counter_origin() const override { return rec_.counter_origin; }

private:
    ImuRecording rec_;  // before view_: initialised first
    RecordingView view_;
};

}  // namespace kneeimu
