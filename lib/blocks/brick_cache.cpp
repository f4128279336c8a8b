#include "lib/blocks/brick_cache.h"

#include <sys/mman.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <glm/common.hpp>
#include <glm/vector_relational.hpp>
#include <limits>
#include <new>

#include "format/error.h"
#include "format/voxel_type.h"

namespace octvol {

namespace {

using Clock = std::chrono::steady_clock;

size_t cube(int n) { return size_t(n) * size_t(n) * size_t(n); }

// 64-bit words of a brick's cell flags ((B+2)^3 bits), and of its region flags.
size_t cellWords(int edge) { return (cube(edge + 2) + 63) / 64; }
size_t regionWords(int edge) {
  const int r = (edge + 2 + PaddedBrick::kRegionCells - 1) / PaddedBrick::kRegionCells;
  return (cube(r) + 63) / 64;
}

// Per axis: the padded indices x (0 .. B+3) whose clamped voxel lies in the brick at
// offset d (-1, 0, 1) from this one, as [lo, hi).
struct AxisRun {
  int lo = 0, hi = 0;
};
AxisRun runFor(int origin, int edge, int log2, int dim, int brick, int d) {
  AxisRun r{edge + 4, 0};
  for (int x = 0; x < edge + 4; ++x) {
    const int u = std::clamp(origin - 2 + x, 0, dim - 1);
    if ((u >> log2) == brick + d) {
      r.lo = std::min(r.lo, x);
      r.hi = std::max(r.hi, x + 1);
    }
  }
  if (r.lo >= r.hi) r = {0, 0};
  return r;
}

}  // namespace

uint64_t defaultMemoryBudget() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return uint64_t(1) << 30;
  return uint64_t(pages) * uint64_t(page) / 4;
}

// Pages of their own for the bricks' values: freed, they go back to the system at
// once, so a cache that evicts and reloads all along does not leave the heap as
// large as everything it ever held (as malloc's arenas did: +190 MiB measured).
class PageBuffer {
 public:
  PageBuffer() = default;
  explicit PageBuffer(size_t bytes) : bytes_(bytes) {
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    data_ = static_cast<std::byte*>(p);
  }
  PageBuffer(PageBuffer&& o) noexcept : data_(o.data_), bytes_(o.bytes_) { o.data_ = nullptr; }
  PageBuffer& operator=(PageBuffer&& o) noexcept {
    std::swap(data_, o.data_);
    std::swap(bytes_, o.bytes_);
    return *this;
  }
  ~PageBuffer() { reset(); }
  void reset() {
    if (data_) munmap(data_, bytes_);
    data_ = nullptr;
  }
  std::byte* get() const { return data_; }
  explicit operator bool() const { return data_ != nullptr; }

 private:
  std::byte* data_ = nullptr;
  size_t bytes_ = 0;
};

struct BrickCache::Entry {
  enum class State { kAbsent, kLoading, kReady };
  uint32_t index = 0;
  glm::ivec3 coord{0};
  State state = State::kAbsent;
  int pins = 0;
  uint64_t stamp = 0;  // the prefetch that last wanted it
  uint64_t batch = 0;  // the load() that last built it
  bool inLru = false;
  std::list<Entry*>::iterator lruAt;
  PageBuffer values;
  std::unique_ptr<uint64_t[]> transparent;
  // Gradient tiles, made on first use; tiles[t] is null until tile t is.
  std::unique_ptr<std::atomic<const int16_t*>[]> tiles;
  std::vector<std::unique_ptr<int16_t[]>> tileStore;
  std::mutex gradientMutex;
  uint64_t bytes = 0;  // accounted in stats_.residentBytes
  PaddedBrick view;
  // During load(): the neighbours at offsets (-1..1)^3 that are resident or in
  // the same batch (pinned), else null.
  std::array<Entry*, 27> neighbours{};
};

