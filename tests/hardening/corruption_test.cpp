// Damaged and hostile .octv files end in one of octvol's errors or in the image the
// intact file gives, bit for bit: never a crash, a hang, a runaway allocation, or a
// wrong image without an error. Three kinds of damage, seeded: (a) bytes flipped at
// random offsets in every part of the file (header, tables, brick frames, HDF5
// metadata), (b) truncation at many lengths, (c) hostile values written into header
// fields and table records with every checksum made to match again, so that only
// the reader's structural checks stand between them and the renderer. Each file is
// rendered in-process (rc from stored blocks, rc from blocks derived from the nodes,
// rc-brute) under an address-space limit and a watchdog; a subset also goes through
// `octrender render` as a child process with RLIMIT_AS and a timeout.
#include <gtest/gtest.h>
#include <sys/resource.h>
#define XXH_INLINE_ALL
#include <xxhash.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "format/error.h"
#include "format/layout.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/rc/renderer.h"
#include "tests/hardening/process.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;
using format::FileHeader;

// ---- Guards: a case that hangs aborts with its name; one that allocates wildly fails ----

class Watchdog {
 public:
  explicit Watchdog(double seconds) : seconds_(seconds), thread_([this] { loop(); }) {}
  ~Watchdog() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void arm(const std::string& what) {
    std::lock_guard<std::mutex> lock(mutex_);
    what_ = what;
    deadline_ = std::chrono::steady_clock::now() +
                std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(seconds_));
    armed_ = true;
  }
  void disarm() {
    std::lock_guard<std::mutex> lock(mutex_);
    armed_ = false;
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!stop_) {
      cv_.wait_for(lock, std::chrono::milliseconds(100));
      if (armed_ && std::chrono::steady_clock::now() > deadline_) {
        std::fprintf(stderr, "HANG: %s did not finish in %.0f s\n", what_.c_str(), seconds_);
        std::abort();
      }
    }
  }
  double seconds_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::string what_;
  std::chrono::steady_clock::time_point deadline_;
  bool armed_ = false, stop_ = false;
  std::thread thread_;
};

// Sanitizers reserve terabytes of shadow memory, so address-space caps stay off under
// them (gcc says so by __SANITIZE_ADDRESS__, clang 14 by __has_feature).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define OCTVOL_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define OCTVOL_TEST_SANITIZED 1
#endif
#endif
#ifdef OCTVOL_TEST_SANITIZED
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// Caps this process's address space at its current size plus `headroom` while alive,
// so that a runaway allocation throws std::bad_alloc instead of exhausting the machine.
// Sanitizers reserve terabytes of shadow memory: there the cap is left off.
class AddressSpaceCap {
 public:
  explicit AddressSpaceCap(uint64_t headroom) {
#ifdef OCTVOL_TEST_SANITIZED
    (void)headroom;
#else
    getrlimit(RLIMIT_AS, &old_);
    FILE* f = std::fopen("/proc/self/statm", "r");
    unsigned long long pages = 0;
    if (f && std::fscanf(f, "%llu", &pages) == 1) {
      rlimit cap = old_;
      cap.rlim_cur = pages * uint64_t(sysconf(_SC_PAGESIZE)) + headroom;
      active_ = setrlimit(RLIMIT_AS, &cap) == 0;
    }
    if (f) std::fclose(f);
#endif
  }
  ~AddressSpaceCap() {
    if (active_) setrlimit(RLIMIT_AS, &old_);
  }

 private:
  rlimit old_{};
  bool active_ = false;
};

// ---- The files ----

// 40x36x30 uint8: two balls over low noise, bricks of 8 (5x5x4, many of them fill),
// one selection 'hi' [100, 255]; and 24x20x18 float32 with a gradient ball.
constexpr uint32_t kNx = 40, kNy = 36, kNz = 30;

