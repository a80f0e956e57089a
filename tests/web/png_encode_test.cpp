// The scan view's PNG and base64 encoders: images decoded back with libpng's own reader give the
// pixels that went in (8-bit grey as they are, 1-bit as set / not set), wrong sizes are refused,
// and base64 gives RFC 4648's test vectors (§10).
#include "png_encode.hpp"

#include <gtest/gtest.h>
#include <png.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace hatch::daemon::web {
namespace {

struct Decoded {
    uint32_t width = 0, height = 0;
    std::vector<uint8_t> grey;  // 8 bits a pixel, whatever the file's depth
};

Decoded Decode(const std::string& png) {
    png_image img{};
    img.version = PNG_IMAGE_VERSION;
    Decoded out;
    EXPECT_TRUE(png_image_begin_read_from_memory(&img, png.data(), png.size())) << img.message;
    img.format = PNG_FORMAT_GRAY;
    out.width = img.width;
    out.height = img.height;
    out.grey.resize(PNG_IMAGE_SIZE(img));
    EXPECT_TRUE(png_image_finish_read(&img, nullptr, out.grey.data(), 0, nullptr)) << img.message;
    return out;
}

TEST(PngEncode, AnEightBitImageDecodesToItsPixelsRowsTopFirst) {
    const uint32_t w = 13, h = 7;  // odd sizes: no row padding to hide behind
    std::vector<uint8_t> px(w * h);
    for (uint32_t i = 0; i < px.size(); ++i) {
        px[i] = static_cast<uint8_t>(i * 37 + 11);
    }
    const std::string png = EncodeGrayPng(px, w, h, 8);
    ASSERT_EQ(png.substr(1, 3), "PNG");
    const Decoded d = Decode(png);
    EXPECT_EQ(d.width, w);
    EXPECT_EQ(d.height, h);
    EXPECT_EQ(d.grey, px);
}

TEST(PngEncode, AOneBitImageIsSetWhereTheByteIsNotZero) {
    const uint32_t w = 10, h = 3;  // 10 bits a row: the second byte of each row is partial
    std::vector<uint8_t> px(w * h, 0);
    px[0] = 1;          // (0, 0)
    px[9] = 200;        // (9, 0): the last bit of a partial byte
    px[w + 4] = 255;    // (4, 1)
    px[2 * w + 8] = 7;  // (8, 2)
    const Decoded d = Decode(EncodeGrayPng(px, w, h, 1));
    ASSERT_EQ(d.grey.size(), px.size());
    for (std::size_t i = 0; i < px.size(); ++i) {
        EXPECT_EQ(d.grey[i], px[i] != 0 ? 255 : 0) << "pixel " << i;
    }
}

TEST(PngEncode, ASizeThatDoesNotMatchOrAnOtherDepthIsRefused) {
    const std::vector<uint8_t> px(12, 1);
    EXPECT_THROW((void)EncodeGrayPng(px, 5, 2, 8), std::invalid_argument);
    EXPECT_THROW((void)EncodeGrayPng(px, 0, 0, 8), std::invalid_argument);
    EXPECT_THROW((void)EncodeGrayPng(px, 4, 3, 4), std::invalid_argument);
    EXPECT_NO_THROW((void)EncodeGrayPng(px, 4, 3, 1));
}

TEST(PngEncode, Base64IsRfc4648sTestVectors) {
    EXPECT_EQ(Base64(""), "");
    EXPECT_EQ(Base64("f"), "Zg==");
    EXPECT_EQ(Base64("fo"), "Zm8=");
    EXPECT_EQ(Base64("foo"), "Zm9v");
    EXPECT_EQ(Base64("foob"), "Zm9vYg==");
    EXPECT_EQ(Base64("fooba"), "Zm9vYmE=");
    EXPECT_EQ(Base64("foobar"), "Zm9vYmFy");
    EXPECT_EQ(Base64(std::string("\xff\xfe\x00", 3)), "//4A");  // high bytes, a zero byte
}

}  // namespace
}  // namespace hatch::daemon::web
