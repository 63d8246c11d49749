// Reading stage: sensor files in, ImuRecording out.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kneeimu/recording.hpp"

namespace kneeimu {

struct XsensReadOptions {
    /// Sample rate to use when the file does not state it [Hz]; 0 = must come from the file
    /// (`// Update Rate:` line, else the SampleTimeFine column).
    double rate_hz = 0.0;
};

/// Reads an Xsens MT Manager text export (any delimiter: tab, comma, semicolon, space; old and
/// new headers). Columns are found by name. Throws kneeimu::Error naming the file and line for a
/// malformed file, a missing Acc_/Gyr_ column, or a rate that cannot be known.
///
/// - Delimiter: the most frequent of tab, ';', ',' in the header line (the first non-`//`,
///   non-blank line), else a single space. Fields are split on that one character, so consecutive
///   delimiters are empty fields. CRLF line endings, a UTF-8 BOM and blank lines are accepted.
/// - Values: blank, NaN, Inf (any case/sign) are stored as NaN. With a delimiter other than ','
///   a decimal comma ("9,81") is accepted. Any other unreadable Acc_/Gyr_ field is an error.
/// - Rate: the `// Update Rate:` line; else SampleTimeFine (10 kHz ticks, uint32 wrap): median
///   ticks per packet, refined as the mean over the steps within 5% of it; else options.rate_hz.
///   If the file gives a rate and options.rate_hz differs from it by more than 1%, that is an error.
/// - device_id: the `DeviceId:` header line, else `_XXXXXXXX.txt` (8 hex digits) in the file
///   name, else empty.
ImuRecording read_xsens_text(const std::string& path, const XsensReadOptions& options = {});

/// The Xsens device id in a file name `..._XXXXXXXX.txt` (8 hex digits, as written), else empty.
std::string device_id_from_file_name(const std::string& path);

/// The same reader one row at a time, in bounded memory: a 1 MiB block buffer and one line,
/// whatever the file's size (read_xsens_text is built on it). The rate, device id and header
/// checks are done by the constructor; the rate from SampleTimeFine comes from the first 65536
/// data rows (read ahead once, then re-read). A line longer than 1 MiB is an error.
class XsensTextReader final : public ImuRowSource {
public:
    explicit XsensTextReader(const std::string& path, const XsensReadOptions& options = {});
    ~XsensTextReader() override;
    XsensTextReader(const XsensTextReader&) = delete;
    XsensTextReader& operator=(const XsensTextReader&) = delete;
    bool next(ImuRow& row) override;
    const std::string& source() const override;
    const std::string& device_id() const override;
    double rate_hz() const override;
    /// packet_counter with a PacketCounter column; else time_column where the first rows have
    /// SampleTimeFine (the counters then come from it: a lost packet is a gap), else row_number.
    CounterOrigin counter_origin() const override;
    double clock_start_s() const override;
    /// Where rate_hz came from: "the '// Update Rate' line", "the SampleTimeFine column" or "--rate".
    const std::string& rate_origin() const;
    /// Every column of the file's header, as written (Acc_X, ..., and those kneeimu does not use).
    const std::vector<std::string>& columns() const;
    /// The rows still to come, estimated from the file's size (0 when unknown): for reserving memory.
    std::size_t rows_hint() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The rest of `reader`'s rows as a recording.
ImuRecording read_xsens_text(XsensTextReader& reader);

/// Writes `rec` as an MT Manager 4.x style text export (tab-delimited, `// Update Rate:` header,
/// zero-padded wrapping PacketCounter, SampleTimeFine in 10 kHz ticks). Atomic: written to a
/// temporary file, then renamed over `path`.
/// Values are written with 9 significant digits ("%.9g"), non-finite values as `NaN`. The device
/// id is not written into the file (MT Manager 4.x headers have no DeviceId line): name the file
/// `..._XXXXXXXX.txt` to keep it. A rate the readers refuse (not readable_rate) is an Error.
void write_xsens_text(const std::string& path, const ImuRecording& rec);


// ---- Every supported format (issue 7) -------------------------------------------------------

/// The file formats kneeimu reads. Detected from the file's content (see detect_format).
enum class ImuFormat {
    xsens_text,       ///< Xsens MT Manager text export (`//` header lines, PacketCounter, Acc_X, Gyr_X)
    xsens_mtb,        ///< Xsens MT Manager binary log: a stream of Xbus messages (0xFA 0xFF ...)
    movella_dot_csv,  ///< Movella (Xsens) DOT CSV: PacketCounter,SampleTimeFine[us],...,Acc_X..,Gyr_X[deg/s]..
    apdm_csv,         ///< APDM Opal CSV (`Format=7` multi-sensor, or the older `Test Name:`/`Sample Rate:` one)
    apdm_h5,          ///< APDM Opal HDF5 (.h5): /Sensors/<ID>/{Accelerometer,Gyroscope,Time}
    generic_csv,      ///< any delimited text with a header line; needs ReadOptions::columns
};

/// Short name used in messages and `kneeimu info`: "xsens-text", "xsens-mtb", "movella-dot-csv",
/// "apdm-csv", "apdm-h5", "generic-csv".
const char* format_name(ImuFormat f);

/// Options of read_imu (all optional).
struct ReadOptions {
    /// Sample rate for files that do not state it [Hz]; if the file states one and this differs
    /// by more than 1%, that is an error (as for read_xsens_text).
    double rate_hz = 0.0;
    /// Device to take from a multi-device file (Xsens .mtb, APDM): its id (e.g. "00B421AF",
    /// "5718") or, for APDM, its label ("Right Ankle", "Upper"); case-insensitive. Empty: the
    /// file must hold exactly one device (else the error lists the devices found).
    std::string device;
    /// Generic CSV: column mapping "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz"
    /// (optional key counter=...). Keys are kneeimu's, values the file's header names. Giving it
    /// reads the file as generic CSV.
    std::string columns;
    /// Unit of the gyroscope columns: "rad/s" or "deg/s". Generic CSV: default rad/s. Other
    /// formats: the file's unit is known; giving a different one is an error (wrong file/unit).
    std::string gyr_unit;
    /// Unit of the accelerometer columns: "m/s^2" or "g". Same rules as gyr_unit.
    std::string acc_unit;
    /// Unit of the generic CSV time column: "s" (default), "ms" or "us".
    std::string time_unit;
};

/// The format of `path` from its first bytes and lines (not its name, except to tell an Xsens
/// text export without `//` header from a DOT CSV: `.txt` is Xsens). Throws kneeimu::Error
/// saying what was found when the content is none of the formats.
ImuFormat detect_format(const std::string& path);

/// Reads one IMU from any supported file (format detected from content). Throws kneeimu::Error
/// for a malformed file, a missing channel, a unit mismatch, or a device that must be chosen.
ImuRecording read_imu(const std::string& path, const ReadOptions& options = {});

/// Reads `path` as `format`; if its content is another format, the error names both
/// ("expected apdm-csv, found xsens-mtb").
ImuRecording read_imu_as(const std::string& path, ImuFormat format, const ReadOptions& options = {});

/// One IMU of `path` as rows, for the streaming path: Xsens text exports stream in bounded
/// memory (XsensTextReader); the other formats are read whole (read_imu) and handed out row by
/// row. Same options, checks and errors as read_imu.
std::unique_ptr<ImuRowSource> open_imu_rows(const std::string& path, const ReadOptions& options = {});

/// Every device in `path` (one for single-sensor formats).
std::vector<ImuRecording> read_imu_all(const std::string& path, const ReadOptions& options = {});

/// Reads an Xsens .mtb (MTData2 with Acceleration 0x4020 and RateOfTurn 0x8020, any precision).
/// An Awinda .mtb holding only AwindaSnapshot packets is an error telling the user to export
/// text from MT Manager (use probe_imu to see what it holds).
std::vector<ImuRecording> read_xsens_mtb(const std::string& path, const ReadOptions& options = {});

/// What one device of a file holds (for `kneeimu info`).
struct DeviceSummary {
    std::string device_id;
    std::string label;                  ///< APDM label ("Right Upper Leg"); may be empty
    double rate_hz = 0.0;
    std::string rate_origin;            ///< where the rate came from ("Configuration message", ...)
    std::vector<std::string> channels;  ///< e.g. "Acc_X,Acc_Y,Acc_Z [m/s^2]"
    std::size_t samples = 0;
    double duration_s = 0.0;            ///< (last counter - first counter) / rate
    std::int64_t first_counter = 0, last_counter = 0;
    std::size_t lost_packets = 0;       ///< counter gaps
    std::size_t bad_values = 0;         ///< NaN/Inf acc/gyr components
    bool readable = true;               ///< false: no SI acc/gyr (Awinda snapshots only)
    std::string note;
};
struct FileSummary {
    std::string path;
    ImuFormat format = ImuFormat::xsens_text;
    std::vector<DeviceSummary> devices;
    std::vector<std::string> notes;
};

/// Summary of every device in `path`; works for an Awinda snapshot-only .mtb too.
FileSummary probe_imu(const std::string& path, const ReadOptions& options = {});

}  // namespace kneeimu

namespace kneeimu {

/// The whole of any input file as kneeimu's readers open it: a pipe or FIFO read once (a FIFO
/// silent for 5 s is an error, never a hang), a directory refused naming `what` it should be,
/// more than `max_bytes` an error "PATH: larger than N MiB: not WHAT". For the other stages'
/// inputs (calibration.json, angles.csv, gait.json, a batch manifest).
std::string read_input_file(const std::string& path, const char* what, std::size_t max_bytes);

/// A stream over an input file: a regular file read as it is (any size), anything else through
/// read_input_file (once, at most max_bytes, never a hang).
std::unique_ptr<std::istream> open_input_stream(const std::string& path, const char* what, std::size_t max_bytes);

/// A `--mapping` file: which device of a multi-sensor recording is the thigh and which the shank.
struct DeviceMapping {
    std::string thigh, shank;  ///< device ids (or APDM labels), as written in the file
    /// Recording PREFIX or multi-device file; empty when the file names none. A relative path is
    /// taken relative to the mapping file's folder.
    std::string recording;
};
/// Reads a mapping file: lines `thigh=ID`, `shank=ID`, optional `recording=PREFIX` (`:` or `,`
/// also separate; blank and `#` lines skipped, and a `#` after a blank starts a comment), or a JSON object {"thigh": "ID", "shank": "ID",
/// "recording": "PREFIX"} (parsed with nlohmann-json: any size and nesting is handled without
/// recursion per character; at most kMaxMappingBytes). Throws kneeimu::Error "FILE[:LINE]:
/// reason" naming the key for an unknown, duplicated, missing or non-string key.
DeviceMapping read_device_mapping(const std::string& path);
inline constexpr std::size_t kMaxMappingBytes = std::size_t{64} << 20;

}  // namespace kneeimu
