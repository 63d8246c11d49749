// Writing a simulation: the two sensors as Xsens text exports and the truth beside them.
#include "kneeimu/simulate.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "kneeimu/read.hpp"
#include "kneeimu/units.hpp"
#include "util/atomic_write.hpp"

namespace kneeimu {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

}  // namespace

void write_simulation(const SimResult& sim, const std::string& prefix) {
    const SimTruth& t = sim.truth;
    // The four files are committed together: all or none of them replace earlier ones.
    detail::StagedOutputs staged;
    staged.stage_file(prefix + "_thigh.txt", [&](const std::string& tmp) { write_xsens_text(tmp, sim.thigh); });
    staged.stage_file(prefix + "_shank.txt", [&](const std::string& tmp) { write_xsens_text(tmp, sim.shank); });
    staged.stage(prefix + "_truth.csv", [&](std::ostream& out) {
        std::string buf = "time_s,knee_flexion_deg\n";
        for (std::size_t k = 0; k < t.time_s.size(); ++k)
            buf += fmt::format("{},{:.6f}\n", t.time_s[k], t.knee_flexion_rad[k] * kDegPerRad);
        out << buf;
    });
    auto vec = [](const Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
    auto mat = [&](const Matrix3d& m) {
        return nlohmann::json::array({vec(m.row(0).transpose()), vec(m.row(1).transpose()), vec(m.row(2).transpose())});
    };
    const SimConfig& c = t.config;
    nlohmann::json j;
    j["j_thigh"] = vec(t.j_thigh);
    j["j_shank"] = vec(t.j_shank);
    j["o_thigh_m"] = vec(t.o_thigh_m);
    j["o_shank_m"] = vec(t.o_shank_m);
    j["thigh_from_sensor"] = mat(t.thigh_from_sensor);
    j["shank_from_sensor"] = mat(t.shank_from_sensor);
    j["rate_hz"] = c.rate_hz;
    j["duration_s"] = c.duration_s;
    j["samples"] = t.time_s.size();
    j["motion"] = to_string(c.motion);
    j["mounting"] = to_string(c.mounting);
    j["mounting_seed"] = c.mounting_seed;
    j["noise_seed"] = c.noise_seed;
    j["heel_strike_s"] = t.heel_strike_s;
    j["stand_up_s"] = t.stand_up_s;
    nlohmann::json strides = nlohmann::json::array();
    for (const auto& st : t.strides)
        strides.push_back({{"start_s", st.start_s}, {"end_s", st.end_s}, {"activity", to_string(st.activity)},
                           {"transition", st.transition}});
    j["strides"] = strides;
    j["start_flexion_deg"] = c.start_flexion_deg;
    j["hold_flexion_deg"] = c.hold_flexion_deg;
    j["stride_time_s"] = c.stride_time_s;
    j["packet_loss"] = c.packet_loss;
    j["side"] = to_string(c.side);
    const SimRealism& r = c.realism;
    j["realism"] = {{"gyr_noise_density_rad_s_sqrt_hz", r.gyr_noise_density_rad_s_sqrt_hz},
                    {"acc_noise_density_m_s2_sqrt_hz", r.acc_noise_density_m_s2_sqrt_hz},
                    {"gyr_bias_instability_rad_s", r.gyr_bias_instability_rad_s},
                    {"acc_bias_m_s2", r.acc_bias_m_s2},
                    {"acc_bias_instability_m_s2", r.acc_bias_instability_m_s2},
                    {"bias_correlation_s", r.bias_correlation_s},
                    {"gyr_scale_error", r.gyr_scale_error},
                    {"acc_scale_error", r.acc_scale_error},
                    {"axis_misalignment_rad", r.axis_misalignment_rad},
                    {"tissue_displacement_m", r.tissue_displacement_m},
                    {"tissue_rotation_rad", r.tissue_rotation_rad},
                    {"tissue_freq_hz", {r.tissue_freq_lo_hz, r.tissue_freq_hi_hz}},
                    {"tissue_decay_s", r.tissue_decay_s},
                    {"sample_jitter_s", r.sample_jitter_s},
                    {"stride_time_cv", r.stride_time_cv},
                    {"knee_amplitude_cv", r.knee_amplitude_cv}};
    j["conventions"] =
        std::string(c.side == SimSide::Right ? "right leg (the left's mirror image); segment frames x forward, y to the "
                                               "walker's left (hinge), z up the segment"
                                             : "left leg; segment frames x forward, y lateral (hinge), z up the segment") +
        "; flexion rate = gyr_thigh . j_thigh - gyr_shank . j_shank; o = knee centre to sensor in the sensor frame";
    staged.stage(prefix + "_truth.json", [&](std::ostream& out) { out << j.dump(2) << '\n'; });
    staged.commit();
}

}  // namespace kneeimu
