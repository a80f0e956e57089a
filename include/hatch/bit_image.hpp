// Binary images PM^x and PM^y (paper §5.2), indexed like the pillars: pixel (m, n) ↔ m·Ny + n.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace hatch {

class BitImage {
  public:
    BitImage() = default;
    BitImage(uint32_t nx, uint32_t ny)
        : nx_(nx), ny_(ny), words_((static_cast<std::size_t>(nx) * ny + 63U) / 64U, 0) {}

    uint32_t nx() const { return nx_; }
    uint32_t ny() const { return ny_; }
    bool Test(std::size_t i) const { return (words_[i >> 6] >> (i & 63U)) & 1U; }
    bool Test(uint32_t m, uint32_t n) const { return Test(static_cast<std::size_t>(m) * ny_ + n); }
    void Set(std::size_t i) { words_[i >> 6] |= uint64_t{1} << (i & 63U); }
    void Clear() { std::fill(words_.begin(), words_.end(), uint64_t{0}); }
    std::size_t memory_bytes() const { return words_.capacity() * sizeof(uint64_t); }

  private:
    uint32_t nx_ = 0, ny_ = 0;
    std::vector<uint64_t> words_;
};

}  // namespace hatch
