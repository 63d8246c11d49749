// Gait stage: gait events from the shank gyroscope, strides and their knee-angle parameters,
// sit-to-stand repetitions and the walk's trend over time (thesis 3.1). Definitions and units of
// every number: docs/gait.md.
//
// In the style of VQF (like the angle stage): a parameters struct with the unit of every
// setting, an online detector with a per-sample update() and a bounded, documented delay, and a
// batch call built on that same update(), so live and offline events are identical.
//
// Method (Aminian et al. 2002, Salarian et al. 2004): the shank's angular rate about the knee
// axis (angles.csv shank_rate_deg_s, g2.j2) has a large peak in mid-swing; heel strike (initial
// contact) is the first minimum after it, toe-off the last minimum before it. Walking bouts are
// found first (at least `min_bout_strides` consecutive strides of plausible length); events are
// reported only inside bouts, so turns, pauses, starts and stops do not produce strides.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/angles_csv.hpp"

namespace kneeimu {

/// Which way the mid-swing peak of the shank rate points.
enum class SwingPolarity {
    /// Batch: decided by the data (the sign of the largest excursion of the smoothed rate).
    /// Online: Positive, which is kneeimu's convention (flexion positive makes g2.j2 the shank's
    /// forward rotation, positive in swing, for either leg); resolve it once with
    /// resolve_swing_polarity() when a stored trial is at hand.
    Auto,
    Positive,
    Negative,
};

/// Which instant after the mid-swing peak is the heel strike (initial contact).
enum class HeelStrikeRule {
    /// The first local minimum of the shank rate after the peak (Aminian 2002, Salarian 2004).
    /// With a heel impact this follows contact closely (Greene 2010: tens of ms); without one
    /// (the simulator) it is the loading-response dip, ~7 % of the cycle after contact.
    FirstMinimum,
    /// The shank rate's downward zero crossing after the peak: the shank stops swinging forward,
    /// which is where the knee reaches its terminal-swing extension and contact occurs. Where the
    /// rate does not cross zero within heel_strike_window_s (a short stopping step), the first
    /// minimum is used.
    ZeroCrossing,
};

struct GaitParams {
    /// Zero-phase smoothing of the shank rate: a centred Hann window of this total length [s].
    /// It delays the detector by half of it but does not shift the events in time.
    double smoothing_window_s = 0.05;
    /// A mid-swing peak must exceed this shank rate (after the sign is applied) [deg/s]: the
    /// absolute floor. Within a bout the threshold adapts to the walker (relative_swing_peak).
    /// Was 100 deg/s with no relative rule: a weak step (~90 deg/s) split the bout.
    double min_swing_peak_deg_s = 40.0;
    /// ... and this share of the median mid-swing peak of the bout's last swing_history swings [-].
    /// 0.15: bench_gait's weak steps (swing rate 20-50 % of the others) 97 % of strides found, no
    /// extra stride (0.25: 87 %); a stance bump cannot pass it within min_stride_s of a swing.
    double relative_swing_peak = 0.15;
    /// A mid-swing peak is the largest value within +- this time [s] (also the shortest time
    /// between two peaks of one leg).
    double peak_half_window_s = 0.3;
    double heel_strike_window_s = 0.4;  ///< heel strike: searched within this time after the mid-swing peak [s]
    /// Default ZeroCrossing: within 30 ms of contact in simulation and within ~20 ms of the Vicon
    /// knee's terminal-swing minimum on neura-walk-left, where the first minimum lags 30-90 ms.
    HeelStrikeRule heel_strike_rule = HeelStrikeRule::ZeroCrossing;
    double toe_off_window_s = 0.5;  ///< toe-off: the last local minimum within this time before the mid-swing peak [s]
    /// ... or within this share of the time since the previous mid-swing peak, where that is longer
    /// (at most max_stride_s): toe-off leads mid-swing by ~20 % of the stride, 0.57 s in a 1.9 s
    /// simulated stride, so a fixed 0.5 s had excluded every stride of strides >= 1.7 s [-].
    double toe_off_stride_share = 0.35;
    double min_half_window_s = 0.03;  ///< a local minimum is the lowest value within +- this time (no noise wiggles) [s]
    /// Plausible time between consecutive mid-swing peaks of one leg, i.e. a stride [s]. A longer
    /// gap ends a walking bout unless it is a bridged missing swing; a peak closer than
    /// min_stride_s to the previous swing is not a swing (it neither starts a stride nor ends
    /// the bout).
    double min_stride_s = 0.6;
    double max_stride_s = 2.5;
    /// A walking bout needs at least this many consecutive plausible strides (mid-swing peak to
    /// mid-swing peak) [strides]. Bouts are only reported once confirmed.
    int min_bout_strides = 3;
    /// The swing's knee excursion (max flexion within +- peak_half_window_s of a mid-swing peak
    /// minus the min flexion from toe_off_window_s before the peak to the peak; independent of the
    /// calibration's zero) must be at least this: the absolute floor; rejects shank rotations
    /// without a swing, e.g. turning on the spot [deg]. (Was: max flexion >= 15 deg.)
    double min_swing_flexion_deg = 8.0;
    double relative_swing_flexion = 0.25;  ///< ... and this share of the median of the bout's last swing_history [-]
    /// Swings of the current bout the relative thresholds and the bout's stride time are the
    /// median of [swings].
    int swing_history = 5;
    /// A gap between mid-swing peaks of bridge_min..bridge_max times the bout's median stride
    /// (and at most 2 * max_stride_s) is one missing swing (a step too weak or odd to be seen):
    /// the bout goes on, the two strides around it become one excluded stride ("missing_swing")
    /// instead of a bout end [-]. A shorter gap is a stride, a longer one ends the bout.
    double bridge_min_stride_ratio = 1.6;
    double bridge_max_stride_ratio = 2.5;
    SwingPolarity polarity = SwingPolarity::Auto;

