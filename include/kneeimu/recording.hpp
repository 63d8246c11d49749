// One sensor's recording as read from a file, before alignment and repair.
#pragma once

#include <cstdint>
#include <string>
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

}  // namespace kneeimu
