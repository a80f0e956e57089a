// Small grey PNG images in memory, and base64, for the scan view's rasters: a browser draws a
// data: URL directly, and deflate makes sparse wall images a few kilobytes.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace hatch::daemon::web {

/// A greyscale PNG, rows top first. bit_depth 8 (one byte a pixel) or 1 (a pixel is set when
/// its byte is non-zero). @throw std::invalid_argument on a size mismatch, std::runtime_error
/// when libpng fails.
std::string EncodeGrayPng(std::span<const uint8_t> pixels,
                          uint32_t width,
                          uint32_t height,
                          int bit_depth);

/// RFC 4648 base64 with padding.
std::string Base64(std::string_view bytes);

}  // namespace hatch::daemon::web
