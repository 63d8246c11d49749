// Internal to the read stage: the per-format readers behind read_imu / probe_imu.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kneeimu/read.hpp"

namespace kneeimu::detail {

/// One device as a reader found it, with what `kneeimu info` reports about it.
struct DeviceRead {
    ImuRecording rec;
    std::string label;
    std::string acc_unit = "m/s^2", gyr_unit = "rad/s";  ///< units in the FILE (rec is always SI)
    std::vector<std::string> channels;
    std::string rate_origin;
};
struct MultiRead {
    std::vector<DeviceRead> devices;
    std::vector<std::string> notes;
};

MultiRead read_mtb_devices(const std::string& path, const ReadOptions& o);
FileSummary probe_mtb(const std::string& path, const ReadOptions& o);  // handles Awinda snapshots
MultiRead read_dot_csv_devices(const std::string& path, const ReadOptions& o);
MultiRead read_apdm_csv_devices(const std::string& path, const ReadOptions& o);
MultiRead read_apdm_h5_devices(const std::string& path, const ReadOptions& o);
MultiRead read_generic_csv_devices(const std::string& path, const ReadOptions& o);

/// Components beyond kMaxAbsAcc_m_s2 / kMaxAbsGyr_rad_s (recording.hpp) set to NaN (bad values
/// for the align stage), after the readers' unit conversion; every reader's result goes through it.
void drop_impossible_values(MultiRead& m);

/// Room for `rows` rows in rec (its counters too where `with_counter`): growing by doubling copied
/// every row about twice and page-faulted on each copy (a third of a read, perf).
inline void reserve_rows(ImuRecording& rec, std::size_t rows, bool with_counter) {
    if (with_counter) rec.counter.reserve(rows);
    rec.acc_m_s2.reserve(rows);
    rec.gyr_rad_s.reserve(rows);
    rec.line.reserve(rows);
}

/// The channels of an Xsens text header: consecutive columns of one stem joined ("Acc_X,Acc_Y,Acc_Z [m/s^2]").
std::vector<std::string> xsens_column_groups(const std::vector<std::string>& columns);

/// For `kneeimu info` on an Xsens text export the reader refuses because something kneeimu needs is
/// missing (gyroscope, accelerometer, sample rate): everything the file holds (columns, rows,
/// counters), readable = false and a note naming what is missing and how to supply it. nullopt when
/// nothing is missing (the reader's error is the answer) or the file is not an export at all.
std::optional<FileSummary> probe_xsens_text_partial(const std::string& path, double option_rate_hz);

/// A device summary's sample counts from its recording: samples, counters, lost packets, bad values, duration.
void count_samples(const ImuRecording& r, DeviceSummary& ds);

/// The one bound on a reader's rate: `rate_hz` found in a file outside [kMinSampleRateHz,
/// kMaxSampleRateHz] (recording.hpp), or not finite, is an Error at `where`: "sample rate R Hz from
/// ORIGIN is outside [1, 10000] Hz: HINT" (default hint: check the file). Every reader's rate goes
/// through it: resolve_rate, and the Xsens text reader's own rate.
void check_file_rate(const std::string& where, double rate_hz, std::string_view origin, std::string_view hint = {});
/// --rate: 0 (not given), else within the same bounds; otherwise an Error at `where` naming --rate.
void check_option_rate(const std::string& where, double rate_hz);

/// A file that states its rate (an Xsens '// Update Rate' line, an APDM 'Sample Rate:' line) and
/// whose time stamps advance at another by more than this fraction is refused: clocks differ by
/// ppm, a header edited or copied from another recording by >= 10 %.
inline constexpr double kStatedRateMismatch = 0.02;
/// The refusal: an Error at `where` (the header line) naming both rates and where each came from
/// (`stated`: "the '// Update Rate' line", `measured`: "the SampleTimeFine column"), when they
/// differ by more than kStatedRateMismatch of `measured_hz`.
void check_stated_rate(const std::string& where, double stated_hz, std::string_view stated, double measured_hz,
                       std::string_view measured);

/// Rate check shared by all readers: file rate vs --rate (error beyond 1%), or --rate, or error;
/// both bounded by check_file_rate / check_option_rate. `hint`: what to say when the file's rate is
/// out of bounds (the generic CSV's time unit), else check_file_rate's default.
double resolve_rate(const std::string& path, double file_rate, const char* origin, double option_rate,
                    std::string_view hint = {});

/// Counters from timestamps [s]: round((t - t0) * rate), and t0 as rec.clock_start_s (the align
/// stage pairs two such files on their clocks); NaN times are an error naming the line.
void counters_from_time(ImuRecording& rec, const std::vector<double>& t_s);

}  // namespace kneeimu::detail
