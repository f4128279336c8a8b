// The fuzz entries: bytes in, the library driven as the tools drive it.
//
// Limits below keep one execution in the milliseconds and its memory in the tens of
// MiB. They skip inputs that are valid but large (a file that honestly asks for a
// 2 GiB block set is not a bug); they never skip an input for looking damaged.
#include "fuzz/fuzz_entries.h"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "format/brick_codec.h"
#include "format/error.h"
#include "format/layout.h"
#include "format/reader.h"
#include "format/version.h"
#include "lib/blocks/brick_cache.h"
#include "lib/build/file_info.h"
#include "lib/image/tiff_stack.h"
#include "lib/rc/renderer.h"
#include "lib/shade/transfer_function.h"
#include "lib/volume/volume_source.h"

namespace octvol::fuzz {

namespace {

constexpr uint64_t kMaxDecodedBytes = uint64_t(32) << 20;  // bricks decoded per input
constexpr uint64_t kMaxBlockVoxels = uint64_t(1) << 21;    // block set, apron included
constexpr uint64_t kMaxRenderVolume = uint64_t(1) << 18;   // voxels, for the reference path
constexpr uint64_t kMaxSlabBytes = uint64_t(16) << 20;     // one slab buffer
constexpr uint64_t kMaxVolumeBytes = uint64_t(64) << 20;   // voxels read per import

// ---- Scratch files ----

// One folder per process for the files the entries write; removed at exit.
class ScratchDir {
 public:
  ScratchDir() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/octvol-fuzz-XXXXXX";
    if (!mkdtemp(pattern.data())) {
      std::perror("octvol fuzz: mkdtemp");
      std::abort();
    }
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const char* name) const { return (path_ / name).string(); }
  // A folder of its own in the scratch folder, emptied.
  std::string emptyFolder(const char* name) const {
    const std::filesystem::path folder = path_ / name;
    std::error_code ec;
    std::filesystem::remove_all(folder, ec);
    OCTVOL_CHECK(std::filesystem::create_directory(folder, ec));
    return folder.string();
  }

 private:
  std::filesystem::path path_;
};

ScratchDir& scratch() {
  static ScratchDir dir;
  return dir;
}

std::string scratchFile(const char* name) { return scratch().file(name); }

// Replaces `path` with `bytes`. A failure here is the harness's, not the library's.
void writeFile(const std::string& path, Bytes bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  OCTVOL_CHECK(fd >= 0);
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    OCTVOL_CHECK(n > 0);
    done += size_t(n);
  }
  OCTVOL_CHECK(::close(fd) == 0);
}

// ---- .octv ----

// The input with the header's file size and checksum, and every in-file brick's
// checksum, made to match. Without this nearly every mutation would stop at a
// checksum, and the tables behind it would never be reached.
std::vector<uint8_t> withChecksumsFixed(Bytes data) {
  std::vector<uint8_t> bytes(data.begin(), data.end());
  using format::FileHeader;
  if (bytes.size() < sizeof(FileHeader) ||
      std::memcmp(bytes.data(), format::kMagic, sizeof(format::kMagic)) != 0)
    return bytes;
  FileHeader h;
  std::memcpy(&h, bytes.data(), sizeof(h));
  h.fileBytes = bytes.size();
  const format::TableRef& t = h.bricks;
  const uint64_t n = bytes.size();
  if (t.offset <= n && t.count <= (n - t.offset) / sizeof(format::BrickRef)) {
    for (uint64_t i = 0; i < t.count; ++i) {
      format::BrickRef r;
      uint8_t* at = bytes.data() + t.offset + i * sizeof(r);
      std::memcpy(&r, at, sizeof(r));
      if (r.offset > n || r.bytes > n - r.offset) continue;
      r.checksum = format::checksum64(bytes.data() + r.offset, r.bytes);
      std::memcpy(at, &r, sizeof(r));
    }
  }
  // Format 1.1 checksums every table too (after the brick table's own fix-ups).
  const format::TableRef* tables[] = {&h.nodes, &h.bricks, &h.selections, &h.blocks, &h.provenance};
  for (size_t k = 0; k < std::size(tables); ++k) {
    const format::TableRef& r = *tables[k];
    if (r.offset <= n && r.bytes <= n - r.offset)
      h.tableChecksums[k] = format::checksum64(bytes.data() + r.offset, r.bytes);
  }
  h.checksum = format::checksum64(&h, offsetof(FileHeader, checksum));
  std::memcpy(bytes.data(), &h, sizeof(h));
  return bytes;
}

