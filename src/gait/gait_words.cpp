// Gait stage: the words gait.json uses for its enums, both ways (one table per enum).
#include <array>
#include <string_view>
#include <utility>

#include "kneeimu/gait.hpp"

namespace kneeimu {
namespace {

template <class E, std::size_t N>
using Words = std::array<std::pair<E, const char*>, N>;

constexpr Words<GaitEventType, 3> kEventWords{
    {{GaitEventType::ToeOff, "toe_off"}, {GaitEventType::MidSwing, "mid_swing"}, {GaitEventType::HeelStrike, "heel_strike"}}};
constexpr Words<StrideActivity, 3> kActivityWords{{{StrideActivity::Level, "level"},
                                                   {StrideActivity::StairAscent, "stair_ascent"},
                                                   {StrideActivity::StairDescent, "stair_descent"}}};
constexpr Words<ExclusionReason, 6> kReasonWords{{{ExclusionReason::MissingHeelStrike, "missing_heel_strike"},
                                                  {ExclusionReason::MissingSwing, "missing_swing"},
                                                  {ExclusionReason::StrideTimeTooShort, "stride_time_too_short"},
                                                  {ExclusionReason::StrideTimeTooLong, "stride_time_too_long"},
                                                  {ExclusionReason::MissingToeOff, "missing_toe_off"},
                                                  {ExclusionReason::StancePercentOutOfRange, "stance_percent_out_of_range"}}};
constexpr Words<SwingPolarity, 3> kPolarityWords{
    {{SwingPolarity::Auto, "auto"}, {SwingPolarity::Positive, "positive"}, {SwingPolarity::Negative, "negative"}}};
constexpr Words<HeelStrikeRule, 2> kRuleWords{
    {{HeelStrikeRule::FirstMinimum, "first_minimum"}, {HeelStrikeRule::ZeroCrossing, "zero_crossing"}}};

template <class E, std::size_t N>
const char* word(const Words<E, N>& words, E e) {
    for (const auto& [v, w] : words)
        if (v == e) return w;
    return "?";
}

template <class E, std::size_t N>
bool parse(const Words<E, N>& words, std::string_view text, E& out) {
    for (const auto& [v, w] : words) {
        if (text == w) {
            out = v;
            return true;
        }
    }
    return false;
}

}  // namespace

const char* to_string(GaitEventType t) { return word(kEventWords, t); }
const char* to_string(StrideActivity a) { return word(kActivityWords, a); }
const char* to_string(ExclusionReason r) { return word(kReasonWords, r); }
const char* to_string(SwingPolarity p) { return word(kPolarityWords, p); }
const char* to_string(HeelStrikeRule r) { return word(kRuleWords, r); }

bool from_string(std::string_view text, GaitEventType& out) { return parse(kEventWords, text, out); }
bool from_string(std::string_view text, StrideActivity& out) { return parse(kActivityWords, text, out); }
bool from_string(std::string_view text, ExclusionReason& out) { return parse(kReasonWords, text, out); }
bool from_string(std::string_view text, SwingPolarity& out) { return parse(kPolarityWords, text, out); }
bool from_string(std::string_view text, HeelStrikeRule& out) { return parse(kRuleWords, text, out); }

}  // namespace kneeimu
