// Per-recording choice among the axis methods. In the angle stage because the consensus criterion
// compares the knee angles the methods give.
#include "kneeimu/axis_select.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "kneeimu/angle.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/units.hpp"

namespace kneeimu {

namespace {

// Offset-removed RMS of the wrapped difference of two angle series [deg].
double offset_removed_rms_deg(const std::vector<KneeAngleSample>& a, const std::vector<KneeAngleSample>& b) {
    std::vector<double> d;
    d.reserve(a.size());
    for (std::size_t k = 0; k < a.size() && k < b.size(); ++k) d.push_back(wrap_pi(a[k].fused_rad - b[k].fused_rad));
    if (d.empty()) return std::numeric_limits<double>::infinity();
    double mean = 0, se = 0;
    for (double x : d) mean += x / static_cast<double>(d.size());
    for (double x : d) se += (x - mean) * (x - mean);
    return std::sqrt(se / static_cast<double>(d.size())) * kDegPerRad;
}

double median(std::vector<double> v) {
    if (v.empty()) return std::numeric_limits<double>::infinity();
    std::sort(v.begin(), v.end());
    const std::size_t h = v.size() / 2;
    return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

void score_consensus(const AlignedSegment& seg, const std::vector<std::optional<Calibration>>& cals,
                     std::vector<AxisCandidate>& cands) {
    std::vector<std::vector<KneeAngleSample>> angles(cals.size());
    for (std::size_t i = 0; i < cals.size(); ++i) {
        if (cals[i]) angles[i] = estimate_angles(seg, *cals[i]);
    }
    for (std::size_t i = 0; i < cals.size(); ++i) {
        std::vector<double> d;
        for (std::size_t j = 0; j < cals.size(); ++j) {
            if (j != i && cals[i] && cals[j]) d.push_back(offset_removed_rms_deg(angles[i], angles[j]));
        }
        cands[i].score = median(d);
    }
}

}  // namespace

AxisSelection calibrate_selecting_axes(const AlignedSegment& seg, const CalibrationOptions& options,
                                       AxisSelectCriterion criterion, const std::vector<AxisMethod>& methods,
                                       std::vector<std::string> sources) {
    if (methods.empty()) throw Error("", "no axis method to choose from");
    std::vector<std::optional<Calibration>> cals(methods.size());
    std::vector<AxisCandidate> cands(methods.size());
    for (std::size_t i = 0; i < methods.size(); ++i) {
        CalibrationOptions o = options;
        o.axis_method = methods[i];
        o.force = true;  // every method is scored; the verdict decides below
        cands[i].method = methods[i];
        try {
            cals[i] = calibrate(seg, o, sources);
        } catch (const Error& e) {
            cands[i].problem = e.what();
            continue;
        }
        cands[i].ok = cals[i]->quality.verdict == CalibrationVerdict::Good;
        if (!cands[i].ok && !cals[i]->quality.problems.empty()) cands[i].problem = cals[i]->quality.problems.front();
        cands[i].score = cals[i]->quality.split_axis_deg;
    }
    if (criterion == AxisSelectCriterion::Consensus) score_consensus(seg, cals, cands);
    auto best_of = [&](bool need_ok) {
        std::optional<std::size_t> best;
        for (std::size_t i = 0; i < cands.size(); ++i) {
            if (!cals[i] || (need_ok && !cands[i].ok)) continue;
            if (!best || cands[i].score < cands[*best].score) best = i;
        }
        return best;
    };
    std::optional<std::size_t> best = best_of(true);
    if (!best && options.force) best = best_of(false);
    if (!best) {
        // None good: calibrate's own refusal with its reason, for the first method.
        CalibrationOptions o = options;
        o.axis_method = methods.front();
        calibrate(seg, o, std::move(sources));
        throw Error("", "no axis method gave a good calibration");
    }
    return {*cals[*best], cands};
}

}  // namespace kneeimu