std::vector<uint8_t> uint8Volume() {
  std::vector<uint8_t> v = test::randomBytes(size_t(kNx) * kNy * kNz, 2024);
  for (uint32_t z = 0; z < kNz; ++z)
    for (uint32_t y = 0; y < kNy; ++y)
      for (uint32_t x = 0; x < kNx; ++x) {
        uint8_t& c = v[(size_t(z) * kNy + y) * kNx + x];
        auto d2 = [&](int cx, int cy, int cz) {
          return (int(x) - cx) * (int(x) - cx) + (int(y) - cy) * (int(y) - cy) +
                 (int(z) - cz) * (int(z) - cz);
        };
        c = x < 16 && y < 16 ? 0 : c % 20;  // a corner of background: fill bricks
        if (d2(24, 22, 14) < 81) c = uint8_t(120 + (x * 7 + y * 3) % 100);
        if (d2(10, 26, 20) < 36) c = 230;
      }
  return v;
}

std::vector<float> floatVolume(const glm::u32vec3& d) {
  std::vector<float> v(size_t(d.x) * d.y * d.z);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const float r2 =
            float((x - 12.0) * (x - 12.0) + (y - 9.0) * (y - 9.0) + (z - 8.0) * (z - 8.0));
        v[(size_t(z) * d.y + y) * d.x + x] = r2 < 49 ? 10.0f - 0.1f * r2 : -1.0f + 0.01f * float(x);
      }
  return v;
}

enum class Outcome { kError, kSameImage, kWrongImage };

// What the renderer is asked for each file: three setups, one frame each.
struct RenderCase {
  RcMethod method;
  const char* preset;
};
constexpr RenderCase kRenders[] = {
    {RcMethod::kTemplate, "bone"},     // a stored selection covers it: the blocks table
    {RcMethod::kBrute, "bone"},        // the same blocks, ray/box intersection
    {RcMethod::kTemplate, "surface"},  // none does: blocks derived from the nodes
};

std::vector<Image> renderAll(const format::OctvFile& f) {
  std::vector<Image> out;
  for (const RenderCase& rc : kRenders) {
    RenderSetup setup;
    setup.method = rc.method;
    setup.transferFunction =
        TransferFunction::preset(rc.preset, f.header().valueMin, f.header().valueMax);
    Renderer r(f, setup);
    FrameOptions frame;
    frame.camera.width = frame.camera.height = 48;
    frame.camera.azimuthDeg = 35;
    frame.camera.elevationDeg = 25;
    out.push_back(r.render(frame));
  }
  return out;
}

bool sameBits(const Image& a, const Image& b) {
  return a.width() == b.width() && a.height() == b.height() &&
         std::memcmp(a.data().data(), b.data().data(), a.data().size() * sizeof(float)) == 0;
}

// Where byte `at` of a file lies, for the tallies.
std::string regionOf(const FileHeader& h, const std::vector<format::BrickRef>& bricks,
                     uint64_t at) {
  if (at < sizeof(FileHeader)) return "header";
  if (at < format::kUserBlockSize) return "user block padding";
  const std::pair<const format::TableRef*, const char*> tables[] = {
      {&h.nodes, "table nodes"},
      {&h.bricks, "table bricks"},
      {&h.selections, "table selections"},
      {&h.blocks, "table blocks"},
      {&h.provenance, "table provenance"}};
  for (const auto& [t, name] : tables)
    if (t->count && at >= t->offset && at < t->offset + t->bytes) return name;
  for (const format::BrickRef& b : bricks)
    if (b.bytes && at >= b.offset && at < b.offset + b.bytes) return "brick frame";
  return "HDF5 metadata";
}