    // Stride acceptance (analysis; the detector does not use these).
    double min_stance_percent = 40.0;  ///< strides with stance below this are excluded [% of stride]
    double max_stance_percent = 80.0;  ///< strides with stance above this are excluded [% of stride]
    /// Loading response: the first part of the stride searched for the flexion peak [% of stride].
    double loading_response_percent = 20.0;
    /// Length of the windows of walk_over_time (six-minute-walk style trend) [s].
    double trend_window_s = 60.0;

    // Stair strides from the knee pattern (analysis; docs/gait.md "Stairs"). Level walking
    // contacts the ground nearly straight (0-5 deg) and flexes only ~15-20 deg under load;
    // stair ascent lands flexed (~55-60 deg) and extends under load; stair descent lands
    // nearly straight and flexes under load as the body lowers (Riener 2002, Protopapadaki 2007).
    /// Ascent: flexion at initial contact at least this [deg] ...
    double stair_ascent_min_contact_deg = 40.0;
    /// ... and the stance minimum at least this below the contact flexion (extends under load) [deg].
    double stair_ascent_min_extension_deg = 20.0;
    /// Descent: flexion at initial contact below this [deg] ...
    double stair_descent_max_contact_deg = 40.0;
    /// ... and the mean flexion over the loaded window at least this above the contact flexion [deg].
    double stair_descent_min_loaded_flexion_deg = 20.0;
    /// The loaded window of the descent rule: from .. to this share of the stride [% of stride].
    double stair_descent_window_start_percent = 30.0;
    double stair_descent_window_end_percent = 50.0;
    /// A stair bout: at least this many consecutive strides of one stair class [strides].
    int min_stair_bout_strides = 2;
};

enum class GaitEventType : std::uint8_t { ToeOff, MidSwing, HeelStrike };
const char* to_string(GaitEventType t);

struct GaitEvent {
    GaitEventType type = GaitEventType::MidSwing;
    double time_s = 0.0;            ///< refined by parabolic interpolation over 3 samples [s]
    std::uint64_t sample = 0;       ///< index of the sample (count of update() calls before it)
    double shank_rate_rad_s = 0.0;  ///< smoothed shank rate at the event, as in the input [rad/s]
    int bout = 0;                   ///< walking bout number, from 0
    int swing = 0;                  ///< mid-swing number within the bout, from 0
};

/// Online detector. Feed every sample (equally spaced at rate_hz) with update(); it returns the
/// events that became certain with this sample, in time order, each exactly once.
///
/// Delay (look-ahead): inside a confirmed bout a mid-swing is returned half the smoothing window
/// + peak_half_window_s after it occurred, a toe-off with that mid-swing (at most
/// toe_off_window_s, or toe_off_stride_share of max_stride_s, earlier), a heel strike at most half the smoothing window +
/// heel_strike_window_s + min_half_window_s after its mid-swing: max_delay_in_bout_s()
/// (default 1.2 s). The events of a bout's first strides wait until the bout is confirmed
/// (its swing number reaches min_bout_strides; a bridged missing swing counts, so the last gap
/// may span two strides): max_delay_s() = (min_bout_strides + 1) * max_stride_s + the longer
/// toe-off window + peak_half_window_s + half the smoothing window (default 11.2 s).
/// finish() flushes the end of a recording.
///
/// Cost: O(1) per sample (amortised), independent of the length of a bout; memory: the
/// look-back buffer and the swings not yet returned.
class GaitEventDetector {
public:
    GaitEventDetector(double rate_hz, const GaitParams& params = {});

