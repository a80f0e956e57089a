// Occupancy bit sets laid out pillar by pillar (paper §5.1): the depth bits of one pillar (m, n)
// are contiguous 64-bit words, so a pillar's run can be read without touching its neighbours.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace hatch {

/// Set bits in `n` words. With the POPCNT instruction where the CPU has it: Debian's amd64
/// baseline lacks it, and the library routine the compiler falls back to costs a call per word.
uint32_t CountBits(const uint64_t* words, uint32_t n);

class PillarBitGrid {
  public:
    PillarBitGrid() = default;
    PillarBitGrid(uint32_t nx, uint32_t ny, uint32_t nz);

    uint32_t nx() const { return nx_; }
    uint32_t ny() const { return ny_; }
    uint32_t nz() const { return nz_; }
    uint32_t words_per_pillar() const { return wpp_; }
    std::size_t pillar_count() const { return static_cast<std::size_t>(nx_) * ny_; }
    std::size_t PillarIndex(uint32_t m, uint32_t n) const {
        return static_cast<std::size_t>(m) * ny_ + n;
    }

    /// Sets bit q of pillar p; true when it was clear (the bit flipped).
    bool TestAndSet(std::size_t pillar, uint32_t q) {
        uint64_t& w = words_[pillar * wpp_ + (q >> 6)];
        const uint64_t bit = uint64_t{1} << (q & 63U);
        const bool was_clear = (w & bit) == 0;
        w |= bit;
        return was_clear;
    }
    bool Test(std::size_t pillar, uint32_t q) const {
        return (words_[pillar * wpp_ + (q >> 6)] >> (q & 63U)) & 1U;
    }
    const uint64_t* Pillar(std::size_t pillar) const { return &words_[pillar * wpp_]; }
    /// How many cells of pillar p are occupied.
    uint32_t CellsSet(std::size_t pillar) const { return CountBits(Pillar(pillar), wpp_); }
    /// The occupied cell nearest z_min (the pillar's top), or UINT32_MAX for an empty pillar.
    uint32_t TopCell(std::size_t pillar) const;
    /// Asks the memory system for pillar p ahead of a read (a hint only). Its last word too:
    /// the pillars are not aligned to cache lines, and one of several words often spans two.
    void Prefetch(std::size_t pillar) const {
        const uint64_t* words = Pillar(pillar);
        __builtin_prefetch(words);
        __builtin_prefetch(words + (wpp_ - 1U));
    }
    void ClearPillar(std::size_t pillar);
    void ClearAll();

    std::size_t memory_bytes() const { return words_.capacity() * sizeof(uint64_t); }
    static std::size_t BytesFor(uint32_t nx, uint32_t ny, uint32_t nz);

  private:
    uint32_t nx_ = 0, ny_ = 0, nz_ = 0, wpp_ = 0;
    std::vector<uint64_t> words_;
};

/// Length of the block of occupied cells that contains cell q (which must be set), bridging gaps
/// of up to `gap_cells` empty cells (paper §5.2, l^V). The walk stops early once the block is
/// `stop_at_cells` long, since the caller only compares it with b_e / c. gap_cells ≤ 63.
uint32_t RunThrough(
    const uint64_t* words, uint32_t nz, uint32_t q, uint32_t gap_cells, uint32_t stop_at_cells);

/// The longest such block anywhere in the pillar (a full scan; for tests and debug output).
uint32_t LongestRun(const uint64_t* words, uint32_t nz, uint32_t gap_cells);

}  // namespace hatch
