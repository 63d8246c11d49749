// Angle stage: OpenSim .mot output (include/kneeimu/mot.hpp).
#include "kneeimu/mot.hpp"

#include <filesystem>
#include <iterator>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"
#include "util/atomic_write.hpp"

namespace kneeimu {

void write_angles_mot(const std::string& path, const std::vector<AngleTrack>& tracks, KneeSide side) {
    std::size_t n = 0;
    for (const auto& t : tracks) {
        if (!t.segment && !t.angles.empty()) throw Error(path, "cannot write: angle track without its segment");
        n += t.angles.size();
    }
    std::string name = std::filesystem::path(path).stem().string();
    if (name.empty()) name = "knee_angle";
    const char* column = side == KneeSide::left ? "knee_angle_l" : "knee_angle_r";
    detail::write_atomically(path, [&](std::ostream& out) {
        std::string buf = fmt::format(
            "{}\nversion=1\nnRows={}\nnColumns=2\ninDegrees=yes\n\n"
            "Units are S.I. units (second, meters, Newtons, ...)\nAngles are in degrees.\n\n"
            "endheader\ntime\t{}\n",
            name, n, column);
        for (const auto& t : tracks) {
            for (std::size_t k = 0; k < t.angles.size(); ++k) {
                // OpenSim gait23xx: knee flexion is negative.
                fmt::format_to(std::back_inserter(buf), "{:.8f}\t{:.8f}\n", t.segment->time_s(k),
                               -t.angles[k].fused_rad * kDegPerRad);
                if (buf.size() > (1u << 20)) {
                    out << buf;
                    buf.clear();
                }
            }
        }
        out << buf;
    });
}

}  // namespace kneeimu