class Corruption : public testing::Test {
 protected:
  struct Subject {
    std::string name, path;
    std::vector<uint8_t> bytes;
    FileHeader header{};
    std::vector<format::BrickRef> bricks;
    std::vector<Image> reference;
  };

  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::TempDir>();
    const std::vector<uint8_t> u8 = uint8Volume();
    const glm::u32vec3 fd(24, 20, 18);
    const std::vector<float> f32 = floatVolume(fd);
    BuildOptions opt;
    opt.brickLog2 = 3;
    opt.ranges = {parseRangeSpec("hi=100:255")};
    test::MemorySource a(u8, glm::u32vec3(kNx, kNy, kNz), format::VoxelType::kUInt8);
    buildOctreeVolume(a, dir_->file("u8.octv"), opt);
    opt.ranges = {parseRangeSpec("hi=5:10")};
    test::MemorySource b(f32, fd, format::VoxelType::kFloat32);
    buildOctreeVolume(b, dir_->file("f32.octv"), opt);
    for (const char* name : {"u8", "f32"}) {
      Subject s;
      s.name = name;
      s.path = dir_->file(std::string(name) + ".octv");
      s.bytes = test::readFile(s.path);
      auto f = format::OctvFile::open(s.path);
      s.header = f->header();
      s.bricks.assign(f->bricks().begin(), f->bricks().end());
      s.reference = renderAll(*f);
      subjects_.push_back(std::move(s));
    }
  }
  static void TearDownTestSuite() {
    subjects_.clear();
    dir_.reset();
  }

  // Opens and renders `bytes` (written to a scratch file) under the guards.
  Outcome outcomeOf(const Subject& s, const std::vector<uint8_t>& bytes, const std::string& what,
                    std::string* message = nullptr) {
    const std::string path = dir_->file("case.octv");
    test::writeFile(path, bytes);
    watchdog_.arm(what);
    // OCTVOL_TRACE_CASES=1 names each case before it runs, to find one that crashes.
    if (std::getenv("OCTVOL_TRACE_CASES")) std::fprintf(stderr, "case: %s\n", what.c_str());
    Outcome o = Outcome::kSameImage;
    try {
      AddressSpaceCap cap(uint64_t(3) << 30);
      auto f = format::OctvFile::open(path);
      const std::vector<Image> images = renderAll(*f);
      for (size_t i = 0; i < images.size(); ++i)
        if (!sameBits(images[i], s.reference[i])) o = Outcome::kWrongImage;
    } catch (const FormatError& e) {
      o = Outcome::kError;
      if (message) *message = e.what();
    } catch (const InputError& e) {
      o = Outcome::kError;
      if (message) *message = e.what();
    } catch (const IoError& e) {
      o = Outcome::kError;
      if (message) *message = e.what();
    } catch (const UsageError& e) {
      o = Outcome::kError;
      if (message) *message = e.what();
    } catch (const std::bad_alloc&) {
      ADD_FAILURE() << what << ": runaway allocation (std::bad_alloc under a 3 GiB cap)";
      o = Outcome::kError;
    }
    watchdog_.disarm();
    return o;
  }

  static std::unique_ptr<test::TempDir> dir_;
  static std::vector<Subject> subjects_;
  Watchdog watchdog_{30};
};

std::unique_ptr<test::TempDir> Corruption::dir_;
std::vector<Corruption::Subject> Corruption::subjects_;

// Makes every checksum match the edited bytes again: each table's, then the header's.
void resealChecksums(std::vector<uint8_t>& b) {
  FileHeader h;
  std::memcpy(&h, b.data(), sizeof(h));
  const format::TableRef* refs[format::kTableCount] = {&h.nodes, &h.bricks, &h.selections,
                                                       &h.blocks, &h.provenance};
  for (int t = 0; t < format::kTableCount; ++t)
    if (refs[t]->offset <= b.size() && refs[t]->bytes <= b.size() - refs[t]->offset)
      h.tableChecksums[t] = XXH3_64bits(b.data() + refs[t]->offset, refs[t]->bytes);
  h.checksum = XXH3_64bits(&h, offsetof(FileHeader, checksum));
  std::memcpy(b.data(), &h, sizeof(h));
}

void printTally(const char* kind, const std::map<std::string, std::array<int, 3>>& tally) {
  for (const auto& [region, n] : tally)
    std::printf("[ tally    ] %s, %s: %d error, %d same image, %d wrong image\n", kind,
                region.c_str(), n[0], n[1], n[2]);
}

// ---- (a) flipped bytes ----

