#pragma once
// ../shared/data/seel-prosthesis-gyro: thigh gx,gy,gz, shank gx,gy,gz per row [rad/s], no header.
// Shared by test_calibrate and bench_accuracy (no GoogleTest here).
#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace kneeimu::test {

/// Reads the file's rows into thigh / shank rates; false when it cannot be opened.
inline bool read_prosthesis_gyro(const std::string& path, std::vector<Eigen::Vector3d>& thigh_rad_s,
                                 std::vector<Eigen::Vector3d>& shank_rad_s) {
    std::ifstream in(path);
    if (!in) return false;
    std::string line;
    while (std::getline(in, line)) {
        std::replace(line.begin(), line.end(), ',', ' ');
        std::istringstream ss(line);
        Eigen::Vector3d a, b;
        if (ss >> a.x() >> a.y() >> a.z() >> b.x() >> b.y() >> b.z()) {
            thigh_rad_s.push_back(a);
            shank_rad_s.push_back(b);
        }
    }
    return true;
}

}  // namespace kneeimu::test