    std::vector<GaitEvent> update(double time_s, double shank_rate_rad_s, double knee_flexion_rad);
    /// End of input: the samples still waiting for look-ahead are decided with what is there.
    std::vector<GaitEvent> finish();
    void reset();

    double max_delay_s() const;
    double max_delay_in_bout_s() const;
    /// Samples the detector keeps (look-back and look-ahead) [samples].
    std::size_t buffer_samples() const { return cap_; }
    SwingPolarity polarity() const { return sign_ > 0 ? SwingPolarity::Positive : SwingPolarity::Negative; }
    const GaitParams& params() const { return params_; }
    /// Peaks that passed every swing test but came within min_stride_s of the previous swing, so
    /// were not taken as swings (a stance bump, or strides shorter than min_stride_s) [peaks].
    std::uint64_t close_peaks() const { return close_peaks_; }

private:
    struct Swing {
        std::uint64_t peak = 0;
        int slot = 0;          ///< swing number within the bout (a bridged missing swing skips one)
        std::optional<GaitEvent> to, ms, hs;
        bool hs_done = false;  ///< the heel-strike search is over (found or not)
        bool head_out = false; ///< toe-off and mid-swing returned
    };
    void process_smoothed(std::uint64_t k, std::vector<GaitEvent>& out, bool final);
    void smooth_and_process(std::uint64_t k, std::vector<GaitEvent>& out);  // smoothed sample k, then process_smoothed
    double ys(std::uint64_t k) const;       // smoothed, signed value at absolute index k
    double ts(std::uint64_t k) const;       // time of absolute index k
    double fl(std::uint64_t k) const;       // knee flexion of absolute index k
    bool is_local_min(std::uint64_t k, std::uint64_t newest) const;
    GaitEvent make_event(GaitEventType type, std::uint64_t k) const;
    void close_bout(std::vector<GaitEvent>& out);
    void forget_bout();  // the current bout's swings and adaptive thresholds, after its end
    void emit_ready(std::vector<GaitEvent>& out);

