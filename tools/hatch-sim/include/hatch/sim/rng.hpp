// A seeded random source whose output is fixed by the C++ standard (std::mt19937_64 is specified
// bit for bit; the std distributions are not), so the same scene and seed give the same bytes on
// every compiler and library.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace hatch::sim {

/// A seed for an independent stream of `seed` (SplitMix64 of the pair), so that drawing more from
/// one purpose (capture loss, reply delays) never shifts the numbers of another (the physics).
inline std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream) {
    std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (stream + 1);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

class Rng {
  public:
    explicit Rng(std::uint64_t seed = 1) : engine_(seed) {}

    /// Uniform in [0, 1), 53 random bits.
    double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

    /// Standard normal by Box–Muller; the second value of each pair is kept for the next call.
    double Normal() {
        if (has_spare_) {
            has_spare_ = false;
            return spare_;
        }
        const double u1 = 1.0 - Uniform();  // (0, 1]: log stays finite
        const double u2 = Uniform();
        const double r = std::sqrt(-2.0 * std::log(u1));
        const double a = 2.0 * std::numbers::pi * u2;
        spare_ = r * std::sin(a);
        has_spare_ = true;
        return r * std::cos(a);
    }

  private:
    std::mt19937_64 engine_;
    bool has_spare_ = false;
    double spare_ = 0.0;
};

}  // namespace hatch::sim