std::unique_ptr<format::OctvFile> openOctv(Bytes data) {
  const std::string path = scratchFile("input.octv");
  writeFile(path, withChecksumsFixed(data));
  return format::OctvFile::open(path);
}

uint64_t voxelCount(const format::OctvFile& f) {
  const glm::u32vec3 d = f.dims();
  return uint64_t(d.x) * d.y * d.z;
}

// Voxels of `blocks` with a one-voxel apron (edge 2^k + 2 each), counted without
// overflow whatever the records say: a bound on the bricks they make the cache read.
uint64_t blockVoxels(std::span<const format::BlockRecord> blocks) {
  uint64_t total = 0;
  for (const format::BlockRecord& b : blocks) {
    const uint64_t e = (uint64_t(1) << std::min<int>(b.log2Size, 40)) + 2;
    total += e * e * e;
    if (total > kMaxBlockVoxels) break;
  }
  return total;
}

// A transfer function over the file's value range, or over [0, 1] when the header's
// range cannot make one.
TransferFunction transferFunctionFor(const format::OctvFile& f) {
  try {
    return TransferFunction::preset("surface", f.header().valueMin, f.header().valueMax);
  } catch (const UsageError&) {
    return TransferFunction::preset("surface", 0.0, 1.0);
  }
}

// Everything a reader may ask of one level: children, blocks, selections, bricks
// (until `decoded` passes kMaxDecodedBytes over all levels).
bool walkLevel(const format::OctvFile& f, uint64_t& decoded) {
  for (uint32_t i = 0; i < f.nodes().size(); ++i)
    for (int c = 0; c < 8; ++c) (void)f.child(i, c);
  for (const format::SelectionRecord& s : f.selections()) {
    (void)f.blocks(s);
    (void)f.findSelection(std::string_view(s.name, strnlen(s.name, sizeof(s.name))));
  }
  const glm::u32vec3 grid = f.brickGrid();
  std::vector<uint8_t> brick(f.brickBytes());
  for (uint32_t z = 0; z < grid.z; ++z)
    for (uint32_t y = 0; y < grid.y; ++y)
      for (uint32_t x = 0; x < grid.x; ++x) {
        if ((decoded += brick.size()) > kMaxDecodedBytes) return false;
        (void)format::brickExtent(f, {x, y, z});
        f.readBrick(f.brickIndex({x, y, z}), brick.data());
      }
  return true;
}

void runOctvOpen(Bytes data) {
  const auto f = openOctv(data);
  (void)describeFile(*f);
  (void)describeFileJson(*f);
  uint64_t decoded = 0;
  for (int k = 0; k < f->levelCount(); ++k)
    if (!walkLevel(f->levelOf(k), decoded)) return;
}

void runBlockExtract(Bytes data) {
  const auto f = openOctv(data);
  for (const format::SelectionRecord& s : f->selections()) {
    const auto blocks = f->blocks(s);
    if (blockVoxels(blocks) > kMaxBlockVoxels) continue;
    // The bricks the blocks read (a block larger than a brick reads several).
    std::vector<uint32_t> bricks;
    const int log2 = f->header().brickLog2;
    for (const format::BlockRecord& b : blocks) {
      const uint32_t n = b.log2Size > log2 ? 1u << (b.log2Size - log2) : 1u;
      const glm::u32vec3 first = glm::u32vec3(b.x, b.y, b.z) >> uint32_t(log2);
      for (uint32_t z = 0; z < n; ++z)
        for (uint32_t y = 0; y < n; ++y)
          for (uint32_t x = 0; x < n; ++x)
            bricks.push_back(uint32_t(f->brickIndex(first + glm::u32vec3(x, y, z))));
    }
    for (GradientOperator op :
         {GradientOperator::kZuckerHummel, GradientOperator::kCentralDifference}) {
      // A budget of a few bricks: the batch load, then single loads with eviction.
      BrickCacheSetup cs;
      cs.budgetBytes = uint64_t(4) << 20;
      cs.gradient = op;
      cs.flagTransparent = true;
      cs.supportLo = s.lo;
      cs.supportHi = s.hi;
      BrickCache cache(*f, cs);
      cache.prefetch(bricks);
      const uint32_t tiles = uint32_t(cache.tiling().perAxis);
      for (uint32_t i : bricks) {
        const BrickCache::Pin pin = cache.acquire(i);
        for (uint32_t t = 0; t < tiles * tiles * tiles; ++t) (void)pin.gradientTile(t);
      }
    }
  }
}

