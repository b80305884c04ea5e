// π and the conversions between degrees and radians: the one definition of
// each in the project.
#pragma once

namespace fishmocap {

// π as the nearest double (the same value as std::acos(-1.0) and POSIX M_PI).
constexpr double kPi = 3.14159265358979323846;

// `degrees` (degrees) in radians. Computes degrees * (kPi / 180.0): the factor
// is rounded once, so the result can differ in the last bit from
// degrees * kPi / 180.0. Every conversion goes through here so that equal
// inputs give equal bits everywhere.
constexpr double Radians(double degrees) { return degrees * (kPi / 180.0); }

// `radians` (radians) in degrees. Computes radians * (180.0 / kPi), rounded as
// Radians is. Degrees(Radians(x)) is x to within an ulp or so, not always x.
constexpr double Degrees(double radians) { return radians * (180.0 / kPi); }

}  // namespace fishmocap