TEST_F(Corruption, FlippedBytesGiveAnErrorOrTheSameImage) {
  std::mt19937_64 rng(20261214);
  std::map<std::string, std::array<int, 3>> tally;
  for (const Subject& s : subjects_) {
    const uint64_t size = s.bytes.size();
    std::vector<const format::BrickRef*> stored;
    for (const format::BrickRef& b : s.bricks)
      if (b.bytes) stored.push_back(&b);
    const format::TableRef* tables[] = {&s.header.nodes, &s.header.bricks, &s.header.selections,
                                        &s.header.blocks, &s.header.provenance};
    // Targeted flips first, where a table's damage would change the image if nothing
    // noticed: the fill bit of every stored brick (its voxels would become background).
    std::vector<std::pair<uint64_t, uint8_t>> targeted;
    for (size_t i = 0; i < s.bricks.size(); ++i)
      if (s.bricks[i].bytes)
        targeted.push_back({s.header.bricks.offset + i * sizeof(format::BrickRef) +
                                offsetof(format::BrickRef, flags),
                            uint8_t(format::kBrickFill)});
    const int random = s.name == "u8" ? 320 : 120;
    const int cases = random + int(targeted.size());
    for (int k = 0; k < cases; ++k) {
      // Random ones: a quarter each in the header, the tables, the brick frames, and
      // anywhere.
      uint64_t at = 0;
      uint8_t mask = uint8_t(1 + rng() % 255);
      if (k >= random) {
        at = targeted[size_t(k - random)].first;
        mask = targeted[size_t(k - random)].second;
      } else
        switch (k % 4) {
          case 0:
            at = rng() % sizeof(FileHeader);
            break;
          case 1: {
            const format::TableRef* t = tables[rng() % 5];
            at = t->offset + rng() % t->bytes;
            break;
          }
          case 2: {
            const format::BrickRef* b = stored[rng() % stored.size()];
            at = b->offset + rng() % b->bytes;
            break;
          }
          default:
            at = rng() % size;
        }
      std::vector<uint8_t> b = s.bytes;
      b[at] ^= mask;
      const std::string region = regionOf(s.header, s.bricks, at);
      const std::string what = s.name + " flip at " + std::to_string(at) + " (" + region + ")";
      const Outcome o = outcomeOf(s, b, what);
      ++tally[s.name + " " + region][int(o)];
      EXPECT_NE(o, Outcome::kWrongImage) << what << ": a wrong image without an error";
      // A damaged header or table is refused whatever is rendered.
      if (region.rfind("header", 0) == 0 || region.rfind("table", 0) == 0) {
        EXPECT_EQ(o, Outcome::kError) << what;
      }
    }
  }
  printTally("flips", tally);
}

// ---- (b) truncation ----

TEST_F(Corruption, TruncatedFilesAreAlwaysAnError) {
  std::mt19937_64 rng(7);
  int cases = 0;
  for (const Subject& s : subjects_) {
    std::vector<uint64_t> lengths = {0, 1, 8, 303, 304, 4095, 4096, 4097, s.bytes.size() - 1};
    for (int k = 0; k < 60; ++k) lengths.push_back(rng() % s.bytes.size());
    for (uint64_t len : lengths) {
      std::vector<uint8_t> b(s.bytes.begin(), s.bytes.begin() + long(len));
      EXPECT_EQ(outcomeOf(s, b, s.name + " cut to " + std::to_string(len)), Outcome::kError)
          << s.name << " cut to " << len;
      ++cases;
    }
  }
  std::printf("[ tally    ] truncations: %d cases, all errors unless reported above\n", cases);
}

// ---- (c) hostile values, checksums resealed ----

struct Hostile {
  std::string what;
  std::function<void(std::vector<uint8_t>&, FileHeader&)> edit;  // edits bytes or header
};

template <class T>
void put(std::vector<uint8_t>& b, uint64_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof(T));
}

// A zstd frame that claims `contentSize` bytes (0: no size given) and holds `raw` raw bytes.
std::vector<uint8_t> craftedFrame(uint64_t contentSize, size_t raw) {
  std::vector<uint8_t> f = {0x28, 0xB5, 0x2F, 0xFD};
  if (contentSize) {
    f.push_back(0xC0);  // 8-byte content size, window descriptor follows
    f.push_back(0x50);  // window 2^20
    for (int i = 0; i < 8; ++i) f.push_back(uint8_t(contentSize >> (8 * i)));
  } else {
    f.push_back(0x00);
    f.push_back(0x50);
  }
  const uint32_t header = 1u | uint32_t(raw) << 3;  // last block, raw, size
  for (int i = 0; i < 3; ++i) f.push_back(uint8_t(header >> (8 * i)));
  f.insert(f.end(), raw, 0x5A);
  return f;
}

