#pragma once
// The physical constants and unit factors of kneeimu, in one place. SI inside; degrees only at the
// edges (options, printed text, files), converted with these factors.
#include <numbers>

namespace kneeimu {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;  ///< x_deg * kRadPerDeg = x_rad
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;  ///< x_rad * kDegPerRad = x_deg

/// The unit "g" by definition (CGPM 1901), exact: converts readings given in g to m/s^2.
inline constexpr double kStandardGravity_m_s2 = 9.80665;
/// Gravity's magnitude as the models assume it (simulator, stillness tests, accelerometer angle):
/// local gravity is 9.78-9.83 m/s^2 by latitude, and every test against it has a tolerance far wider
/// than that spread, so the thesis's 9.81 is kept; it is not a unit factor (that is the one above).
inline constexpr double kNominalGravity_m_s2 = 9.81;

inline constexpr double kCmPerM = 100.0;
inline constexpr double kPercent = 100.0;  ///< fraction * kPercent = percent

}  // namespace kneeimu