BrickCache::Pin& BrickCache::Pin::operator=(Pin&& o) noexcept {
  if (this != &o) {
    reset();
    cache_ = o.cache_;
    entry_ = o.entry_;
    o.entry_ = nullptr;
  }
  return *this;
}

void BrickCache::Pin::reset() {
  if (entry_) cache_->release(entry_);
  entry_ = nullptr;
}

const PaddedBrick& BrickCache::Pin::brick() const { return entry_->view; }

const int16_t* BrickCache::Pin::gradientTile(uint32_t t) const {
  const int16_t* g = entry_->tiles[t].load(std::memory_order_acquire);
  return g ? g : cache_->computeTile(*entry_, t);
}

glm::vec3 BrickCache::Pin::gradientAt(int x, int y, int z) const {
  const GradientTiling& g = cache_->tiling_;
  auto at = [&](int c) { return std::min(c, cache_->edge_); };  // voxel B+1: the last tile
  const uint8_t tx = g.tileOf[size_t(at(x))], ty = g.tileOf[size_t(at(y))],
                tz = g.tileOf[size_t(at(z))];
  const int16_t* tile =
      gradientTile((uint32_t(tz) * uint32_t(g.perAxis) + ty) * uint32_t(g.perAxis) + tx);
  const size_t lx = size_t(x - g.first[tx]), ly = size_t(y - g.first[ty]),
               lz = size_t(z - g.first[tz]);
  const int16_t* q = tile + ((lz * size_t(g.voxels[ty]) + ly) * size_t(g.voxels[tx]) + lx) * 3;
  return glm::vec3(float(q[0]), float(q[1]), float(q[2])) * cache_->gradientUnit_;
}

BrickCache::BrickCache(const format::OctvFile& file, const BrickCacheSetup& setup)
    : file_(file), setup_(setup) {
  dims_ = glm::ivec3(file.dims());
  grid_ = glm::ivec3(file.brickGrid());
  log2_ = file.header().brickLog2;
  edge_ = 1 << log2_;
  if (setup_.budgetBytes == 0) setup_.budgetBytes = defaultMemoryBudget();
  // Cells 0 .. B per axis: tile 0 takes 0 .. 8, tile t > 0 the 8 from 8t + 1.
  tiling_.perAxis = edge_ / 8;
  tiling_.tileOf.resize(size_t(edge_) + 1);
  tiling_.localOf.resize(size_t(edge_) + 1);
  for (int t = 0; t < tiling_.perAxis; ++t) {
    const int first = t == 0 ? 0 : 8 * t + 1, cells = t == 0 ? 9 : 8;
    tiling_.first.push_back(first);
    tiling_.voxels.push_back(cells + 1);
    for (int c = first; c < first + cells; ++c) {
      tiling_.tileOf[size_t(c)] = uint8_t(t);
      tiling_.localOf[size_t(c)] = uint8_t(c - first);
    }
  }
  stats_.budgetBytes = setup_.budgetBytes;
  // Either operator's component is a weighted mean of halved differences of two
  // values, so half the value range bounds it.
  const double half = 0.5 * (file.header().valueMax - file.header().valueMin);
  gradientScale_ = std::isfinite(half) && half > 0 ? float(32767.0 / half) : 1.0f;
  gradientUnit_ = 1.0f / gradientScale_;
  // A margin keeps float rounding of the interpolation from reaching the support.
  const double lo = setup_.supportLo, hi = setup_.supportHi;
  const float margin = float(1e-3 * (1.0 + std::abs(lo) + std::abs(hi)));
  transparentLo_ = float(lo) - margin;
  transparentHi_ = float(hi) + margin;
}

BrickCache::~BrickCache() = default;

uint32_t BrickCache::brickOf(const glm::ivec3& v) const {
  return uint32_t(file_.brickIndex(glm::u32vec3(v >> log2_)));
}

size_t BrickCache::transparentWords() const { return 2 * cellWords(edge_) + regionWords(edge_); }

