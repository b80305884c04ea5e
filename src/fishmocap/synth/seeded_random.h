// Counter-based random numbers for the synthetic data: every value is a hash of
// a seed and integer keys (pixel index, frame, item number), so results do not
// depend on thread count or evaluation order and are the same on every
// platform (unlike the distributions of <random>).
#pragma once

#include <cmath>
#include <cstdint>

#include "fishmocap/util/angles.h"

namespace fishmocap {

// SplitMix64's finaliser (Steele, Lea and Flood, "Fast splittable pseudorandom
// number generators", OOPSLA 2014): a bijective 64-bit mix.
inline uint64_t MixBits(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A hash of a seed and up to three keys.
inline uint64_t HashKeys(uint64_t seed, uint64_t a, uint64_t b = 0, uint64_t c = 0) {
  return MixBits(MixBits(MixBits(MixBits(seed) ^ a) ^ b) ^ c);
}

// Uniform in [0, 1) from the top 53 bits of a hash.
inline double HashToUnit(uint64_t hash) { return static_cast<double>(hash >> 11) * 0x1.0p-53; }

// A reproducible stream of numbers: the n-th draw is a hash of (seed, stream, n).
class SeededSequence {
 public:
  SeededSequence(uint64_t seed, uint64_t stream) : seed_(seed), stream_(stream) {}
  // Uniform in [low, high).
  double Uniform(double low = 0.0, double high = 1.0) {
    return low + (high - low) * HashToUnit(HashKeys(seed_, stream_, counter_++));
  }
  // Standard normal, by the Box–Muller transform.
  double Gaussian() {
    const double u1 = 1.0 - Uniform();  // in (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  // Two independent standard normals, by Marsaglia's polar method (Marsaglia
  // and Bray, "A convenient method for generating normal variables", SIAM
  // Review 1964): no trigonometric functions.
  void GaussianPair(double* first, double* second) {
    double x, y, r2;
    do {
      x = Uniform(-1.0, 1.0);
      y = Uniform(-1.0, 1.0);
      r2 = x * x + y * y;
    } while (r2 >= 1.0 || r2 == 0.0);
    const double factor = std::sqrt(-2.0 * std::log(r2) / r2);
    *first = x * factor;
    *second = y * factor;
  }
  // Uniform integer in [0, count), count > 0.
  int Index(int count) { return static_cast<int>(Uniform() * count) % count; }

 private:
  uint64_t seed_;
  uint64_t stream_;
  uint64_t counter_ = 0;
};

// Value noise in [0, 1): hashed values on the integer lattice of the plane,
// interpolated with smoothstep weights (so the value stays within the range of
// the four surrounding lattice values).
inline double ValueNoise(uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  auto lattice = [&](int64_t i, int64_t j) {
    return HashToUnit(HashKeys(seed, static_cast<uint64_t>(i), static_cast<uint64_t>(j)));
  };
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const double bottom = lattice(ix, iy) + sx * (lattice(ix + 1, iy) - lattice(ix, iy));
  const double top = lattice(ix, iy + 1) + sx * (lattice(ix + 1, iy + 1) - lattice(ix, iy + 1));
  return bottom + sy * (top - bottom);
}

}  // namespace fishmocap
