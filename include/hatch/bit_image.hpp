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

    /// Bits [first, first + len) as one word, bit 0 = `first`; len in 1..64, inside the image.
    uint64_t Bits(std::size_t first, uint32_t len) const {
        const std::size_t wi = first >> 6;
        const auto b = static_cast<uint32_t>(first & 63U);
        uint64_t v = words_[wi] >> b;
        if (b + len > 64U) {
            v |= words_[wi + 1] << (64U - b);
        }
        return len == 64U ? v : v & ((uint64_t{1} << len) - 1U);
    }

    /// The same pixels with the two axes swapped: pixel (m, n) becomes (n, m).
    BitImage Transposed() const {
        BitImage t(ny_, nx_);
        for (uint32_t m = 0; m < nx_; ++m) {
            for (uint32_t n = 0; n < ny_; ++n) {
                if (Test(m, n)) {
                    t.Set(static_cast<std::size_t>(n) * nx_ + m);
                }
            }
        }
        return t;
    }
    std::size_t memory_bytes() const { return words_.capacity() * sizeof(uint64_t); }

  private:
    uint32_t nx_ = 0, ny_ = 0;
    std::vector<uint64_t> words_;
};

}  // namespace hatch