uint64_t BrickCache::brickBytes() const {
  // Values take whole pages (PageBuffer).
  const uint64_t page = uint64_t(sysconf(_SC_PAGESIZE));
  uint64_t n = (cube(edge_ + 4) * format::voxelBytes(file_.voxelType()) + page - 1) / page * page;
  if (setup_.flagTransparent) n += transparentWords() * 8;
  return n + cube(tiling_.perAxis) * sizeof(std::atomic<const int16_t*>);
}

CacheStats BrickCache::stats() const {
  std::lock_guard lock(mutex_);
  CacheStats s = stats_;
  s.residentBytes += pendingBytes_.load(std::memory_order_relaxed);
  s.peakResidentBytes = std::max(s.peakResidentBytes, s.residentBytes);
  s.bricksDecompressed = bricksDecompressed_.load();
  s.bytesDecompressed = bytesDecompressed_.load();
  s.gradientTiles = gradientTiles_.load();
  s.loadSeconds = double(loadNanos_.load()) * 1e-9;
  return s;
}

bool BrickCache::resident(uint32_t index) const {
  std::lock_guard lock(mutex_);
  auto it = entries_.find(index);
  return it != entries_.end() && it->second->state == Entry::State::kReady;
}

BrickCache::Entry* BrickCache::entryFor(uint32_t index) {
  auto& slot = entries_[index];
  if (!slot) {
    if (index >= file_.bricks().size())
      throw FormatError(file_.path() + ": brick " + std::to_string(index) +
                        " is outside the brick table");
    slot = std::make_unique<Entry>();
    slot->index = index;
    const glm::ivec3 g = grid_;
    slot->coord = glm::ivec3(int(index % uint32_t(g.x)), int(index / uint32_t(g.x) % uint32_t(g.y)),
                             int(index / (uint32_t(g.x) * uint32_t(g.y))));
    OCTVOL_CHECK(file_.brickIndex(glm::u32vec3(slot->coord)) == index);
  }
  return slot.get();
}

void BrickCache::account(int64_t bytes) {
  bytes += int64_t(pendingBytes_.exchange(0, std::memory_order_relaxed));
  stats_.residentBytes = uint64_t(int64_t(stats_.residentBytes) + bytes);
  stats_.peakResidentBytes = std::max(stats_.peakResidentBytes, stats_.residentBytes);
}

void BrickCache::evictOver(uint64_t budget) {
  while (stats_.residentBytes > budget && !lru_.empty()) evictLeastRecent();
}

void BrickCache::evictLeastRecent() {
  {
    Entry* e = lru_.back();
    lru_.pop_back();
    e->inLru = false;
    e->values.reset();
    e->transparent.reset();
    e->tiles.reset();
    e->tileStore.clear();
    e->view = PaddedBrick{};
    e->state = Entry::State::kAbsent;
    account(-int64_t(e->bytes));
    e->bytes = 0;
    --stats_.bricksResident;
    ++stats_.bricksEvicted;
  }
}

void BrickCache::release(Entry* e) {
  std::lock_guard lock(mutex_);
  OCTVOL_CHECK(e->pins > 0);
  account(0);  // tiles made meanwhile
  if (--e->pins == 0 && e->state == Entry::State::kReady) {
    lru_.push_front(e);
    e->lruAt = lru_.begin();
    e->inLru = true;
    evictOver(setup_.budgetBytes);
  }
}