std::vector<Hostile> hostileCases(const FileHeader& h0, const std::vector<uint8_t>& bytes) {
  std::vector<Hostile> c;
  const uint64_t size = bytes.size();
  const std::pair<size_t, const char*> refs[] = {{offsetof(FileHeader, nodes), "nodes"},
                                                 {offsetof(FileHeader, bricks), "bricks"},
                                                 {offsetof(FileHeader, selections), "selections"},
                                                 {offsetof(FileHeader, blocks), "blocks"},
                                                 {offsetof(FileHeader, provenance), "provenance"}};
  const size_t recordBytes[] = {sizeof(format::Node), sizeof(format::BrickRef),
                                sizeof(format::SelectionRecord), sizeof(format::BlockRecord), 1};
  for (size_t t = 0; t < 5; ++t) {
    const size_t at = refs[t].first;
    const std::string name = refs[t].second;
    const uint64_t rec = recordBytes[t];
    for (uint64_t off : std::vector<uint64_t>{size, size - 8, ~0ull, ~0ull - 7, 8, 4097, 0})
      c.push_back({name + " offset " + std::to_string(off),
                   [=](std::vector<uint8_t>& b, FileHeader&) { put(b, at, off); }});
    // Counts whose byte size wraps around 2^64, and sizes that disagree with the count.
    for (uint64_t count : std::vector<uint64_t>{~0ull, (1ull << 60) + 1, 1ull << 62, size})
      c.push_back({name + " count " + std::to_string(count) + " wrapping its size",
                   [=](std::vector<uint8_t>& b, FileHeader&) {
                     put(b, at + 8, count * rec);
                     put(b, at + 16, count);
                   }});
    c.push_back(
        {name + " bytes ~0", [=](std::vector<uint8_t>& b, FileHeader&) { put(b, at + 8, ~0ull); }});
    c.push_back({name + " empty", [=](std::vector<uint8_t>& b, FileHeader&) {
                   put(b, at, uint64_t(0));
                   put(b, at + 8, uint64_t(0));
                   put(b, at + 16, uint64_t(0));
                 }});
  }
  // Header fields.
  c.push_back({"fileBytes ~0",
               [](auto& b, FileHeader&) { put(b, offsetof(FileHeader, fileBytes), ~0ull); }});
  c.push_back({"headerBytes 5000",
               [](auto& b, FileHeader&) { put(b, offsetof(FileHeader, headerBytes), 5000u); }});
  c.push_back({"voxel type float32 on uint8 bricks", [](auto& b, FileHeader& h) {
                 if (h.voxelType == 1)
                   put(b, offsetof(FileHeader, voxelType), uint8_t(4));
                 else
                   put(b, offsetof(FileHeader, voxelType), uint8_t(1));
               }});
  // A background the voxel type cannot hold: a fill brick would be filled with it
  // (found by fuzz_octv_open: converting 6e151 to uint8 is undefined).
  for (double bg : {6.35676e151, -1.0, 0.5, 1e300, std::numeric_limits<double>::quiet_NaN(),
                    std::numeric_limits<double>::infinity()})
    c.push_back({"background " + std::to_string(bg),
                 [=](auto& b, FileHeader&) { put(b, offsetof(FileHeader, background), bg); }});
  c.push_back({"voxel type 9",
               [](auto& b, FileHeader&) { put(b, offsetof(FileHeader, voxelType), uint8_t(9)); }});
  c.push_back({"brickLog2 7, dims grown to keep the grid", [](auto& b, FileHeader& h) {
                 put(b, offsetof(FileHeader, brickLog2), uint8_t(7));
                 put(b, offsetof(FileHeader, rootLog2), uint8_t(10));
                 for (int a = 0; a < 3; ++a)
                   put(b, offsetof(FileHeader, dims) + 4 * size_t(a), h.brickGrid[a] * 128u);
               }});
  c.push_back({"rootLog2 31",
               [](auto& b, FileHeader&) { put(b, offsetof(FileHeader, rootLog2), uint8_t(31)); }});
  c.push_back({"rootLog2 40",
               [](auto& b, FileHeader&) { put(b, offsetof(FileHeader, rootLog2), uint8_t(40)); }});
  c.push_back({"leafLog2 0",
               [](auto& b, FileHeader&) { put(b, offsetof(FileHeader, leafLog2), uint8_t(0)); }});
  c.push_back(
      {"dims 2^31 each, grid to match (2^84 bricks), no brick table", [](auto& b, FileHeader&) {
         for (int a = 0; a < 3; ++a) {
           put(b, offsetof(FileHeader, dims) + 4 * size_t(a), 1u << 31);
           put(b, offsetof(FileHeader, brickGrid) + 4 * size_t(a), 1u << 28);
         }
         put(b, offsetof(FileHeader, rootLog2), uint8_t(31));
         for (int f = 0; f < 3; ++f)
           put(b, offsetof(FileHeader, bricks) + 8 * size_t(f), uint64_t(0));
       }});
  c.push_back({"dims 0", [](auto& b, FileHeader&) { put(b, offsetof(FileHeader, dims), 0u); }});
  // Brick index entries.
  const uint64_t bricks = h0.bricks.offset;
  uint64_t firstStored = ~0ull;
  for (uint64_t i = 0; i < h0.bricks.count; ++i) {
    format::BrickRef r;
    std::memcpy(&r, bytes.data() + bricks + i * sizeof(r), sizeof(r));
    if (r.bytes && firstStored == ~0ull) firstStored = i;
  }
  const uint64_t ref = bricks + firstStored * sizeof(format::BrickRef);
  c.push_back({"brick frame size 2^32-1", [=](auto& b, FileHeader&) { put(b, ref + 8, ~0u); }});
  c.push_back({"brick frame offset ~0", [=](auto& b, FileHeader&) { put(b, ref, ~0ull); }});
  c.push_back(
      {"brick frame offset 0, not fill", [=](auto& b, FileHeader&) { put(b, ref, uint64_t(0)); }});
  c.push_back({"brick frame offset into the header",
               [=](auto& b, FileHeader&) { put(b, ref, uint64_t(16)); }});
  for (const auto& frame : std::vector<std::pair<uint64_t, size_t>>{
           {uint64_t(1) << 40, 16}, {~0ull - 2, 16}, {0, 16}, {512, 16}, {64, 64}}) {
    // Plain copies: clang 14 cannot capture structured bindings in a lambda.
    const uint64_t claim = frame.first;
    const size_t raw = frame.second;
    c.push_back(
        {"brick frame claiming " + std::to_string(claim) + " bytes, holding " + std::to_string(raw),
         [=](auto& b, FileHeader&) {
           format::BrickRef r;
           std::memcpy(&r, b.data() + ref, sizeof(r));
           const std::vector<uint8_t> f = craftedFrame(claim, raw);
           if (f.size() > r.bytes) return;
           std::memcpy(b.data() + r.offset, f.data(), f.size());
           put(b, ref + 8, uint32_t(f.size()));
           put(b, ref + 16, XXH3_64bits(f.data(), f.size()));
         }});
  }
  // Node children: looping, out of range, shared (a DAG that would multiply a walk).
  const uint64_t nodes = h0.nodes.offset;
  const uint64_t firstChild = offsetof(format::Node, firstChild);
  c.push_back({"root's children are itself",
               [=](auto& b, FileHeader&) { put(b, nodes + firstChild, 0u); }});
  c.push_back({"root's children past the table",
               [=](auto& b, FileHeader&) { put(b, nodes + firstChild, 1u << 30); }});
  c.push_back({"root's children at 2^32-9",
               [=](auto& b, FileHeader&) { put(b, nodes + firstChild, ~0u - 8); }});
  c.push_back({"every node shares children 1..8, root 2^31", [=](auto& b, FileHeader& h) {
                 put(b, offsetof(FileHeader, rootLog2), uint8_t(31));
                 for (uint64_t i = 0; i + 9 <= h.nodes.count; ++i)
                   put(b, nodes + i * sizeof(format::Node) + firstChild, uint32_t(i + 1));
               }});
  c.push_back({"a leaf points back at the root", [=](auto& b, FileHeader& h) {
                 put(b, nodes + (h.nodes.count - 1) * sizeof(format::Node) + firstChild, 0u);
               }});
  // Selections: block ranges outside the blocks table.
  const uint64_t sel = h0.selections.offset;
  const uint64_t nBlocks = h0.blocks.count;
  for (const auto& range : std::vector<std::pair<uint64_t, uint64_t>>{
           {nBlocks + 1, 0}, {0, nBlocks + 1}, {~0ull, 1}, {2, ~0ull - 1}, {nBlocks, ~0ull}}) {
    const uint64_t begin = range.first, count = range.second;
    c.push_back({"selection blocks [" + std::to_string(begin) + ", +" + std::to_string(count) + ")",
                 [=](auto& b, FileHeader&) {
                   put(b, sel + offsetof(format::SelectionRecord, blockBegin), begin);
                   put(b, sel + offsetof(format::SelectionRecord, blockCount), count);
                 }});
  }
  // Block records that break the SPEC's promises.
  const uint64_t blk = h0.blocks.offset;
  const auto blockField = [=](uint64_t i, size_t field) {
    return blk + i * sizeof(format::BlockRecord) + field;
  };
  c.push_back({"block of size 2^200",
               [=](auto& b, FileHeader&) { put(b, blockField(0, 12), uint8_t(200)); }});
  c.push_back(
      {"block of size 2^7", [=](auto& b, FileHeader&) { put(b, blockField(0, 12), uint8_t(7)); }});
  c.push_back(
      {"block of size 1", [=](auto& b, FileHeader&) { put(b, blockField(0, 12), uint8_t(0)); }});
  c.push_back(
      {"block at x 2^31", [=](auto& b, FileHeader&) { put(b, blockField(0, 0), 1u << 31); }});
  c.push_back({"block misaligned", [=](auto& b, FileHeader&) { put(b, blockField(0, 4), 1u); }});
  if (nBlocks >= 2) {
    c.push_back({"two blocks swapped", [=](auto& b, FileHeader&) {
                   std::vector<uint8_t> t(b.begin() + long(blockField(0, 0)),
                                          b.begin() + long(blockField(1, 0)));
                   std::memmove(b.data() + blockField(0, 0), b.data() + blockField(1, 0),
                                sizeof(format::BlockRecord));
                   std::memcpy(b.data() + blockField(1, 0), t.data(), t.size());
                 }});
    c.push_back({"a block repeated", [=](auto& b, FileHeader&) {
                   std::memmove(b.data() + blockField(1, 0), b.data() + blockField(0, 0),
                                sizeof(format::BlockRecord));
                 }});
    c.push_back({"a block grown over its neighbour", [=](auto& b, FileHeader&) {
                   format::BlockRecord r;
                   std::memcpy(&r, b.data() + blockField(0, 0), sizeof(r));
                   r.log2Size = 6;
                   r.x = r.y = r.z = 0;
                   std::memcpy(b.data() + blockField(0, 0), &r, sizeof(r));
                 }});
  }
  return c;
}

