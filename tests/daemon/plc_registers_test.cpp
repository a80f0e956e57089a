// The PLC's register block (plc_registers), pure: word orders, a cycle object into both blocks
// with every corner in its fixed slot by edge pair, missing values marked, and docs/plc.md's map
// and gateway example as this build has them.
#include "plc_registers.hpp"

#include "plc_sample_cycle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

namespace hatch::daemon {
namespace {

using ::hatch::test::SampleCycle;
using nlohmann::json;
namespace p = plc;

TEST(PlcRegisters, FloatAndIntWordOrdersAreTheTextbookLayouts) {
    p::RegisterImage img;
    p::PutFloat(img, 0, 123456.0F, p::WordOrder::kBig);
    EXPECT_EQ(img.words[0], 0x47F1);
    EXPECT_EQ(img.words[1], 0x2000);
    p::PutFloat(img, 2, 123456.0F, p::WordOrder::kLittle);
    EXPECT_EQ(img.words[2], 0x2000);
    EXPECT_EQ(img.words[3], 0x47F1);
    EXPECT_EQ(p::GetFloat(img, 2, p::WordOrder::kLittle), 123456.0F);
    p::Put32(img, 4, static_cast<uint32_t>(-2), p::WordOrder::kBig);
    EXPECT_EQ(img.words[4], 0xFFFF);
    EXPECT_EQ(img.words[5], 0xFFFE);
}

TEST(PlcRegisters, ACycleFillsBothBlocksWithCornersInTheirSlots) {
    for (const p::WordOrder o : {p::WordOrder::kBig, p::WordOrder::kLittle}) {
        p::RegisterImage img;
        p::EncodeCycle(SampleCycle(42, true), 77, o, img);
        EXPECT_EQ(p::Get32(img, p::kISeq, o), 42U);
        EXPECT_EQ(p::Get32(img, p::kISeqEnd, o), 42U);
        EXPECT_EQ(p::Get32(img, p::kHeaderSeq, o), 42U);
        EXPECT_EQ(p::Get32(img, p::kIRunId, o), 77U);
        EXPECT_EQ(p::Get32(img, p::kIScanEndS, o), 1766000000U);
        EXPECT_EQ(img.words[p::kIScanEndMs], 250);
        EXPECT_EQ(img.words[p::kIValid], 1);
        EXPECT_EQ(img.words[p::kISource], 1);
        EXPECT_EQ(img.words[p::kIWallState + 0], 1);  // x_min seen
        EXPECT_EQ(img.words[p::kIWallState + 1], 2);  // x_max carried
        EXPECT_EQ(img.words[p::kIWallState + 2], 3);  // y_min inferred
        // Slot 0 is x_min/y_min whatever the cycle's order: the cycle's second corner.
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kICornersP, o)), -10000);
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kICornersP + 2, o)), -5000);
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kICornersW + 4, o)), 110000);  // x_max
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kICornerSigma, o)), 1000);     // µm
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kICornerSigma + 2, o)), 4000);
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kISize, o)), 20000);
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kISizeSigma, o)), 2500);
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kIYaw, o)), -1250);
        EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kIAgeMs, o)), 4500);
        EXPECT_FLOAT_EQ(p::GetFloat(img, p::kFCornersW + 4, o), 110.0F);
        EXPECT_FLOAT_EQ(p::GetFloat(img, p::kFCornerSigma, o), 0.001F);
        EXPECT_EQ(img.words[p::kIFlags], p::kHasCornersP | p::kHasCornersW | p::kHasSafeP |
                                             p::kHasSafeW | p::kScanFound | p::kScanEvaluated);
    }
}

TEST(PlcRegisters, MissingValuesAreMarkedNeverZero) {
    p::RegisterImage img;
    p::EncodeCycle(SampleCycle(5, false), 1, p::WordOrder::kBig, img);
    EXPECT_EQ(img.words[p::kIFlags] & (p::kHasCornersW | p::kHasSafeW), 0);
    EXPECT_EQ(static_cast<int32_t>(p::Get32(img, p::kICornersW, p::WordOrder::kBig)),
              p::kMissingInt);
    EXPECT_TRUE(std::isnan(p::GetFloat(img, p::kFCornersW, p::WordOrder::kBig)));
    // A cycle without an answer at all, or not even an object: every value missing, not valid.
    for (const json& empty : {json::object(), json("junk"), json{{"result", 5}}}) {
        p::RegisterImage e;
        p::EncodeCycle(empty, 9, p::WordOrder::kBig, e);
        EXPECT_EQ(e.words[p::kIValid], 0);
        EXPECT_EQ(e.words[p::kIFlags], 0);
        EXPECT_EQ(static_cast<int32_t>(p::Get32(e, p::kICornersP, p::WordOrder::kBig)),
                  p::kMissingInt);
        EXPECT_EQ(p::Get32(e, p::kIRunId, p::WordOrder::kBig), 9U);
    }
    // Every block fits one request.
    EXPECT_LE(p::kIntBlockLength, 125);
    EXPECT_LE(p::kFloatBlockLength, 125);
    EXPECT_EQ(p::kISeqEnd + 2, p::kIntBlock + p::kIntBlockLength);
    EXPECT_EQ(p::kFSeqEnd + 2, p::kFloatBlock + p::kFloatBlockLength);
}

// docs/plc.md carries the gateway example verbatim (the file the live test runs) and the map's
// numbers as this build has them.
TEST(PlcDocs, TheDocumentedGatewayIsTheTestedFileAndTheMapMatches) {
    auto slurp = [](const std::string& path) {
        std::ifstream in(path);
        std::stringstream ss;
        ss << in.rdbuf();
        return ss.str();
    };
    const std::string doc = slurp(std::string(HATCH_SOURCE_DIR) + "/docs/plc.md");
    const std::string gateway =
        slurp(std::string(HATCH_SOURCE_DIR) + "/tools/hatchctl/plc-gateway.py");
    ASSERT_FALSE(gateway.empty());
    EXPECT_NE(doc.find("```python\n" + gateway + "```"), std::string::npos)
        << "docs/plc.md's Python block differs from tools/hatchctl/plc-gateway.py";
    EXPECT_NE(doc.find("## The register map (map version " + std::to_string(p::kMapVersion) + ")"),
              std::string::npos);
    EXPECT_NE(doc.find("### Result block, integers, 16–119 (read-only): one FC03 request of " +
                       std::to_string(p::kIntBlockLength) + " registers"),
              std::string::npos);
    EXPECT_NE(doc.find("### Result block, float32, 128–219 (read-only): one FC03 request of " +
                       std::to_string(p::kFloatBlockLength) + " registers"),
              std::string::npos);
    for (const uint16_t a : {p::kICornersW, p::kICornersP, p::kICornersSafeW, p::kICornersSafeP}) {
        EXPECT_NE(doc.find("| " + std::to_string(a) + "–" + std::to_string(a + 15) + " | 8 × i32"),
                  std::string::npos)
            << a;
    }
    EXPECT_NE(doc.find("| " + std::to_string(p::kCommand) + " | u16 | command |"),
              std::string::npos);
}

}  // namespace
}  // namespace hatch::daemon