void runRender(Bytes data) {
  const auto f = openOctv(data);
  // Whichever selection the renderer picks, and the blocks it derives from the
  // nodes when none fits, stay within the limits.
  for (const format::SelectionRecord& s : f->selections())
    if (blockVoxels(f->blocks(s)) > kMaxBlockVoxels) return;
  if (voxelCount(*f) > kMaxRenderVolume) return;
  FrameOptions frame;
  frame.camera.width = frame.camera.height = 16;
  for (RcMethod method : {RcMethod::kTemplate, RcMethod::kBrute, RcMethod::kReference}) {
    RenderSetup setup;
    setup.method = method;
    setup.transferFunction = transferFunctionFor(*f);
    Renderer renderer(*f, std::move(setup));
    (void)renderer.render(frame);
  }
}

// ---- Volume sources ----

// Reads every slab of `source` in increasing z, `thickness` slices at a time, then
// the first slab again (a gzip source must rewind for it).
void readAllSlabs(VolumeSource& source, uint32_t thickness) {
  const VolumeInfo& info = source.info();
  const uint64_t slice = info.sliceBytes();
  thickness = std::max<uint32_t>(1, std::min(thickness, info.dims.z));
  if (slice * thickness > kMaxSlabBytes || slice * info.dims.z > kMaxVolumeBytes) return;
  std::vector<uint8_t> slab(slice * thickness);
  for (uint32_t z0 = 0; z0 < info.dims.z; z0 += thickness)
    source.readSlab(z0, std::min(thickness, info.dims.z - z0), slab.data());
  source.readSlab(0, thickness, slab.data());
}

// Runs `step`; our own error types end it quietly, anything else escapes.
template <class Step>
void expectOurErrors(Step&& step) {
  try {
    step();
  } catch (const Error&) {
    // A clean rejection.
  }
}

void runRawImport(Bytes data) {
  constexpr size_t kPrefix = 6;
  if (data.size() < kPrefix) return;
  // Prefix: [0] bits 0-1 type, bit 2 big-endian, bit 3 "z from the file size";
  // [1] header bytes; [2..4] dims - 1; [5] slab thickness - 1.
  constexpr VoxelType kTypes[4] = {VoxelType::kUInt8, VoxelType::kUInt16, VoxelType::kInt16,
                                   VoxelType::kFloat32};
  RawParams params;
  params.type = kTypes[data[0] & 3];
  params.byteOrder = (data[0] & 4) ? ByteOrder::kBig : ByteOrder::kLittle;
  params.headerBytes = data[1];
  params.dims = glm::u32vec3(data[2] + 1u, data[3] + 1u, data[4] + 1u);
  const Bytes file = data.subspan(kPrefix);
  if (data[0] & 8) {
    const uint64_t slice =
        uint64_t(params.dims.x) * params.dims.y * format::voxelBytes(params.type);
    const uint64_t body = file.size() > params.headerBytes ? file.size() - params.headerBytes : 0;
    params.dims.z = uint32_t(std::max<uint64_t>(1, body / slice));
  }
  const std::string path = scratchFile("input.raw");
  writeFile(path, file);
  const auto source = openVolume(path, &params);
  readAllSlabs(*source, data[5] + 1u);
}