void BrickCache::allocate(Entry& e) const {
  e.values = PageBuffer(cube(edge_ + 4) * format::voxelBytes(file_.voxelType()));
  if (setup_.flagTransparent) e.transparent = std::make_unique<uint64_t[]>(transparentWords());
  const size_t tiles = cube(tiling_.perAxis);
  e.tiles = std::make_unique<std::atomic<const int16_t*>[]>(tiles);
  for (size_t t = 0; t < tiles; ++t) e.tiles[t].store(nullptr, std::memory_order_relaxed);
  e.view.origin = e.coord * edge_;
  e.view.edge = edge_;
  e.view.values = e.values.get();
  e.view.transparent = e.transparent.get();
  if (e.transparent) {
    e.view.cellInTransparentRegion = e.transparent.get() + cellWords(edge_);
    e.view.transparentRegions = e.transparent.get() + 2 * cellWords(edge_);
  }
  e.view.tiles = e.tiles.get();
}

BrickCache::Pin BrickCache::acquire(uint32_t index) {
  std::unique_lock lock(mutex_);
  Entry* e = entryFor(index);
  for (;;) {
    if (e->state == Entry::State::kReady) {
      if (e->inLru) {
        lru_.erase(e->lruAt);
        e->inLru = false;
      }
      ++e->pins;
      return Pin(this, e);
    }
    if (e->state == Entry::State::kLoading) {
      loaded_.wait(lock);
      continue;
    }
    break;
  }
  e->state = Entry::State::kLoading;
  e->pins = 1;
  lock.unlock();
  Entry* batch[1] = {e};
  try {
    allocate(*e);
    load(batch, false);
  } catch (...) {
    abandon(batch);  // (the lock was given up before loading)
    throw;
  }
  finishLoading(batch);
  return Pin(this, e);
}

void BrickCache::prefetch(std::span<const uint32_t> indices) {
  std::vector<Entry*> batch;
  {
    std::lock_guard lock(mutex_);
    const uint64_t stamp = ++stamp_, bytes = brickBytes();
    // What this frame wants is kept; what it does not is evicted first.
    std::vector<Entry*> wanted;
    for (uint32_t i : indices) {
      Entry* e = entryFor(i);
      if (e->stamp == stamp) continue;
      e->stamp = stamp;
      wanted.push_back(e);
      if (e->inLru) {
        lru_.erase(e->lruAt);
        lru_.push_front(e);
        e->lruAt = lru_.begin();
      }
    }
    uint64_t need = 0;
    for (Entry* e : wanted)
      if (e->state == Entry::State::kAbsent) {
        if (need + bytes > setup_.budgetBytes) break;
        need += bytes;
        batch.push_back(e);
      }
    while (!lru_.empty() && stats_.residentBytes + need > setup_.budgetBytes &&
           lru_.back()->stamp != stamp)
      evictLeastRecent();
    // Keep only what now fits.
    uint64_t room =
        setup_.budgetBytes > stats_.residentBytes ? setup_.budgetBytes - stats_.residentBytes : 0;
    size_t fit = std::min(batch.size(), size_t(room / bytes));
    batch.resize(fit);
    for (Entry* e : batch) {
      e->state = Entry::State::kLoading;
      e->pins = 1;
    }
  }
  if (batch.empty()) return;
  try {
    tbb::parallel_for(size_t(0), batch.size(), [&](size_t n) { allocate(*batch[n]); });
    load(batch, true);
  } catch (...) {
    abandon(batch);
    throw;
  }
  finishLoading(batch);
  for (Entry* e : batch) release(e);
}

void BrickCache::abandon(std::span<Entry* const> batch) {
  std::lock_guard lock(mutex_);
  for (Entry* e : batch) {
    e->values.reset();
    e->transparent.reset();
    e->tiles.reset();
    e->state = Entry::State::kAbsent;
    e->pins = 0;
  }
  loaded_.notify_all();
}

void BrickCache::finishLoading(std::span<Entry* const> batch) {
  std::lock_guard lock(mutex_);
  for (Entry* e : batch) {
    e->state = Entry::State::kReady;
    e->bytes = brickBytes();
    account(int64_t(e->bytes));
    ++stats_.bricksResident;
    ++stats_.bricksLoaded;
  }
  evictOver(setup_.budgetBytes);
  loaded_.notify_all();
}