TEST_F(Corruption, HostileFieldsWithMatchingChecksumsGiveAnErrorOrTheSameImage) {
  int total = 0, errors = 0, same = 0;
  std::vector<std::string> sameCases;
  for (const Subject& s : subjects_) {
    for (const Hostile& hc : hostileCases(s.header, s.bytes)) {
      std::vector<uint8_t> b = s.bytes;
      FileHeader h = s.header;
      hc.edit(b, h);
      if (b == s.bytes) continue;  // not applicable to this file
      resealChecksums(b);
      std::string message;
      const Outcome o = outcomeOf(s, b, s.name + ": " + hc.what, &message);
      ++total;
      errors += o == Outcome::kError;
      if (o == Outcome::kSameImage) {
        ++same;
        sameCases.push_back(s.name + ": " + hc.what);
      }
      EXPECT_NE(o, Outcome::kWrongImage) << s.name << ": " << hc.what;
      if (o == Outcome::kError) {
        EXPECT_NE(message.find("case.octv"), std::string::npos) << hc.what << ": " << message;
      }
    }
  }
  std::printf("[ tally    ] hostile fields: %d cases, %d error, %d same image\n", total, errors,
              same);
  for (const std::string& w : sameCases) std::printf("[ tally    ]   same image: %s\n", w.c_str());
}

