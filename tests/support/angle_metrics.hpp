#pragma once
// Error figures of an estimated angle against its reference (simulated truth or the optical
// system), shared by test_real and bench_accuracy (no GoogleTest here, so bench/ can use it).
#include <cmath>
#include <vector>

namespace kneeimu::test {

struct AngleMetrics {
    double rmse = NAN;                 ///< root mean square error [the angles' unit]
    double rmse_offset_removed = NAN;  ///< the same after removing each series' mean [the angles' unit]
    double r = NAN;                    ///< Pearson correlation [-]
};

/// est and ref sample by sample (same length).
inline AngleMetrics compare(const std::vector<double>& est, const std::vector<double>& ref) {
    const double n = static_cast<double>(est.size());
    double me = 0, mr = 0, se = 0;
    for (std::size_t i = 0; i < est.size(); ++i) {
        me += est[i] / n;
        mr += ref[i] / n;
        se += (est[i] - ref[i]) * (est[i] - ref[i]);
    }
    double so = 0, cov = 0, ve = 0, vr = 0;
    for (std::size_t i = 0; i < est.size(); ++i) {
        const double de = est[i] - me, dr = ref[i] - mr;
        so += (de - dr) * (de - dr);
        cov += de * dr;
        ve += de * de;
        vr += dr * dr;
    }
    return {std::sqrt(se / n), std::sqrt(so / n), cov / std::sqrt(ve * vr)};
}

}  // namespace kneeimu::test
