// The zstd HDF5 filter (id 32015): in-process registration, round trips through
// HDF5, chunks written directly as frames from other encoders, corrupt chunks,
// and h5dump reading our files through the built plugin module.
#include "format/zstd_filter.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <zstd.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace {

using octvol::test::TempDir;

// Closes an HDF5 id at scope end, whatever its kind.
struct Hid {
  hid_t id = H5I_INVALID_HID;
  Hid() = default;
  explicit Hid(hid_t v) : id(v) {}
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  ~Hid() {
    if (id >= 0) closeId(id);
  }
  static void closeId(hid_t v) {
    switch (H5Iget_type(v)) {
      case H5I_FILE:
        H5Fclose(v);
        break;
      case H5I_DATASET:
        H5Dclose(v);
        break;
      case H5I_DATASPACE:
        H5Sclose(v);
        break;
      case H5I_GENPROP_LST:
        H5Pclose(v);
        break;
      default:
        H5Idec_ref(v);
        break;
    }
  }
  operator hid_t() const { return id; }
  bool ok() const { return id >= 0; }
};

using Dims = std::array<hsize_t, 3>;

size_t volume(const Dims& d) { return size_t(d[0] * d[1] * d[2]); }

// Half structured (smooth gradients, constant slabs: compresses well), half
// random (does not), so both raw and compressed zstd blocks occur.
std::vector<uint8_t> testData(const Dims& d, uint64_t seed) {
  std::vector<uint8_t> v = octvol::test::randomBytes(volume(d), seed);
  for (hsize_t z = 0; z < d[0] / 2; ++z)
    for (hsize_t y = 0; y < d[1]; ++y)
      for (hsize_t x = 0; x < d[2]; ++x) {
        size_t i = size_t((z * d[1] + y) * d[2] + x);
        v[i] = (z % 8 < 4) ? uint8_t((x + 2 * y + 3 * z) & 0xFF) : uint8_t(z * 17);
      }
  return v;
}

// A chunked uint8 3D dataset "/data" using filter 32015; `cd` are its cd_values.
hid_t createDataset(hid_t file, const Dims& dims, const Dims& chunk,
                    const std::vector<unsigned>& cd, const char* name = "data") {
  Hid space(H5Screate_simple(3, dims.data(), nullptr));
  Hid dcpl(H5Pcreate(H5P_DATASET_CREATE));
  if (!space.ok() || !dcpl.ok()) return H5I_INVALID_HID;
  if (H5Pset_chunk(dcpl, 3, chunk.data()) < 0) return H5I_INVALID_HID;
  if (H5Pset_filter(dcpl, OCTVOL_H5Z_FILTER_ZSTD, H5Z_FLAG_MANDATORY, cd.size(),
                    cd.empty() ? nullptr : cd.data()) < 0)
    return H5I_INVALID_HID;
  return H5Dcreate2(file, name, H5T_NATIVE_UINT8, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
}

std::vector<uint8_t> zstdFrame(const void* src, size_t n, int level, bool contentSize) {
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, level);
  ZSTD_CCtx_setParameter(cctx, ZSTD_c_contentSizeFlag, contentSize ? 1 : 0);
  std::vector<uint8_t> out(ZSTD_compressBound(n));
  size_t r = ZSTD_compress2(cctx, out.data(), out.size(), src, n);
  ZSTD_freeCCtx(cctx);
  if (ZSTD_isError(r)) return {};
  out.resize(r);
  return out;
}

class ZstdFilter : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(octvol_register_zstd_filter(), 0); }
  TempDir dir_;
};