std::vector<uint8_t> gzipped(Bytes data) {
  z_stream z{};
  OCTVOL_CHECK(deflateInit2(&z, 1, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) == Z_OK);
  std::vector<uint8_t> out(deflateBound(&z, uLong(data.size())));
  z.next_in = const_cast<Bytef*>(data.data());
  z.avail_in = uInt(data.size());
  z.next_out = out.data();
  z.avail_out = uInt(out.size());
  OCTVOL_CHECK(deflate(&z, Z_FINISH) == Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

// Each path is tried even when the other is rejected. (NRRD files go through it too.)
void importNifti(const std::string& path, Bytes file) {
  writeFile(path, file);
  expectOurErrors([&] {
    const auto source = openVolume(path, nullptr);
    // Slabs as thick as octbuild's default, and single slices.
    readAllSlabs(*source, 32);
    readAllSlabs(*source, 1);
  });
}

void runNiftiImport(Bytes data) {
  const bool isGzip = data.size() >= 2 && data[0] == 0x1f && data[1] == 0x8b;
  if (isGzip) {
    importNifti(scratchFile("input.nii.gz"), data);
    return;
  }
  importNifti(scratchFile("input.nii"), data);
  importNifti(scratchFile("input.nii.gz"), gzipped(data));
  // The same bytes as a .hdr/.img pair (NIfTI-1 "ni1", Analyze 7.5, or NIfTI-2 "ni2"
  // when sizeof_hdr says 540): the header, then the rest as the voxels.
  uint32_t sizeofHdr = 0;
  if (data.size() >= 4) std::memcpy(&sizeofHdr, data.data(), 4);
  const size_t headerBytes = sizeofHdr == 540 || __builtin_bswap32(sizeofHdr) == 540 ? 540 : 348;
  if (data.size() >= headerBytes) {
    writeFile(scratchFile("input.img"), data.subspan(headerBytes));
    importNifti(scratchFile("input.hdr"), data.subspan(0, headerBytes));
  }
}

void runNrrdImport(Bytes data) {
  importNifti(scratchFile("input.nrrd"), data);
  static constexpr uint8_t kBlankLine[] = {'\n', '\n'};
  const auto end =
      std::search(data.begin(), data.end(), std::begin(kBlankLine), std::end(kBlankLine));
  if (end == data.end()) return;
  const auto split = size_t(end - data.begin()) + 2;
  writeFile(scratchFile("input.data"), data.subspan(split));
  importNifti(scratchFile("input.nhdr"), data.subspan(0, split));
}

// ---- TIFF ----

// A file of many small pages is valid but slow to walk with the libtiff releases whose
// page seek starts from the first page (see lib/image/tiff_stack.h): skipped.
constexpr uint32_t kMaxTiffPages = 64;

void importTiff(const std::string& spec) {
  expectOurErrors([&] {
    const auto source = openVolume(spec, nullptr);
    readAllSlabs(*source, 32);
    readAllSlabs(*source, 1);
  });
}

void runTiffImport(Bytes data) {
  const std::string file = scratchFile("input.tif");
  writeFile(file, data);
  try {
    if (tiffPageCount(file) > kMaxTiffPages) return;
  } catch (const Error&) {
    // A broken directory chain: the reader must refuse it too.
  }
  importTiff(file);
  writeFile(scratchFile("series_0.tif"), data);
  writeFile(scratchFile("series_1.tif"), data);
  importTiff(scratchFile("series_#.tif"));
}

// ---- DICOM ----

void runDicomImport(Bytes data) {
  const std::string folder = scratch().emptyFolder("dicom");
  writeFile(folder + "/slice.dcm", data);
  const auto source = openVolume(folder, nullptr);
  readAllSlabs(*source, 1);
}

// ---- Transfer functions ----

void runTransferFunction(Bytes data) {
  const std::string text(data.begin(), data.end());
  const TransferFunction tf = TransferFunction::parse(text, "input.tf");
  const auto& points = tf.points();
  const double lo = points.front().value, hi = points.back().value;
  for (const TfPoint& p : points) (void)tf.at(p.value);
  for (int i = 0; i <= 16; ++i) (void)tf.at(lo + (hi - lo) * (i - 2) / 12.0);
  (void)tf.table(lo, hi, 64);
  if (tf.supportLo() <= tf.supportHi()) (void)tf.table(tf.supportLo(), tf.supportHi(), 1);
}

}  // namespace

// Every entry ends quietly on our own error types only: they are how the library
// rejects input, and what the tools report to the user.
void octvOpen(Bytes data) {
  expectOurErrors([&] { runOctvOpen(data); });
}
void blockExtract(Bytes data) {
  expectOurErrors([&] { runBlockExtract(data); });
}
void render(Bytes data) {
  expectOurErrors([&] { runRender(data); });
}
void rawImport(Bytes data) {
  expectOurErrors([&] { runRawImport(data); });
}
void niftiImport(Bytes data) {
  expectOurErrors([&] { runNiftiImport(data); });
}
void nrrdImport(Bytes data) {
  expectOurErrors([&] { runNrrdImport(data); });
}

void tiffImport(Bytes data) {
  expectOurErrors([&] { runTiffImport(data); });
}

void dicomImport(Bytes data) {
  expectOurErrors([&] { runDicomImport(data); });
}

void transferFunction(Bytes data) {
  expectOurErrors([&] { runTransferFunction(data); });
}

namespace {
constexpr std::array<Entry, 9> kEntries = {{
    {"fuzz_octv_open", octvOpen},
    {"fuzz_block_extract", blockExtract},
    {"fuzz_render", render},
    {"fuzz_raw_import", rawImport},
    {"fuzz_nifti_import", niftiImport},
    {"fuzz_nrrd_import", nrrdImport},
    {"fuzz_tiff_import", tiffImport},
    {"fuzz_dicom_import", dicomImport},
    {"fuzz_transfer_function", transferFunction},
}};
}  // namespace

std::span<const Entry> entries() { return kEntries; }

const Entry* findEntry(std::string_view name) {
  for (const Entry& e : kEntries)
    if (e.name == name) return &e;
  return nullptr;
}

}  // namespace octvol::fuzz
