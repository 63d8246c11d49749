// The names of the calibration's enums on the command line and in calibration.json.
#include <array>
#include <utility>

#include "kneeimu/calibration.hpp"

namespace kneeimu {
namespace {

constexpr std::array kAxisMethodNames{
    std::pair{AxisMethod::Auto, std::string_view("auto")},
    std::pair{AxisMethod::Hinge, std::string_view("hinge")},
    std::pair{AxisMethod::Level, std::string_view("level")},
    std::pair{AxisMethod::Olsson, std::string_view("olsson")},
    std::pair{AxisMethod::Pca, std::string_view("pca")},
};
constexpr std::array kVerdictNames{
    std::pair{CalibrationVerdict::Good, std::string_view("good")},
    std::pair{CalibrationVerdict::Poor, std::string_view("poor")},
};
constexpr std::array kSideNames{
    std::pair{KneeSide::left, std::string_view("left")},
    std::pair{KneeSide::right, std::string_view("right")},
};

template <typename Names, typename E>
std::string_view name_of(const Names& names, E e) {
    for (const auto& [value, name] : names)
        if (value == e) return name;
    return "unknown";
}

template <typename E, typename Names>
std::optional<E> value_of(const Names& names, std::string_view text) {
    for (const auto& [value, name] : names)
        if (name == text) return value;
    return std::nullopt;
}

}  // namespace

std::string_view to_string(AxisMethod m) { return name_of(kAxisMethodNames, m); }
std::optional<AxisMethod> axis_method_from_string(std::string_view name) {
    return value_of<AxisMethod>(kAxisMethodNames, name);
}
std::string_view to_string(CalibrationVerdict v) { return name_of(kVerdictNames, v); }
std::optional<CalibrationVerdict> verdict_from_string(std::string_view name) {
    return value_of<CalibrationVerdict>(kVerdictNames, name);
}
std::string_view to_string(KneeSide s) { return name_of(kSideNames, s); }
std::optional<KneeSide> knee_side_from_string(std::string_view name) { return value_of<KneeSide>(kSideNames, name); }

}  // namespace kneeimu
