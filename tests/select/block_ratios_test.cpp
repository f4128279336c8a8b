#include "lib/select/block_ratios.h"

#include <gtest/gtest.h>

#include "format/error.h"
#include "lib/select/range_spec.h"

namespace octvol {
namespace {

TEST(BlockRatios, PaperDefaultIsEquationOne) {
  BlockRatios b = BlockRatios::paperDefault();
  EXPECT_EQ(b.minLog2(), 2);
  EXPECT_EQ(b.maxLog2(), 5);
  EXPECT_FLOAT_EQ(b.r[5], 0.4f);
  EXPECT_FLOAT_EQ(b.r[4], 0.5f);
  EXPECT_FLOAT_EQ(b.r[3], 0.6f);
  EXPECT_FLOAT_EQ(b.r[2], 1.0f);
  EXPECT_EQ(b.r[6], 0.0f);
  EXPECT_NO_THROW(b.validate());
  EXPECT_EQ(b.toString(), "32:0.4,16:0.5,8:0.6,4:1");
}

TEST(BlockRatios, ParsesAndRoundTrips) {
  BlockRatios b = BlockRatios::parse("64:0.1,32:0.2,16:0.5,8:1");
  EXPECT_EQ(b.minLog2(), 3);
  EXPECT_EQ(b.maxLog2(), 6);
  EXPECT_EQ(BlockRatios::parse(b.toString()).r, b.r);
}

TEST(BlockRatios, RejectsWhatBreaksTheRule) {
  EXPECT_THROW(BlockRatios::parse("32:0.7,16:0.5,4:1"), UsageError);  // gap at 8
  EXPECT_THROW(BlockRatios::parse("32:0.7,16:0.5,8:1"), UsageError);  // coarser more lenient
  EXPECT_THROW(BlockRatios::parse("32:0.4,16:0.5,8:0.6,4:0.9"), UsageError);  // smallest < 1
  EXPECT_THROW(BlockRatios::parse("24:0.5,8:1"), UsageError);                 // not a power of two
  EXPECT_THROW(BlockRatios::parse("128:0.1,64:1"), UsageError);               // beyond 64
  EXPECT_THROW(BlockRatios::parse("8:1.5"), UsageError);                      // ratio beyond 1
  EXPECT_THROW(BlockRatios::parse("8"), UsageError);
  EXPECT_THROW(BlockRatios::parse("8:1,8:1"), UsageError);
  EXPECT_THROW(BlockRatios::parse(""), UsageError);
}

TEST(RangeSpec, ParsesNamedAndUnnamed) {
  RangeSpec r = parseRangeSpec("bone=300:3000");
  EXPECT_EQ(r.name, "bone");
  EXPECT_EQ(r.lo, 300);
  EXPECT_EQ(r.hi, 3000);
  RangeSpec u = parseRangeSpec("-200:1.5");
  EXPECT_EQ(u.name, "-200-1.5");
  EXPECT_EQ(u.lo, -200);
  EXPECT_THROW(parseRangeSpec("5:1"), UsageError);
  EXPECT_THROW(parseRangeSpec("a=b:c"), UsageError);
  EXPECT_THROW(parseRangeSpec("1-2"), UsageError);
  EXPECT_THROW(parseRangeSpec("=1:2"), UsageError);
  EXPECT_THROW(parseRangeSpec("bad name=1:2"), UsageError);
  EXPECT_THROW(parseRangeSpec(std::string(40, 'n') + "=1:2"), UsageError);
}

}  // namespace
}  // namespace octvol
