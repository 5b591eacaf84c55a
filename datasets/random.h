// The project's random number generator: xoshiro256** seeded by splitmix64,
// with its own uniform and Gaussian transforms, so a seed gives the same
// numbers on every platform and standard library (std::normal_distribution
// is implementation-defined). Every random draw in auvslam comes from an Rng
// seeded from the config.
//
// Draw order is part of every seeded output, so a statement draws at most
// once (tests/source_rules_test.cc checks it): in `Vector3d(rng.Gaussian(),
// rng.Gaussian(), rng.Gaussian())` the order would be the compiler's (GCC
// evaluates arguments right to left, clang left to right) and the same seed
// would give other data. The vector helpers below draw one component per
// statement, the last component first.
#ifndef AUVSLAM_DATASETS_RANDOM_H_
#define AUVSLAM_DATASETS_RANDOM_H_

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

namespace auvslam {

class Rng {
 public:
  explicit Rng(uint64_t seed) {
    uint64_t x = seed;
    for (uint64_t& s : s_) s = SplitMix64(&x);
  }
  // A generator for sub-stream `stream` of `seed` (e.g. one per sensor or
  // per particle), independent of how many draws other streams made.
  static Rng Substream(uint64_t seed, uint64_t stream) {
    uint64_t x = seed ^ (0x9e3779b97f4a7c15ull * (stream + 1));
    return Rng(SplitMix64(&x));
  }

  uint64_t NextU64() {
    const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1), 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n).
  uint64_t UniformInt(uint64_t n) {
    return static_cast<uint64_t>(Uniform() * static_cast<double>(n));
  }
  // Standard normal by the Box-Muller transform (both values used).
  double Gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = Uniform();
    while (u1 <= 0.0) u1 = Uniform();
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }
  double Gaussian(double mean, double stddev) {
    return mean + stddev * Gaussian();
  }

 private:
  static uint64_t SplitMix64(uint64_t* x) {
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

// N standard normal draws, the last component first.
template <int N>
Eigen::Matrix<double, N, 1> GaussianVector(Rng& rng) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = N - 1; i >= 0; --i) v(i) = rng.Gaussian();
  return v;
}
// Component i drawn from N(0, stddev(i)^2), the last component first.
template <int N>
Eigen::Matrix<double, N, 1> GaussianVector(
    Rng& rng, const Eigen::Matrix<double, N, 1>& stddev) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = N - 1; i >= 0; --i) v(i) = rng.Gaussian(0, stddev(i));
  return v;
}
// The same with one standard deviation for every component.
template <int N>
Eigen::Matrix<double, N, 1> GaussianVector(Rng& rng, double stddev) {
  return GaussianVector<N>(rng, Eigen::Matrix<double, N, 1>::Constant(stddev));
}
// N uniform draws in [0, 1), the last component first.
template <int N>
Eigen::Matrix<double, N, 1> UniformVector(Rng& rng) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = N - 1; i >= 0; --i) v(i) = rng.Uniform();
  return v;
}
// Component i uniform in [lo(i), hi(i)), the last component first.
template <int N>
Eigen::Matrix<double, N, 1> UniformVector(
    Rng& rng, const Eigen::Matrix<double, N, 1>& lo,
    const Eigen::Matrix<double, N, 1>& hi) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = N - 1; i >= 0; --i) v(i) = rng.Uniform(lo(i), hi(i));
  return v;
}

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_RANDOM_H_
