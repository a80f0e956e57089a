#include "png_encode.hpp"

#include <png.h>

#include <stdexcept>
#include <vector>

namespace hatch::daemon::web {
namespace {

void AppendToString(png_structp png, png_bytep data, png_size_t length) {
    auto* out = static_cast<std::string*>(png_get_io_ptr(png));
    out->append(reinterpret_cast<const char*>(data), length);
}

void NoFlush(png_structp) {}

}  // namespace

std::string EncodeGrayPng(std::span<const uint8_t> pixels,
                          uint32_t width,
                          uint32_t height,
                          int bit_depth) {
    if (width == 0 || height == 0 || pixels.size() != static_cast<std::size_t>(width) * height) {
        throw std::invalid_argument("png: pixels do not match the size");
    }
    if (bit_depth != 1 && bit_depth != 8) {
        throw std::invalid_argument("png: bit depth must be 1 or 8");
    }
    // Rows packed before libpng sees them, so nothing is allocated between setjmp and the end.
    const std::size_t row_bytes = bit_depth == 8 ? width : (width + 7) / 8;
    std::vector<uint8_t> rows(row_bytes * height, 0);
    for (uint32_t y = 0; y < height; ++y) {
        uint8_t* row = &rows[y * row_bytes];
        const uint8_t* src = &pixels[static_cast<std::size_t>(y) * width];
        if (bit_depth == 8) {
            std::copy(src, src + width, row);
            continue;
        }
        for (uint32_t x = 0; x < width; ++x) {
            if (src[x] != 0) {
                row[x / 8] = static_cast<uint8_t>(row[x / 8] | (0x80U >> (x % 8)));
            }
        }
    }
    std::string out;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (png == nullptr || info == nullptr) {
        png_destroy_write_struct(&png, &info);
        throw std::runtime_error("png: cannot start the encoder");
    }
    // libpng reports errors by longjmp; only png, info and the buffers above live across it.
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        throw std::runtime_error("png: encoding failed");
    }
    png_set_write_fn(png, &out, AppendToString, NoFlush);
    png_set_IHDR(png, info, width, height, bit_depth, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_compression_level(png, 9);
    png_write_info(png, info);
    for (uint32_t y = 0; y < height; ++y) {
        png_write_row(png, &rows[y * row_bytes]);
    }
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return out;
}

std::string Base64(std::string_view bytes) {
    static constexpr char kAlphabet[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    std::size_t i = 0;
    for (; i + 2 < bytes.size(); i += 3) {
        const uint32_t v = (static_cast<uint32_t>(static_cast<uint8_t>(bytes[i])) << 16) |
                           (static_cast<uint32_t>(static_cast<uint8_t>(bytes[i + 1])) << 8) |
                           static_cast<uint8_t>(bytes[i + 2]);
        out += kAlphabet[(v >> 18) & 63U];
        out += kAlphabet[(v >> 12) & 63U];
        out += kAlphabet[(v >> 6) & 63U];
        out += kAlphabet[v & 63U];
    }
    const std::size_t rest = bytes.size() - i;
    if (rest > 0) {
        uint32_t v = static_cast<uint32_t>(static_cast<uint8_t>(bytes[i])) << 16;
        if (rest == 2) {
            v |= static_cast<uint32_t>(static_cast<uint8_t>(bytes[i + 1])) << 8;
        }
        out += kAlphabet[(v >> 18) & 63U];
        out += kAlphabet[(v >> 12) & 63U];
        out += rest == 2 ? kAlphabet[(v >> 6) & 63U] : '=';
        out += '=';
    }
    return out;
}

}  // namespace hatch::daemon::web
