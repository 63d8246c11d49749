// One sensor's recording as read from a file, before alignment and repair.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace kneeimu {

/// The raw samples of one IMU. Rows are in file order; values that were blank, NaN or Inf in the
/// file are stored as NaN (never as zero) so that the align stage can repair and flag them.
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
    virtual const std::string& source() const = 0;
    virtual const std::string& device_id() const = 0;
    /// Sample rate [Hz]; known before the first row.
    virtual double rate_hz() const = 0;
};

/// The rows of a recording already in memory (formats without a streaming reader; tests).
class RecordingRows final : public ImuRowSource {
public:
    explicit RecordingRows(ImuRecording rec) : rec_(std::move(rec)) {}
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

private:
    ImuRecording rec_;
    std::size_t i_ = 0;
};

}  // namespace kneeimu