namespace {

// Where the voxels of one brick are read from while filling an apron: a padded
// brick's interior, or a raw brick just decompressed.
template <class T>
struct VoxelSource {
  const T* at = nullptr;  // voxel (0, 0, 0) of the brick; null: every voxel is `fill`
  size_t sy = 0, sz = 0;
  T fill{};
  T operator()(int x, int y, int z) const {
    return at ? at[size_t(z) * sz + size_t(y) * sy + size_t(x)] : fill;
  }
};

}  // namespace

void BrickCache::load(std::span<Entry* const> batch, bool parallel) {
  const auto start = Clock::now();
  auto forEach = [&](auto&& f) {
    if (parallel)
      tbb::parallel_for(size_t(0), batch.size(), [&](size_t n) { f(*batch[n]); });
    else
      for (Entry* e : batch) f(*e);
  };
  const int B = edge_, P = B + 4, G = B + 2;
  const size_t rawBytes = file_.brickBytes();
  auto countRead = [&](uint32_t index) {
    bricksDecompressed_.fetch_add(1, std::memory_order_relaxed);
    if (!(file_.bricks()[index].flags & format::kBrickFill))
      bytesDecompressed_.fetch_add(rawBytes, std::memory_order_relaxed);
  };

  format::withVoxelType(file_.voxelType(), [&](auto tag) {
    using T = decltype(tag);
    // (1) Each brick's own voxels into its interior.
    forEach([&](Entry& e) {
      thread_local std::vector<std::byte> raw;
      raw.resize(rawBytes);
      file_.readBrick(e.index, raw.data());
      file_.releaseBrick(e.index);  // the cache holds it now, not the mapping
      countRead(e.index);
      const T* src = reinterpret_cast<const T*>(raw.data());
      T* dst = reinterpret_cast<T*>(e.values.get());
      for (int z = 0; z < B; ++z)
        for (int y = 0; y < B; ++y)
          std::memcpy(&dst[(size_t(z + 2) * P + size_t(y + 2)) * P + 2],
                      &src[(size_t(z) * B + size_t(y)) * B], size_t(B) * sizeof(T));
    });
    // Neighbours that can lend their interiors: resident ones and this batch.
    {
      std::lock_guard lock(mutex_);
      const uint64_t batchId = ++batches_;
      for (Entry* e : batch) e->batch = batchId;
      for (Entry* e : batch)
        for (int d = 0; d < 27; ++d) {
          const glm::ivec3 c = e->coord + glm::ivec3(d % 3 - 1, d / 3 % 3 - 1, d / 9 - 1);
          e->neighbours[size_t(d)] = nullptr;
          if (d == 13 || glm::any(glm::lessThan(c, glm::ivec3(0))) ||
              glm::any(glm::greaterThanEqual(c, grid_)))
            continue;
          auto it = entries_.find(uint32_t(file_.brickIndex(glm::u32vec3(c))));
          if (it == entries_.end()) continue;
          Entry* n = it->second.get();
          const bool inBatch = n->state == Entry::State::kLoading && n->batch == batchId;
          if (n->state == Entry::State::kReady) {
            if (n->inLru) {
              lru_.erase(n->lruAt);
              n->inLru = false;
            }
            ++n->pins;
            e->neighbours[size_t(d)] = n;
          } else if (inBatch) {
            e->neighbours[size_t(d)] = n;
          }
        }
    }
    auto unpinNeighbours = [&] {
      for (Entry* e : batch)
        for (Entry*& n : e->neighbours) {
          if (n && n->state == Entry::State::kReady) release(n);
          n = nullptr;
        }
    };
    try {
      // (2) Aprons, and voxels past the volume's edge, from the clamped voxels'
      // bricks; (3) the transparency flags.
      forEach([&](Entry& e) {
        T* dst = reinterpret_cast<T*>(e.values.get());
        const glm::ivec3 o = e.coord * B;
        thread_local std::vector<std::byte> raw;
        for (int d = 0; d < 27; ++d) {
          const glm::ivec3 off(d % 3 - 1, d / 3 % 3 - 1, d / 9 - 1);
          AxisRun r[3];
          bool empty = false;
          for (int a = 0; a < 3; ++a) {
            r[a] = runFor(o[a], B, log2_, dims_[a], e.coord[a], off[a]);
            empty |= r[a].lo >= r[a].hi;
          }
          if (empty) continue;
          const glm::ivec3 nc = e.coord + off;
          // The brick's own voxels inside the volume are already in place (and may
          // be read by a neighbour meanwhile): only its out-of-volume part is left.
          if (d == 13 && glm::all(glm::greaterThan(o, glm::ivec3(0))) &&
              glm::all(glm::lessThan(o + B, dims_)))
            continue;
          VoxelSource<T> src;
          if (d == 13) {
            src = {dst + (size_t(2) * P + 2) * P + 2, size_t(P), size_t(P) * P};
          } else if (Entry* n = e.neighbours[size_t(d)]) {
            src = {reinterpret_cast<const T*>(n->values.get()) + (size_t(2) * P + 2) * P + 2,
                   size_t(P), size_t(P) * P};
          } else {
            const uint32_t index = uint32_t(file_.brickIndex(glm::u32vec3(nc)));
            countRead(index);
            if (file_.bricks()[index].flags & format::kBrickFill) {
              src.fill = T(file_.header().background);  // representable (checked at open)
            } else {
              raw.resize(rawBytes);
              file_.readBrick(index, raw.data());
              file_.releaseBrick(index);
              src = {reinterpret_cast<const T*>(raw.data()), size_t(B), size_t(B) * B};
            }
          }
          const glm::ivec3 no = nc * B;
          // The source x of each padded x of the run (clamped, in the source brick).
          int sx[132 + 4];
          for (int x = r[0].lo; x < r[0].hi; ++x)
            sx[x] = std::clamp(o.x - 2 + x, 0, dims_.x - 1) - no.x;
          for (int z = r[2].lo; z < r[2].hi; ++z) {
            const int vz = o.z - 2 + z, uz = std::clamp(vz, 0, dims_.z - 1);
            for (int y = r[1].lo; y < r[1].hi; ++y) {
              const int vy = o.y - 2 + y, uy = std::clamp(vy, 0, dims_.y - 1);
              T* __restrict row = &dst[(size_t(z) * P + size_t(y)) * P];
              if (!src.at) {
                std::fill(row + r[0].lo, row + r[0].hi, src.fill);
                continue;
              }
              const T* __restrict from =
                  src.at + size_t(uz - no.z) * src.sz + size_t(uy - no.y) * src.sy;
              const bool rowInside = vz == uz && vy == uy;
              for (int x = r[0].lo; x < r[0].hi; ++x) {
                // The brick's own voxels inside the volume are already in place.
                if (d == 13 && rowInside && o.x - 2 + x == sx[x] + no.x) continue;
                row[x] = from[sx[x]];
              }
            }
          }
        }
        if (e.transparent) {
          // Each cell's corner minimum and maximum, by pairs along x, then y, then
          // z (cell (x, y, z) has its low corner at padded voxel (x+1, y+1, z+1)).
          // In the voxel type: min and max are exact in it, and narrow types go
          // many to a vector instruction.
          thread_local std::vector<T> mnStore, mxStore;
          const size_t n = size_t(P) * P * P, sy = size_t(P), sz = sy * P;
          mnStore.resize(n);
          mxStore.resize(n);
          // Plain restrict pointers: through the vectors, every byte store could
          // alias their own data pointers, and nothing would vectorize.
          T* __restrict mn = mnStore.data();
          T* __restrict mx = mxStore.data();
          const T* __restrict v = dst;
          for (size_t i = 0; i + 1 < n; ++i) {
            mn[i] = std::min(v[i], v[i + 1]);
            mx[i] = std::max(v[i], v[i + 1]);
          }
          for (size_t i = 0; i + sy < n; ++i) {
            mn[i] = std::min(mn[i], mn[i + sy]);
            mx[i] = std::max(mx[i], mx[i + sy]);
          }
          for (size_t i = 0; i + sz < n; ++i) {
            mn[i] = std::min(mn[i], mn[i + sz]);
            mx[i] = std::max(mx[i], mx[i + sz]);
          }
          // A flag per padded voxel (vectorized), then the cells' bits packed.
          thread_local std::vector<uint8_t> flagStore;
          flagStore.resize(n);
          uint8_t* __restrict flag = flagStore.data();
          const float lo = transparentLo_, hi = transparentHi_;
          // (A NaN corner makes every value in the cell NaN, which no transfer
          // function shows: flagged or not, no pixel changes.)
          const float zeroBelow = setup_.zeroBelow, zeroAbove = setup_.zeroAbove;
          for (size_t i = 0; i < n; ++i) {
            const float a = float(mn[i]), b = float(mx[i]);
            flag[i] = uint8_t((b < lo) | (a > hi) |
                              ((mn[i] == mx[i]) & ((a <= zeroBelow) | (a >= zeroAbove))));
          }
          uint64_t* bits = e.transparent.get();
          std::fill_n(bits, transparentWords(), uint64_t(0));
          // Regions start all transparent; any visible cell clears its region's bit.
          const int R = e.view.regionStride(), K = PaddedBrick::kRegionCells;
          uint64_t* regions = bits + 2 * cellWords(edge_);
          for (size_t r = 0; r < cube(R); ++r) regions[r >> 6] |= uint64_t(1) << (r & 63);
          size_t cell = 0;
          for (int z = 0; z < G; ++z)
            for (int y = 0; y < G; ++y) {
              const uint8_t* row = &flag[(size_t(z + 1) * P + size_t(y + 1)) * P + 1];
              const size_t regionRow = (size_t(z / K) * size_t(R) + size_t(y / K)) * size_t(R);
              for (int x = 0; x < G; ++x, ++cell) {
                bits[cell >> 6] |= uint64_t(row[x]) << (cell & 63);
                if (!row[x]) {
                  const size_t r = regionRow + size_t(x / K);
                  regions[r >> 6] &= ~(uint64_t(1) << (r & 63));
                }
              }
            }
          // Each cell's copy of its region's bit, where a ray reads it (one test at
          // the cell's own index, no region arithmetic per sample).
          uint64_t* inRegion = bits + cellWords(edge_);
          cell = 0;
          for (int z = 0; z < G; ++z)
            for (int y = 0; y < G; ++y) {
              const size_t regionRow = (size_t(z / K) * size_t(R) + size_t(y / K)) * size_t(R);
              for (int x = 0; x < G; ++x, ++cell) {
                const size_t r = regionRow + size_t(x / K);
                inRegion[cell >> 6] |= (regions[r >> 6] >> (r & 63) & 1) << (cell & 63);
              }
            }
        }
      });
    } catch (...) {
      unpinNeighbours();
      throw;
    }
    unpinNeighbours();
  });
  loadNanos_.fetch_add(
      uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - start).count()),
      std::memory_order_relaxed);
}

