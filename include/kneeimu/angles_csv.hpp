// Angle stage: angles.csv, the result file of the angle stage. Its writer and its one reader live
// here (the gait stage and the report read it through load_angles_csv), in the pattern of
// calibration.json (save_calibration / load_calibration): a typed pair, checked at load.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"

namespace kneeimu {

/// One aligned segment and its angles.
struct AngleTrack {
    const AlignedSegment* segment = nullptr;
    std::vector<KneeAngleSample> angles;
};

/// angles.csv: header `time_s,knee_flexion_deg,gyr_only_deg,acc_only_deg,shank_rate_deg_s,flags`,
/// one row per aligned sample; time from the trial's first sample; degrees, flexion positive;
/// acc_only_deg empty where undefined; flags = SampleFlag bits. Atomic.
void write_angles_csv(const std::string& path, const std::vector<AngleTrack>& tracks);
/// The same text to a stream (for a writer that commits several files together).
void write_angles_csv(std::ostream& out, const std::vector<AngleTrack>& tracks);

/// angles.csv's header line (with its newline), and its rows for samples [begin, end) of
/// `segment` (end clamped to angles.size()) appended to `out`: the pieces write_angles_csv is made
/// of, for writers that stream (the `angle` command writes chunk by chunk).
inline constexpr const char* kAnglesCsvHeader =
    "time_s,knee_flexion_deg,gyr_only_deg,acc_only_deg,shank_rate_deg_s,flags\n";
void append_angles_csv_rows(std::string& out, const AlignedSegment& segment, const std::vector<KneeAngleSample>& angles,
                            std::size_t begin = 0, std::size_t end = static_cast<std::size_t>(-1));

/// Where write_angles_csv_overlapped's `produce` adds the rows.
class AnglesCsvRows {
public:
    virtual ~AnglesCsvRows() = default;
    /// The rows of all `angles` (times segment.time_s(k)), as append_angles_csv_rows writes them;
    /// copied, so that the caller may reuse both at once. Throws what the writing thread met.
    virtual void add(const AlignedSegment& segment, const std::vector<KneeAngleSample>& angles) = 0;
};

/// angles.csv written as it is produced, atomically (temporary file, then rename; removed on any
/// error), the bytes write_angles_csv writes, with the rows formatted and written on a thread of
/// its own while `produce` computes the next ones (a second core): after the header, `produce` is
/// called until it returns false, adding rows with add(). At most 4 added chunks wait (bounded
/// memory; add() waits for the thread). An error of `produce` stops the thread and removes the
/// temporary; a write failure (a full disk) is reported at the end, as every atomic write reports it.
void write_angles_csv_overlapped(const std::string& path, const std::function<bool(AnglesCsvRows& rows)>& produce);

/// angles.csv as read back: one entry per data row, in the file's own units (seconds, degrees),
/// exactly the numbers written, so that the report shows what the file holds. Columns not read
/// (absent, or not asked for) are empty vectors, except flags (0 without the column).
struct AnglesCsv {
    std::string path;
    std::vector<double> time_s;            ///< strictly increasing [s]
    std::vector<double> knee_flexion_deg;  ///< the fused angle [deg]
    std::vector<double> gyr_only_deg;      ///< with columns.estimates: NaN where the file has no such column [deg]
    std::vector<double> acc_only_deg;      ///< with columns.estimates: NaN where empty (undefined) or absent [deg]
    std::vector<double> shank_rate_deg_s;  ///< with columns.shank_rate [deg/s]
    std::vector<std::uint8_t> flags;       ///< SampleFlag bits; 0 without a flags column
    bool has_gyr_only = false, has_acc_only = false, has_flags = false;
    std::size_t size() const { return time_s.size(); }
};

/// What a reader of angles.csv needs beyond time_s and knee_flexion_deg (always required) and
/// flags (read when present): only these are kept, so a long trial is held once.
struct AnglesCsvColumns {
    bool shank_rate = false;  ///< shank_rate_deg_s, required (the gait stage's events)
    bool estimates = false;   ///< gyr_only_deg and acc_only_deg, read when present (the report)
};

/// Reads angles.csv: columns found by name (extra ones ignored), a UTF-8 BOM and blank lines
/// accepted. A regular file is read as it is; a pipe or FIFO once, at most 2 GiB, and a FIFO
/// without a writer is an error, not a hang. Throws kneeimu::Error "FILE[:LINE]: reason" for a
/// missing column, a row with another number of fields than the header, a non-number, a
/// non-finite value, a time that does not increase, a flags value that is not a byte, fewer than
/// 2 rows.
AnglesCsv load_angles_csv(const std::string& path, const AnglesCsvColumns& columns = {});

}  // namespace kneeimu
