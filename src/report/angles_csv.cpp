#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <fmt/ostream.h>

#include "kneeimu/report.hpp"
#include "util/atomic_write.hpp"

namespace kneeimu {

void write_angles_csv(const std::string& path, const std::vector<AngleTrack>& tracks) {
    constexpr double deg = 180.0 / std::numbers::pi;
    detail::write_atomically(path, [&](std::ostream& out) {
        std::string buf = "time_s,knee_flexion_deg,gyr_only_deg,acc_only_deg,shank_rate_deg_s,flags\n";
        for (const auto& t : tracks) {
            for (std::size_t k = 0; k < t.angles.size(); ++k) {
                const auto& a = t.angles[k];
                fmt::format_to(std::back_inserter(buf), "{:.4f},{:.4f},{:.4f},", t.segment->time_s(k),
                               a.fused_rad * deg, a.gyr_rad * deg);
                if (std::isfinite(a.acc_rad)) fmt::format_to(std::back_inserter(buf), "{:.4f}", a.acc_rad * deg);
                fmt::format_to(std::back_inserter(buf), ",{:.3f},{}\n", a.shank_rate_rad_s * deg, a.flags);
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