    GaitParams params_;
    double rate_hz_;
    double sign_ = 1.0;
    std::size_t half_smooth_, half_peak_, hs_win_, to_win_, half_min_, cap_;
    std::size_t to_win_max_;  // the toe-off window of the longest stride (toe_off_stride_share)
    std::uint64_t close_peaks_ = 0;
    std::vector<double> kernel_;
    std::deque<double> raw_, time_, flex_;  // raw signed rate, time, flexion of the last samples
    std::deque<double> smooth_;      // smoothed values; smooth_.back() is index smoothed_count_-1
    std::uint64_t raw_count_ = 0, smoothed_count_ = 0;
    // Swings of the current (maybe unconfirmed) bout not yet all returned, and the last one
    // (the previous heel strike bounds the next toe-off search): bounded, not the whole bout.
    std::deque<Swing> run_;
    std::size_t emitted_ = 0;        // swings of run_ whose events are all returned
    // The bout's last swing_history mid-swing peaks [rad/s], knee excursions [rad] and
    // peak-to-peak stride times [samples]: the adaptive thresholds.
    std::deque<double> recent_peak_, recent_excursion_, recent_stride_;
    double median_stride_samples() const;  // 0 while unknown
    std::uint64_t bout_timeout_samples() const;
    bool confirmed_ = false;
    int bout_ = 0;
    std::uint64_t next_peak_candidate_ = 0;  ///< next smoothed index to test for a peak
};

/// One contiguous track of the gait stage's input (a row of angles.csv per sample).
struct GaitInput {
    double rate_hz = 0.0;
    std::vector<double> time_s;
    std::vector<double> knee_flexion_rad;
    std::vector<double> shank_rate_rad_s;
    std::vector<std::uint8_t> flags;
    std::size_t size() const { return time_s.size(); }
};

/// The gait input from the angle stage's output, in memory.
GaitInput gait_input(const AlignedSegment& seg, const std::vector<KneeAngleSample>& angles);

/// The gait input from angles.csv as read (load_angles_csv with columns.shank_rate), degrees
/// turned into radians in place: split into tracks where time jumps by more than 1.5 sample
/// periods (one per aligned segment); rate_hz from the median sample period.
std::vector<GaitInput> gait_inputs(AnglesCsv&& csv);

/// Reads angles.csv into gait input (load_angles_csv's errors: "FILE:LINE: reason" for a missing
/// column, a non-number, a non-finite or decreasing time, fewer than 2 rows).
inline std::vector<GaitInput> load_gait_inputs(const std::string& path) {
    return gait_inputs(load_angles_csv(path, {.shank_rate = true}));
}

/// The polarity the data shows: Negative where the median of the broad negative peaks of the
/// shank rate (averaged over 0.2 s, each the largest within +-peak_half_window_s, at least
/// min_swing_peak_deg_s; at least min_bout_strides of them) is more than 1.25 times the positive
/// peaks' median; else Positive (the
/// convention). A median: one fast movement (a knee bend, a kick) does not decide a walk's sign.
SwingPolarity resolve_swing_polarity(const GaitInput& in, const GaitParams& params = {});

/// The batch path: a fresh GaitEventDetector over every sample, then finish(). With
/// params.polarity == Auto the polarity is first resolved from the data.
/// `close_peaks` (if given) receives GaitEventDetector::close_peaks().
std::vector<GaitEvent> detect_gait_events(const GaitInput& in, const GaitParams& params = {},
                                          std::uint64_t* close_peaks = nullptr);

struct MeanSd {
    double mean = 0.0, sd = 0.0;  ///< SD with n-1; 0 for a single value; NaN for none
};

/// What a stride's knee pattern says the leg did (GaitParams stair_* rules).
enum class StrideActivity : std::uint8_t { Level, StairAscent, StairDescent };

/// Why a stride between two heel strikes is not an accepted stride (gait.json's words: to_string).
enum class ExclusionReason : std::uint8_t {
    MissingHeelStrike,       ///< "missing_heel_strike": a swing in between had no heel strike
    MissingSwing,            ///< "missing_swing": a swing bridged as missing (GaitParams::bridge_*)
    StrideTimeTooShort,      ///< "stride_time_too_short": below GaitParams::min_stride_s
    StrideTimeTooLong,       ///< "stride_time_too_long": above GaitParams::max_stride_s
    MissingToeOff,           ///< "missing_toe_off": no toe-off inside the stride
    StancePercentOutOfRange, ///< "stance_percent_out_of_range": outside min/max_stance_percent
};
const char* to_string(ExclusionReason r);

const char* to_string(StrideActivity a);  ///< "level", "stair_ascent", "stair_descent"
const char* to_string(SwingPolarity p);   ///< "auto", "positive", "negative"
const char* to_string(HeelStrikeRule r);  ///< "first_minimum", "zero_crossing"

/// The enum value whose to_string is `text` (gait.json read back); false when there is none.
bool from_string(std::string_view text, GaitEventType& out);
bool from_string(std::string_view text, StrideActivity& out);
bool from_string(std::string_view text, ExclusionReason& out);
bool from_string(std::string_view text, SwingPolarity& out);
bool from_string(std::string_view text, HeelStrikeRule& out);

/// One stride: heel strike to the next heel strike of the same leg. Angles in degrees, flexion
/// positive; times in seconds from the trial's first sample; "percent" = % of the stride.
struct Stride {
    int bout = 0;
    double start_s = 0.0, end_s = 0.0, stride_time_s = 0.0;
    double toe_off_s = 0.0;  ///< NaN when missing
    double stance_time_s = 0.0, swing_time_s = 0.0;
    double stance_percent = 0.0, swing_percent = 0.0;
    double flexion_initial_contact_deg = 0.0;
    double loading_response_peak_deg = 0.0;  ///< max in the first loading_response_percent
    double stance_min_flexion_deg = 0.0;     ///< min from the loading peak to toe-off
    double flexion_toe_off_deg = 0.0;
    double peak_swing_flexion_deg = 0.0;     ///< max from toe-off to the end
    double peak_swing_time_percent = 0.0;    ///< time of that max [% of stride]
    double range_of_motion_deg = 0.0;        ///< max - min over the stride
    /// Mean flexion over stair_descent_window_{start,end}_percent of the stride [deg].
    double loaded_window_flexion_deg = 0.0;
    StrideActivity activity = StrideActivity::Level;
    std::vector<double> curve_deg;           ///< 101 points, 0..100 % of the stride
};

/// A stair bout: at least min_stair_bout_strides consecutive accepted strides (each ending where
/// the next starts, within one walking bout) of one stair activity.
struct StairBout {
    StrideActivity type = StrideActivity::StairAscent;
    int bout = 0;                    ///< the walking bout it lies in
    double start_s = 0.0, end_s = 0.0;  ///< first stride's start, last stride's end [s]
    int stride_count = 0;
    double peak_flexion_deg = 0.0;   ///< max knee flexion from start_s to end_s [deg]
    MeanSd peak_swing_flexion_deg;   ///< over the bout's strides [deg]
};

/// The strides of one activity, summarised.
struct ActivitySummary {
    int stride_count = 0;
    MeanSd stride_time_s, flexion_initial_contact_deg, peak_swing_flexion_deg, range_of_motion_deg;
    std::vector<double> mean_curve_deg, sd_curve_deg;  ///< 101 points each; empty without strides
};


struct ExcludedStride {
    int bout = 0;
    double start_s = 0.0, end_s = 0.0;
    ExclusionReason reason = ExclusionReason::MissingToeOff;
};

struct SitToStandRep {
    double start_s = 0.0;          ///< the knee starts extending from seated [s]
    double standing_s = 0.0;       ///< standing reached (extension stops) [s]
    double sit_down_start_s = 0.0; ///< the knee starts flexing to sit [s]
    double end_s = 0.0;            ///< seated again (flexion stops) [s]; NaN if the trial ends first
    double duration_s = 0.0;       ///< end_s - start_s [s]
    double stand_up_duration_s = 0.0;  ///< standing_s - start_s [s]
    double peak_flexion_deg = 0.0;     ///< max flexion from the start to the end [deg]
    double standing_flexion_deg = 0.0; ///< min flexion while standing [deg]
};

struct SitToStandParams {
    double seated_min_flexion_deg = 60.0;    ///< flexion above this counts as seated [deg]
    double standing_max_flexion_deg = 25.0;  ///< flexion below this counts as standing [deg]
    double still_rate_deg_s = 8.0;           ///< movement starts/ends where |d flexion/dt| crosses this [deg/s]
    /// Shortest time from leaving seated_min to reaching standing_max flexion [s]. A swing
    /// passes these levels in ~0.15 s; the simulated stand-up (1.5 s) in 0.3 s.
    double min_transition_s = 0.2;
    /// Shortest time continuously above seated_min_flexion_deg before a stand-up [s] (a swing
    /// stays above 60 deg for ~0.1 s).
    double min_seated_s = 0.3;
};

struct SitToStandResult {
    std::vector<SitToStandRep> repetitions;
    /// Stand-ups started within 30 s of the first (30-second chair-stand test count).
    int chair_stand_30s_count = 0;
    /// Five-times sit-to-stand: start of the first to the end of the fifth repetition [s]; NaN
    /// with fewer than five.
    double five_times_sit_to_stand_s = 0.0;
};

struct WalkWindow {
    double start_s = 0.0, end_s = 0.0;
    int stride_count = 0;
    double cadence_steps_per_min = 0.0;  ///< NaN without strides
    double mean_peak_swing_flexion_deg = 0.0;
};

/// The angles a gait analysis read, so that a reader can tell whether a gait.json belongs to an
/// angles.csv (the report refuses another trial's): samples, first and last time [s], mean knee
/// flexion over all samples [deg]. samples = 0: unknown (files written before this was recorded).
struct AnglesIdentity {
    std::size_t samples = 0;
    double start_s = 0.0, end_s = 0.0, mean_flexion_deg = 0.0;
};

/// One leg's gait. The trial summaries (cadence, the MeanSd fields, the mean curve, symmetry,
/// walk_over_time) are over the level strides only, so stairs do not distort the clinical gait
/// numbers; `strides` holds every accepted stride with its activity; stair strides are summarised
/// in `stair_bouts`, `stair_ascent` and `stair_descent`.
struct GaitSide {
    std::string source;
    std::optional<KneeSide> side;  ///< the leg, when known ("side" in gait.json, null when not)
    AnglesIdentity angles;  ///< of the input tracks, all together
    SwingPolarity polarity = SwingPolarity::Positive;
    std::vector<GaitEvent> events;
    int bout_count = 0;
    /// Peaks that passed every swing test but came within min_stride_s of the swing before
    /// (GaitEventDetector::close_peaks): many of them mean strides shorter than min_stride_s,
    /// each reported stride then spanning two (gait_notices says so) [peaks].
    int close_swing_peaks = 0;
    std::vector<Stride> strides;
    std::vector<ExcludedStride> excluded;
    double cadence_steps_per_min = 0.0;  ///< 2 * 60 / mean stride time (one leg's strides) [steps/min]
    MeanSd stride_time_s, stance_percent, swing_percent, flexion_initial_contact_deg,
        loading_response_peak_deg, stance_min_flexion_deg, flexion_toe_off_deg, peak_swing_flexion_deg,
        peak_swing_time_percent, range_of_motion_deg;
    std::vector<double> mean_curve_deg, sd_curve_deg;  ///< 101 points each; empty without strides
    SitToStandResult sit_to_stand;
    std::vector<WalkWindow> walk_over_time;
    int level_stride_count = 0;
    ActivitySummary stair_ascent, stair_descent;
    std::vector<StairBout> stair_bouts;
};

/// The activity a stride's knee pattern shows (needs its flexion_initial_contact_deg,
/// stance_min_flexion_deg and loaded_window_flexion_deg):
/// ascent  if contact >= stair_ascent_min_contact_deg and
///            stance_min <= contact - stair_ascent_min_extension_deg;
/// descent if contact <  stair_descent_max_contact_deg and
///            loaded_window >= contact + stair_descent_min_loaded_flexion_deg;
/// otherwise level.
StrideActivity classify_stride(const Stride& s, const GaitParams& params = {});

/// Strides, their parameters and the summaries from detected events and the knee angle.
GaitSide analyse_gait(const std::vector<GaitInput>& tracks, const GaitParams& params = {},
                      const SitToStandParams& sts = {});

/// Sit-to-stand repetitions from the knee angle alone; samples inside `walking` intervals are
/// not used as transitions.
SitToStandResult detect_sit_to_stand(const GaitInput& in, const SitToStandParams& params = {},
                                     const std::vector<std::pair<double, double>>& walking = {});

/// The knee angle of [start_s, end_s] resampled at 101 points (linear interpolation) [deg].
std::vector<double> normalised_curve_deg(const GaitInput& in, double start_s, double end_s);

/// Symmetry index 100 * (L - R) / (0.5 * (L + R)) [%].
double symmetry_index_percent(double left, double right);

/// gait.json (atomic). `right` may be null; with both sides the top level holds `side` (the left
/// leg), "right" the other and "symmetry_index_percent" compares them (docs/gait.md).
void write_gait_json(const std::string& path, const GaitSide& side, const GaitSide* right = nullptr,
                     const GaitParams& params = {});
/// gait.json read back: what write_gait_json wrote, typed.
struct GaitResult {
    GaitSide side;                  ///< the only leg, or the left one
    std::optional<GaitSide> right;  ///< the other leg ("right")
    /// "parameters": the analysis settings the file records (the rest keep their defaults).
    GaitParams params;
    /// symmetry_index_percent with two sides, by GaitParameter::symmetry key [%].
    std::map<std::string, double> symmetry_index_percent;
};

/// Reads gait.json (a regular file as it is; a pipe or FIFO once, at most 2 GiB, never a hang).
/// Every field is checked against the type the writer gives it, and the lists against each
/// other: errors are one line `FILE: FIELD: reason` (FIELD e.g. walk_over_time.windows[0].end_s):
/// not valid JSON, not a gait file (no "kneeimu_gait_version"), a field of another type (numbers
/// may be null: undetermined, read as NaN), a whole number expected, a word no enum has, a count
/// that differs from its list, a mean curve of other than 101 points. Numbers and lists the file
/// lacks (older files) are NaN and empty; the counts and stride_count_by_activity are checked,
/// not stored (they are the lists' sizes).
GaitResult load_gait_json(const std::string& path);

/// Strides as CSV, one row per stride (accepted and excluded, with the reason) (atomic).
void write_gait_strides_csv(const std::string& path, const GaitSide& side, const GaitSide* right = nullptr);

}  // namespace kneeimu