// ---- The same damage through the tool, as a child process ----

// Every exit is 0 with the intact file's image, or 2, 3 or 4 with no image and no
// temporary left; under 2 GiB of address space and 30 s, never a signal or timeout.
TEST_F(Corruption, OctrenderUnderMemoryAndTimeLimitsFailsCleanly) {
  const Subject& s = subjects_[0];
  const fs::path out = dir_->path() / "cli";
  fs::create_directories(out);
  std::vector<std::pair<std::string, std::vector<uint8_t>>> files;
  files.push_back({"intact", s.bytes});
  std::mt19937_64 rng(99);
  for (int k = 0; k < 2; ++k) {
    std::vector<uint8_t> b = s.bytes;
    const uint64_t at = k < 1 ? rng() % 304 : rng() % b.size();
    b[at] ^= 0x40;
    files.push_back({"flip at " + std::to_string(at), b});
  }
  files.push_back(
      {"cut in half",
       std::vector<uint8_t>(s.bytes.begin(), s.bytes.begin() + long(s.bytes.size() / 2))});
  for (const Hostile& hc : hostileCases(s.header, s.bytes)) {
    const std::string& w = hc.what;
    // The ones that would allocate, loop or overflow if a check were missing.
    if (w.find("claiming 1099511627776") == std::string::npos &&
        w.find("2^84") == std::string::npos && w.find("shares children") == std::string::npos &&
        w.find("swapped") == std::string::npos && w.find("brickLog2 7") == std::string::npos)
      continue;
    std::vector<uint8_t> b = s.bytes;
    FileHeader h = s.header;
    hc.edit(b, h);
    resealChecksums(b);
    files.push_back({hc.what, b});
  }
  std::vector<test::ChildRun> runs;
  for (size_t i = 0; i < files.size(); ++i) {
    const std::string in = (out / ("c" + std::to_string(i) + ".octv")).string();
    test::writeFile(in, files[i].second);
    test::ChildRun r;
    r.argv = {test::tool("octrender"),
              "render",
              in,
              "-o",
              (out / ("c" + std::to_string(i) + ".png")).string(),
              "--size",
              "48x48",
              "--preset",
              "bone",
              "-q"};
    // The children are sanitized too when this test is: no cap for them then.
    r.addressSpaceBytes = kSanitized ? 0 : uint64_t(2) << 30;
    r.timeoutSeconds = 30;
    runs.push_back(r);
  }
  test::runChildren(runs, 2);
  ASSERT_EQ(runs[0].exitCode, 0) << runs[0].out;
  const std::vector<uint8_t> reference = test::readFile((out / "c0.png").string());
  for (size_t i = 1; i < runs.size(); ++i) {
    SCOPED_TRACE(files[i].first);
    const test::ChildRun& r = runs[i];
    const fs::path png = out / ("c" + std::to_string(i) + ".png");
    EXPECT_FALSE(r.timedOut) << "hang";
    if (r.exitCode == 0) {
      EXPECT_EQ(test::readFile(png.string()), reference) << "a wrong image without an error";
    } else {
      EXPECT_TRUE(r.exitCode == 2 || r.exitCode == 3 || r.exitCode == 4)
          << r.exitCode << ": " << r.out;
      EXPECT_NE(r.out.find("octrender: error:"), std::string::npos) << r.out;
      EXPECT_FALSE(fs::exists(png)) << "an image was left";
    }
  }
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_NE(e.path().filename().string()[0], '.') << "temporary left: " << e.path();
  std::printf("[ tally    ] octrender children: %zu runs, exit codes:", runs.size());
  for (const test::ChildRun& r : runs) std::printf(" %d (%.1f s)", r.exitCode, r.seconds);
  std::printf("\n");
}

}  // namespace
}  // namespace octvol
