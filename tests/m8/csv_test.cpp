// `hatchd decode` rows: codec_test's hand-made packet as CSV text.
#include "hatch/m8/csv.hpp"

#include <gtest/gtest.h>

#include <sstream>

#include "test_packets.hpp"

namespace hatch::m8 {
namespace {

TEST(M8Csv, WorkedExampleRows) {
    DecodedPacket d;
    ASSERT_EQ(DecodePacket(testing::Encode(testing::WorkedExampleSpec()), {}, d), Reject::kNone);
    for (auto& f : d.firings)
        f.host_time_ns = f.sensor_time_ns - 1'699'999'990'000'000'000LL;
    PointProjector proj;
    std::string out;
    PointCounters c;
    EXPECT_EQ(AppendDecodeCsv(d, proj, out, c), 3u);
    const int64_t t0 = 1'700'000'000'123'456'000LL - 49 * 18578;
    std::ostringstream want;
    want << t0 - 1'699'999'990'000'000'000LL << ','
         << t0
         // z = 5·sin(−0.318505) = −1.5657355: fixed-6 rounding gives …36 (not −1.565735)
         << ",1300,0,0,5.00000,100,3.357713,3.357713,-1.565736\n"
         << t0 - 1'699'999'990'000'000'000LL << ',' << t0
         << ",1300,6,0,10.00000,200,7.071068,7.071068,0.000000\n"
         << t0 - 1'699'999'990'000'000'000LL << ',' << t0
         << ",1300,7,0,2.50000,255,1.765016,1.765016,0.139423\n";
    EXPECT_EQ(out, want.str());
    EXPECT_EQ(std::count(DecodeCsvHeader().begin(), DecodeCsvHeader().end(), ','), 9);
}

TEST(M8Csv, EmptyPacketAppendsNothing) {
    DecodedPacket d;
    ASSERT_EQ(DecodePacket(testing::Encode(PacketSpec{}), {}, d), Reject::kNone);
    std::string out = "keep";
    PointCounters c;
    EXPECT_EQ(AppendDecodeCsv(d, PointProjector{}, out, c), 0u);
    EXPECT_EQ(out, "keep");
    EXPECT_EQ(c.invalid, 400u);
}

}  // namespace
}  // namespace hatch::m8
