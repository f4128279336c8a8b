// Wide input (int32, uint32, float64): stored in the narrowest type that holds every
// value exactly, refused naming --convert when none does, converted when asked.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"

namespace octvol {
namespace {

// A 3 x 2 x 5 volume of `values` (cycled) delivered as the wide type W; counts how
// often it is opened (each pass opens it anew).
template <class W>
class WideMemory final : public VolumeSource {
 public:
  static inline int slabsRead = 0;  // by every instance: a scan reads slabs
  WideMemory(std::vector<W> values, WideType wide) : values_(std::move(values)) {
    info_.dims = {3, 2, 5};
    info_.wide = wide;
    info_.description = "wide test volume";
  }
  const VolumeInfo& info() const override { return info_; }
  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    ++slabsRead;
    W* out = static_cast<W*>(dst);
    const size_t slice = size_t(info_.dims.x) * info_.dims.y;
    for (size_t i = 0; i < nz * slice; ++i) out[i] = values_[(z0 * slice + i) % values_.size()];
  }

 private:
  std::vector<W> values_;
  VolumeInfo info_;
};

template <class W>
std::unique_ptr<VolumeSource> stored(const std::vector<W>& values, WideType wide,
                                     std::optional<VoxelType> convert = {}, int* opens = nullptr) {
  return storeWide(
      [=] {
        if (opens) ++*opens;
        return std::make_unique<WideMemory<W>>(values, wide);
      },
      convert);
}

template <class T>
std::vector<T> allVoxels(VolumeSource& s) {
  std::vector<T> out(s.info().voxelCount());
  s.readSlab(0, s.info().dims.z, out.data());
  return out;
}

TEST(WideSource, IntegersGoToTheNarrowestTypeThatHoldsThem) {
  struct Case {
    std::vector<int32_t> values;
    VoxelType want;
  };
  const Case cases[] = {{{0, 17, 255}, VoxelType::kUInt8},
                        {{0, 256, 65535}, VoxelType::kUInt16},
                        {{-1024, 0, 3071}, VoxelType::kInt16},
                        {{-100000, 5, 16777216}, VoxelType::kFloat32}};
  for (const Case& c : cases) {
    auto s = stored(c.values, WideType::kInt32);
    ASSERT_EQ(s->info().wide, WideType::kNone);
    EXPECT_EQ(s->info().type, c.want) << format::voxelTypeName(c.want);
    EXPECT_NE(s->info().description.find("without loss"), std::string::npos)
        << s->info().description;
    format::withVoxelType(s->info().type, [&](auto t) {
      using T = decltype(t);
      const std::vector<T> got = allVoxels<T>(*s);
      for (size_t i = 0; i < got.size(); ++i)
        ASSERT_EQ(double(got[i]), double(c.values[i % c.values.size()])) << i;
    });
  }
}

TEST(WideSource, IntegersBeyondFloatPrecisionAreRefusedNamingConvert) {
  try {
    stored(std::vector<uint32_t>{1, 16777217}, WideType::kUInt32);
    FAIL() << "16777217 cannot be stored exactly, yet was accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("--convert float32"), std::string::npos) << m;
    EXPECT_NE(m.find("16777217"), std::string::npos) << m;
  }
}

TEST(WideSource, Float64GoesToFloat32OnlyWhenEveryValueRoundTrips) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto s = stored(std::vector<double>{0.5, -3.25, 1e30f, nan}, WideType::kFloat64);
  EXPECT_EQ(s->info().type, VoxelType::kFloat32);
  const std::vector<float> got = allVoxels<float>(*s);
  EXPECT_EQ(got[0], 0.5f);
  EXPECT_EQ(got[1], -3.25f);
  EXPECT_EQ(got[2], 1e30f);
  EXPECT_TRUE(std::isnan(got[3]));
  // Whole numbers in range of an integer type go there instead.
  EXPECT_EQ(stored(std::vector<double>{0, 200, 3}, WideType::kFloat64)->info().type,
            VoxelType::kUInt8);
  EXPECT_EQ(stored(std::vector<double>{-2, 2}, WideType::kFloat64)->info().type, VoxelType::kInt16);
  EXPECT_THROW(stored(std::vector<double>{0.1}, WideType::kFloat64), InputError);
}

TEST(WideSource, ConvertStoresWhatItIsAskedAndRefusesWhatAnIntegerTypeCannotHold) {
  auto s = stored(std::vector<double>{0.1, 2.0}, WideType::kFloat64, VoxelType::kFloat32);
  EXPECT_EQ(s->info().type, VoxelType::kFloat32);
  EXPECT_EQ(allVoxels<float>(*s)[0], 0.1f);
  auto u = stored(std::vector<int32_t>{3, 300}, WideType::kInt32, VoxelType::kUInt8);
  std::vector<uint8_t> out(u->info().voxelCount());
  EXPECT_THROW(u->readSlab(0, u->info().dims.z, out.data()), InputError);
}

TEST(WideSource, TheInputIsScannedOnceThenReadAgain) {
  int opens = 0;
  WideMemory<int32_t>::slabsRead = 0;
  auto s = stored(std::vector<int32_t>{1, 2}, WideType::kInt32, std::nullopt, &opens);
  EXPECT_EQ(opens, 2);  // the scan, then the source the build reads
  EXPECT_GE(WideMemory<int32_t>::slabsRead, 1);
  allVoxels<uint8_t>(*s);
  EXPECT_EQ(opens, 2);
  // --convert: opened to see that it is wide, then for the build; no slab is scanned.
  opens = 0;
  WideMemory<int32_t>::slabsRead = 0;
  stored(std::vector<int32_t>{1, 2}, WideType::kInt32, VoxelType::kInt16, &opens);
  EXPECT_EQ(opens, 2);
  EXPECT_EQ(WideMemory<int32_t>::slabsRead, 0);
}

TEST(WideSource, ConvertIsRefusedForInputThatIsNotWide) {
  EXPECT_THROW(storeWide(
                   [] {
                     auto s = std::make_unique<WideMemory<int32_t>>(std::vector<int32_t>{1},
                                                                    WideType::kNone);
                     return s;
                   },
                   VoxelType::kFloat32),
               UsageError);
}

}  // namespace
}  // namespace octvol
