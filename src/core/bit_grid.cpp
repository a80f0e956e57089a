#include "hatch/bit_grid.hpp"

#include <algorithm>
#include <bit>

namespace hatch {

PillarBitGrid::PillarBitGrid(uint32_t nx, uint32_t ny, uint32_t nz)
    : nx_(nx), ny_(ny), nz_(nz), wpp_((nz + 63U) / 64U) {
    words_.assign(pillar_count() * wpp_, 0);
}

void PillarBitGrid::ClearPillar(std::size_t pillar) {
    std::fill_n(words_.begin() + static_cast<std::ptrdiff_t>(pillar * wpp_), wpp_, uint64_t{0});
}

void PillarBitGrid::ClearAll() {
    std::fill(words_.begin(), words_.end(), uint64_t{0});
}

uint32_t PillarBitGrid::TopCell(std::size_t pillar) const {
    const uint64_t* words = Pillar(pillar);
    for (uint32_t k = 0; k < wpp_; ++k) {
        if (words[k] != 0) {
            return 64U * k + static_cast<uint32_t>(std::countr_zero(words[k]));
        }
    }
    return UINT32_MAX;
}

#if defined(__x86_64__) && defined(__ELF__)
#define HATCH_POPCNT_CLONES [[gnu::target_clones("popcnt", "default")]]
#else
#define HATCH_POPCNT_CLONES
#endif

HATCH_POPCNT_CLONES uint32_t CountBits(const uint64_t* words, uint32_t n) {
    uint32_t cells = 0;
    for (uint32_t k = 0; k < n; ++k) {
        cells += static_cast<uint32_t>(std::popcount(words[k]));
    }
    return cells;
}

std::size_t PillarBitGrid::BytesFor(uint32_t nx, uint32_t ny, uint32_t nz) {
    return static_cast<std::size_t>(nx) * ny * ((nz + 63U) / 64U) * sizeof(uint64_t);
}

namespace {

// Bits [a, a + len) of a pillar as one word, len in 1..64; the range must lie inside the pillar.
uint64_t ExtractBits(const uint64_t* w, uint32_t a, uint32_t len) {
    const uint32_t wi = a >> 6;
    const uint32_t b = a & 63U;
    uint64_t v = w[wi] >> b;
    if (b + len > 64U) {
        v |= w[wi + 1] << (64U - b);
    }
    return len == 64U ? v : v & ((uint64_t{1} << len) - 1U);
}

}  // namespace

uint32_t RunThrough(
    const uint64_t* words, uint32_t nz, uint32_t q, uint32_t gap_cells, uint32_t stop_at_cells) {
    // Each step jumps to the nearest occupied cell within gap_cells + 1 of the block's end, so
    // the loop runs at most once per occupied cell of the block, and never past stop_at_cells.
    const uint32_t reach = gap_cells + 1U;
    uint32_t lo = q;
    uint32_t hi = q;
    while (hi - lo + 1U < stop_at_cells && lo > 0) {
        const uint32_t start = lo >= reach ? lo - reach : 0U;
        const uint64_t below = ExtractBits(words, start, lo - start);
        if (below == 0) {
            break;
        }
        lo = start + 63U - static_cast<uint32_t>(std::countl_zero(below));
    }
    while (hi - lo + 1U < stop_at_cells && hi + 1U < nz) {
        const uint32_t len = std::min(reach, nz - 1U - hi);
        const uint64_t above = ExtractBits(words, hi + 1U, len);
        if (above == 0) {
            break;
        }
        hi = hi + 1U + static_cast<uint32_t>(std::countr_zero(above));
    }
    return hi - lo + 1U;
}

uint32_t LongestRun(const uint64_t* words, uint32_t nz, uint32_t gap_cells) {
    uint32_t best = 0;
    bool in_block = false;
    uint32_t block_start = 0;
    uint32_t last_set = 0;
    for (uint32_t q = 0; q < nz; ++q) {
        if (((words[q >> 6] >> (q & 63U)) & 1U) == 0) {
            continue;
        }
        if (!in_block || q - last_set - 1U > gap_cells) {
            in_block = true;
            block_start = q;
        }
        last_set = q;
        best = std::max(best, last_set - block_start + 1U);
    }
    return best;
}

}  // namespace hatch