// Writes `data` through the filter with cd_values `cd`, reads it back through HDF5.
void roundTrip(const std::string& path, const Dims& dims, const Dims& chunk,
               const std::vector<unsigned>& cd, const std::vector<uint8_t>& data) {
  {
    Hid file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_TRUE(file.ok());
    Hid dset(createDataset(file, dims, chunk, cd));
    ASSERT_TRUE(dset.ok());
    ASSERT_GE(H5Dwrite(dset, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0);
  }
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  ASSERT_TRUE(file.ok());
  Hid dset(H5Dopen2(file, "/data", H5P_DEFAULT));
  ASSERT_TRUE(dset.ok());

  // The dataset records filter 32015 with the cd_values given.
  Hid dcpl(H5Dget_create_plist(dset));
  unsigned flags = 0;
  size_t nelmts = 4;
  std::array<unsigned, 4> values{};
  std::array<char, 128> name{};
  ASSERT_GE(H5Pget_filter_by_id2(dcpl, OCTVOL_H5Z_FILTER_ZSTD, &flags, &nelmts, values.data(),
                                 name.size(), name.data(), nullptr),
            0);
  ASSERT_EQ(nelmts, cd.size());
  for (size_t i = 0; i < cd.size(); ++i) EXPECT_EQ(values[i], cd[i]);

  std::vector<uint8_t> back(data.size(), 0xAA);
  ASSERT_GE(H5Dread(dset, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, back.data()), 0);
  EXPECT_TRUE(back == data) << "level cd_values size " << cd.size();
}

TEST_F(ZstdFilter, RegistersOnceAndIsAvailable) {
  EXPECT_EQ(octvol_register_zstd_filter(), 0);  // again: already there, still fine
  EXPECT_GT(H5Zfilter_avail(OCTVOL_H5Z_FILTER_ZSTD), 0);
  unsigned config = 0;
  ASSERT_GE(H5Zget_filter_info(OCTVOL_H5Z_FILTER_ZSTD, &config), 0);
  EXPECT_TRUE(config & H5Z_FILTER_CONFIG_ENCODE_ENABLED);
  EXPECT_TRUE(config & H5Z_FILTER_CONFIG_DECODE_ENABLED);
  EXPECT_EQ(octvol_zstd_filter_class.version, H5Z_CLASS_T_VERS);
  EXPECT_EQ(octvol_zstd_filter_class.id, H5Z_filter_t(32015));
  EXPECT_NE(octvol_zstd_filter_class.filter, nullptr);
}

TEST_F(ZstdFilter, RoundTripsThroughHdf5AtSeveralLevels) {
  // Chunks of 256 KiB span several zstd blocks; the extents leave partial edge chunks.
  const Dims dims{80, 72, 100}, chunk{64, 64, 64};
  const std::vector<uint8_t> data = testData(dims, 42);
  const std::vector<std::vector<unsigned>> levels = {
      {},                             // no cd_values: default level 3
      {1}, {3}, {9}, {unsigned(-5)},  // negative "fast" level, stored as unsigned
      {0},                            // zstd's "default"
  };
  for (size_t i = 0; i < levels.size(); ++i) {
    SCOPED_TRACE("levels[" + std::to_string(i) + "]");
    roundTrip(dir_.file("rt" + std::to_string(i) + ".h5"), dims, chunk, levels[i], data);
  }
}

TEST_F(ZstdFilter, ClampsOutOfRangeLevels) {
  const Dims dims{16, 16, 16}, chunk{8, 8, 8};
  const std::vector<uint8_t> data = testData(dims, 7);
  roundTrip(dir_.file("hi.h5"), dims, chunk, {1000}, data);                 // > ZSTD_maxCLevel
  roundTrip(dir_.file("lo.h5"), dims, chunk, {unsigned(INT32_MIN)}, data);  // < ZSTD_minCLevel
}

TEST_F(ZstdFilter, CompressesAndWritesOneFrameWithContentSize) {
  const Dims dims{64, 64, 64}, chunk{32, 64, 64};  // chunk 0: structured, chunk 1: random
  const std::vector<uint8_t> data = testData(dims, 3);
  const std::string path = dir_.file("frames.h5");
  {
    Hid file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    Hid dset(createDataset(file, dims, chunk, {5}));
    ASSERT_TRUE(dset.ok());
    ASSERT_GE(H5Dwrite(dset, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0);
    // The structured half compresses; the random half costs a few bytes at most.
    hsize_t stored = H5Dget_storage_size(dset);
    EXPECT_LT(stored, volume(dims) * 3 / 4);
  }
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  Hid dset(H5Dopen2(file, "/data", H5P_DEFAULT));
  ASSERT_TRUE(dset.ok());
  const size_t chunkBytes = volume(chunk);
  for (hsize_t c = 0; c < 2; ++c) {
    const Dims offset{c * 32, 0, 0};
    hsize_t size = 0;
    ASSERT_GE(H5Dget_chunk_storage_size(dset, offset.data(), &size), 0);
    std::vector<uint8_t> raw(size);
    uint32_t mask = 0xFFFFFFFF;
    ASSERT_GE(H5Dread_chunk(dset, H5P_DEFAULT, offset.data(), &mask, raw.data()), 0);
    EXPECT_EQ(mask, 0u);  // the filter was applied
    // A plain zstd frame, its content size recorded: any zstd decoder reads it.
    EXPECT_EQ(ZSTD_findFrameCompressedSize(raw.data(), raw.size()), raw.size());
    ASSERT_EQ(ZSTD_getFrameContentSize(raw.data(), raw.size()), chunkBytes);
    std::vector<uint8_t> plain(chunkBytes);
    ASSERT_EQ(ZSTD_decompress(plain.data(), plain.size(), raw.data(), raw.size()), chunkBytes);
    EXPECT_EQ(0, std::memcmp(plain.data(), data.data() + c * chunkBytes, chunkBytes));
  }
}

TEST_F(ZstdFilter, ReadsChunksWrittenDirectlyAsZstdFrames) {
  const Dims dims{4 * 32, 32, 32}, chunk{32, 32, 32};
  const std::vector<uint8_t> data = testData(dims, 11);
  const size_t chunkBytes = volume(chunk);
  const uint8_t* c0 = data.data();
  const uint8_t* c1 = c0 + chunkBytes;
  const uint8_t* c2 = c1 + chunkBytes;
  const uint8_t* c3 = c2 + chunkBytes;

  // Chunk 0: ZSTD_compress (content size recorded), the common writer's output.
  std::vector<uint8_t> f0(ZSTD_compressBound(chunkBytes));
  size_t n0 = ZSTD_compress(f0.data(), f0.size(), c0, chunkBytes, 3);
  ASSERT_FALSE(ZSTD_isError(n0));
  f0.resize(n0);
  // Chunk 1: a frame that does not record its content size (streamed encoders).
  std::vector<uint8_t> f1 = zstdFrame(c1, chunkBytes, 1, false);
  ASSERT_EQ(ZSTD_getFrameContentSize(f1.data(), f1.size()), ZSTD_CONTENTSIZE_UNKNOWN);
  // Chunk 2: two frames back to back, each with its own size.
  std::vector<uint8_t> f2 = zstdFrame(c2, chunkBytes / 4, 3, true);
  std::vector<uint8_t> f2b = zstdFrame(c2 + chunkBytes / 4, chunkBytes - chunkBytes / 4, 3, true);
  f2.insert(f2.end(), f2b.begin(), f2b.end());
  // Chunk 3: a high level, incompressible-ish data with a long window.
  std::vector<uint8_t> f3 = zstdFrame(c3, chunkBytes, 19, true);
  ASSERT_FALSE(f0.empty() || f1.empty() || f2.empty() || f3.empty());

  const std::string path = dir_.file("direct.h5");
  {
    Hid file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    Hid dset(createDataset(file, dims, chunk, {3}));
    ASSERT_TRUE(dset.ok());
    const std::vector<uint8_t>* frames[] = {&f0, &f1, &f2, &f3};
    for (hsize_t c = 0; c < 4; ++c) {
      const Dims offset{c * 32, 0, 0};
      ASSERT_GE(
          H5Dwrite_chunk(dset, H5P_DEFAULT, 0, offset.data(), frames[c]->size(), frames[c]->data()),
          0);
    }
  }
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  Hid dset(H5Dopen2(file, "/data", H5P_DEFAULT));
  ASSERT_TRUE(dset.ok());
  std::vector<uint8_t> back(data.size());
  ASSERT_GE(H5Dread(dset, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, back.data()), 0);
  for (size_t c = 0; c < 4; ++c)
    EXPECT_EQ(0,
              std::memcmp(back.data() + c * chunkBytes, data.data() + c * chunkBytes, chunkBytes))
        << "chunk " << c;
}

TEST_F(ZstdFilter, GrowsTheOutputForUnsizedFramesThatExpandALot) {
  // 1 MiB chunk, compressible a thousandfold, in a frame without its size: the
  // decoder starts from a small guess and has to grow several times.
  const Dims dims{64, 128, 128}, chunk{64, 128, 128};
  std::vector<uint8_t> data(volume(dims));
  for (size_t i = 0; i < data.size(); ++i) data[i] = uint8_t((i >> 14) * 7);
  std::vector<uint8_t> frame = zstdFrame(data.data(), data.size(), 3, false);
  ASSERT_FALSE(frame.empty());
  ASSERT_EQ(ZSTD_getFrameContentSize(frame.data(), frame.size()), ZSTD_CONTENTSIZE_UNKNOWN);
  ASSERT_LT(frame.size() * 4 * 4, data.size());

  const std::string path = dir_.file("grow.h5");
  {
    Hid file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    Hid dset(createDataset(file, dims, chunk, {3}));
    ASSERT_TRUE(dset.ok());
    const Dims offset{0, 0, 0};
    ASSERT_GE(H5Dwrite_chunk(dset, H5P_DEFAULT, 0, offset.data(), frame.size(), frame.data()), 0);
  }
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  Hid dset(H5Dopen2(file, "/data", H5P_DEFAULT));
  ASSERT_TRUE(dset.ok());
  std::vector<uint8_t> back(data.size());
  ASSERT_GE(H5Dread(dset, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, back.data()), 0);
  EXPECT_TRUE(back == data);
}

TEST_F(ZstdFilter, CorruptChunksFailTheReadWithoutCrashing) {
  const Dims dims{16, 16, 16}, chunk{16, 16, 16};
  const std::vector<uint8_t> data = testData(dims, 5);
  const size_t chunkBytes = volume(chunk);
  const std::vector<uint8_t> good = zstdFrame(data.data(), chunkBytes, 3, true);
  ASSERT_GT(good.size(), 16u);

  std::vector<std::pair<std::string, std::vector<uint8_t>>> cases;
  cases.emplace_back("garbage", octvol::test::randomBytes(500, 99));
  cases.emplace_back("one byte", std::vector<uint8_t>{0x28});
  cases.emplace_back("truncated",
                     std::vector<uint8_t>(good.begin(), good.begin() + good.size() / 2));
  {
    std::vector<uint8_t> flipped = good;  // header intact, payload damaged
    for (size_t i = 12; i < flipped.size(); i += 3) flipped[i] ^= 0x5A;
    cases.emplace_back("flipped payload", flipped);
  }
  {
    std::vector<uint8_t> trailing = good;  // a valid frame, then junk
    trailing.insert(trailing.end(), {1, 2, 3, 4, 5, 6, 7, 8});
    cases.emplace_back("trailing junk", trailing);
  }
  // Hostile headers: a few bytes that claim 3 GiB, or more than any chunk (5 GiB).
  for (unsigned long long claim : {3ull << 30, 5ull << 30}) {
    ZSTD_CCtx* cctx = ZSTD_createCCtx();
    ZSTD_CCtx_setPledgedSrcSize(cctx, claim);
    std::vector<uint8_t> big(64);
    ZSTD_outBuffer out{big.data(), big.size(), 0};
    ZSTD_inBuffer in{"abc", 3, 0};
    ZSTD_compressStream2(cctx, &out, &in, ZSTD_e_flush);  // header + one block, not ended
    ZSTD_freeCCtx(cctx);
    big.resize(out.pos);
    ASSERT_EQ(ZSTD_getFrameContentSize(big.data(), big.size()), claim);
    cases.emplace_back("claims " + std::to_string(claim >> 30) + " GiB", big);
  }
  {
    // Size not recorded and the frame never ends: the streaming path must stop.
    std::vector<uint8_t> f = zstdFrame(data.data(), chunkBytes, 3, false);
    f.resize(f.size() - 4);
    cases.emplace_back("unsized truncated", f);
  }

  for (const auto& [label, bytes] : cases) {
    SCOPED_TRACE(label);
    const std::string path = dir_.file("corrupt.h5");
    {
      Hid file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
      Hid dset(createDataset(file, dims, chunk, {3}));
      ASSERT_TRUE(dset.ok());
      const Dims offset{0, 0, 0};
      ASSERT_GE(H5Dwrite_chunk(dset, H5P_DEFAULT, 0, offset.data(), bytes.size(), bytes.data()), 0);
    }
    Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    Hid dset(H5Dopen2(file, "/data", H5P_DEFAULT));
    ASSERT_TRUE(dset.ok());
    std::vector<uint8_t> back(data.size());
    herr_t status = 0;
    H5E_BEGIN_TRY {
      status = H5Dread(dset, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, back.data());
    }
    H5E_END_TRY;
    EXPECT_LT(status, 0);
  }

  // The filter itself, called directly as HDF5 would: 0 (failure) and the buffer
  // left untouched for HDF5 to free.
  for (const auto& [label, bytes] : cases) {
    SCOPED_TRACE("direct " + label);
    void* buf = H5allocate_memory(bytes.size(), false);
    ASSERT_NE(buf, nullptr);
    std::memcpy(buf, bytes.data(), bytes.size());
    size_t bufSize = bytes.size();
    const unsigned level = 3;
    EXPECT_EQ(
        octvol_zstd_filter_class.filter(H5Z_FLAG_REVERSE, 1, &level, bytes.size(), &bufSize, &buf),
        0u);
    EXPECT_EQ(bufSize, bytes.size());
    EXPECT_EQ(0, std::memcmp(buf, bytes.data(), bytes.size()));
    H5free_memory(buf);
  }
}

TEST_F(ZstdFilter, H5dumpReadsDataThroughThePlugin) {
  if (octvol::test::run("command -v h5dump").exitCode != 0) GTEST_SKIP() << "h5dump not on PATH";
  const std::string pluginDir = OCTVOL_PLUGIN_DIR;
  ASSERT_TRUE(std::filesystem::exists(pluginDir + "/libh5zzstd_octvol.so"))
      << "plugin not built in " << pluginDir;

  const Dims dims{40, 36, 50}, chunk{16, 16, 16};
  const std::vector<uint8_t> data = testData(dims, 1234);
  const std::string h5 = dir_.file("dump.h5");
  const std::string bin = dir_.file("out.bin");
  {
    Hid file(H5Fcreate(h5.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    Hid dset(createDataset(file, dims, chunk, {3}));
    ASSERT_TRUE(dset.ok());
    ASSERT_GE(H5Dwrite(dset, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0);
  }

  // The header (with properties) names the filter.
  auto header = octvol::test::run("HDF5_PLUGIN_PATH='" + pluginDir + "' h5dump -p -H '" + h5 + "'");
  ASSERT_EQ(header.exitCode, 0) << header.out;
  EXPECT_NE(header.out.find("32015"), std::string::npos) << header.out;

  // The data, decoded by the plugin module in h5dump's process.
  auto dump = octvol::test::run("HDF5_PLUGIN_PATH='" + pluginDir + "' h5dump -d /data -b LE -o '" +
                                bin + "' '" + h5 + "'");
  ASSERT_EQ(dump.exitCode, 0) << dump.out;
  EXPECT_TRUE(octvol::test::readFile(bin) == data);
}

}  // namespace