const int16_t* BrickCache::computeTile(Entry& e, uint32_t t) {
  std::lock_guard guard(e.gradientMutex);
  if (const int16_t* done = e.tiles[t].load(std::memory_order_acquire)) return done;
  const auto start = Clock::now();
  const GradientTiling& tl = tiling_;
  const int n = tl.perAxis;
  const glm::ivec3 tc(int(t % uint32_t(n)), int(t / uint32_t(n) % uint32_t(n)),
                      int(t / uint32_t(n * n)));
  const glm::ivec3 o = e.view.origin;
  const int P = edge_ + 4;
  // Cell voxel v (0 .. B+1) takes the gradient of clamp(origin - 1 + v), at cell
  // voxel map(v): v itself away from the volume's edge. The box of values read: the
  // mapped voxels of this tile and one more on each side.
  glm::ivec3 first(0), count(0), lo(0), hi(0);
  thread_local std::vector<int> map[3];
  for (int a = 0; a < 3; ++a) {
    first[a] = tl.first[size_t(tc[a])];
    count[a] = tl.voxels[size_t(tc[a])];
    lo[a] = 1 << 30;
    hi[a] = -1;
    map[a].clear();
    for (int v = first[a]; v < first[a] + count[a]; ++v) {
      const int m = std::clamp(o[a] - 1 + v, 0, dims_[a] - 1) - (o[a] - 1);
      map[a].push_back(m);
      lo[a] = std::min(lo[a], m);
      hi[a] = std::max(hi[a], m);
    }
  }
  // Cell voxel m sits at padded voxel m + 1; the box starts one before lo.
  const glm::ivec3 box = hi - lo + 3;
  thread_local std::vector<float> f, gx, gy, gz;
  const size_t size = size_t(box.x) * size_t(box.y) * size_t(box.z);
  f.resize(size);
  gx.resize(size);
  gy.resize(size);
  gz.resize(size);
  format::withVoxelType(file_.voxelType(), [&](auto tag) {
    using T = decltype(tag);
    const T* v = static_cast<const T*>(e.view.values);
    size_t k = 0;
    for (int z = 0; z < box.z; ++z)
      for (int y = 0; y < box.y; ++y) {
        const T* row = &v[(size_t(lo.z + z) * P + size_t(lo.y + y)) * P + size_t(lo.x)];
        for (int x = 0; x < box.x; ++x) f[k++] = float(row[x]);
      }
  });
  gradientsOfBox(f.data(), box, setup_.gradient, gx.data(), gy.data(), gz.data());
  const float scale = gradientScale_;
  // Rounded half away from zero (no libm call in the loop).
  auto quantize = [&](float g) {
    const float q = std::clamp(g * scale, -32767.0f, 32767.0f);
    return int16_t(q >= 0.0f ? q + 0.5f : q - 0.5f);
  };
  // One int16 of padding: a sampler reads a corner's 3 components as 4.
  auto store = std::make_unique<int16_t[]>(size_t(count.x) * count.y * count.z * 3 + 1);
  store[size_t(count.x) * count.y * count.z * 3] = 0;
  int16_t* q = store.get();
  for (int z = 0; z < count.z; ++z)
    for (int y = 0; y < count.y; ++y) {
      const size_t row = (size_t(map[2][size_t(z)] - lo.z + 1) * size_t(box.y) +
                          size_t(map[1][size_t(y)] - lo.y + 1)) *
                         size_t(box.x);
      for (int x = 0; x < count.x; ++x, q += 3) {
        const size_t i = row + size_t(map[0][size_t(x)] - lo.x + 1);
        q[0] = quantize(gx[i]);
        q[1] = quantize(gy[i]);
        q[2] = quantize(gz[i]);
      }
    }
  const int16_t* result = store.get();
  const uint64_t extra = (uint64_t(count.x) * count.y * count.z * 3 + 1) * sizeof(int16_t);
  gradientTiles_.fetch_add(1, std::memory_order_relaxed);
  loadNanos_.fetch_add(
      uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - start).count()),
      std::memory_order_relaxed);
  // The brick is pinned (so not evicted meanwhile): its bytes grow here and reach
  // the budget's account when the cache next takes its lock (no lock per tile).
  e.tileStore.push_back(std::move(store));
  e.bytes += extra;
  pendingBytes_.fetch_add(extra, std::memory_order_relaxed);
  e.tiles[t].store(result, std::memory_order_release);
  return result;
}

}  // namespace octvol
