#include "lib/rc/block_cache.h"

#include <sys/mman.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <glm/common.hpp>
#include <memory>
#include <new>

#include "format/error.h"

namespace octvol {

namespace {

// Decompressed bricks, converted to float, for the bricks a set of regions needs.
class BrickPool {
 public:
  BrickPool(const format::OctvFile& file, const std::vector<uint8_t>& needed, ExtractStats& stats)
      : file_(file), bricks_(needed.size()) {
    const size_t n = size_t(file.brickSize()) * file.brickSize() * file.brickSize();
    std::vector<uint32_t> list;
    for (uint32_t i = 0; i < needed.size(); ++i)
      if (needed[i]) list.push_back(i);
    tbb::parallel_for(size_t(0), list.size(), [&](size_t k) {
      const uint32_t i = list[k];
      std::vector<uint8_t> raw(file.brickBytes());
      file.readBrick(i, raw.data());
      auto out = std::make_unique<float[]>(n);
      convert(raw.data(), out.get(), n);
      bricks_[i] = std::move(out);
    });
    stats.bricksDecompressed += list.size();
    for (uint32_t i : list)
      if (!(file.bricks()[i].flags & format::kBrickFill))
        stats.bytesDecompressed += file.brickBytes();
  }

  // Value of voxel v, which must lie inside the volume and in a needed brick.
  float at(const glm::ivec3& v) const {
    const int log2 = file_.header().brickLog2;
    const glm::u32vec3 u(v), mask((1u << log2) - 1);
    const float* brick = bricks_[file_.brickIndex(u >> uint32_t(log2))].get();
    const glm::u32vec3 l = u & mask;
    return brick[((size_t(l.z) << log2 | l.y) << log2) | l.x];
  }

 private:
  void convert(const uint8_t* raw, float* out, size_t n) const {
    switch (file_.voxelType()) {
      case format::VoxelType::kUInt8:
        for (size_t i = 0; i < n; ++i) out[i] = float(raw[i]);
        break;
      case format::VoxelType::kUInt16:
        for (size_t i = 0; i < n; ++i) out[i] = float(reinterpret_cast<const uint16_t*>(raw)[i]);
        break;
      case format::VoxelType::kInt16:
        for (size_t i = 0; i < n; ++i) out[i] = float(reinterpret_cast<const int16_t*>(raw)[i]);
        break;
      case format::VoxelType::kFloat32:
        std::copy_n(reinterpret_cast<const float*>(raw), n, out);
        break;
    }
  }

  const format::OctvFile& file_;
  std::vector<std::unique_ptr<float[]>> bricks_;
};

glm::ivec3 clampToVolume(const glm::ivec3& v, const glm::ivec3& dims) {
  return glm::clamp(v, glm::ivec3(0), dims - 1);
}

// Marks the bricks that voxels [lo, hi) (clamped to the volume) fall in.
void markBricks(const format::OctvFile& file, glm::ivec3 lo, glm::ivec3 hi,
                std::vector<uint8_t>& needed) {
  const glm::ivec3 dims(file.dims());
  lo = clampToVolume(lo, dims);
  hi = clampToVolume(hi - 1, dims);
  const int b = int(file.brickSize());
  for (int z = lo.z / b; z <= hi.z / b; ++z)
    for (int y = lo.y / b; y <= hi.y / b; ++y)
      for (int x = lo.x / b; x <= hi.x / b; ++x) needed[file.brickIndex(glm::u32vec3(x, y, z))] = 1;
}

// Fills `out` (origin, dims set) with the values and gradients of clamp(v) for each
// of its voxels v, reading a region one voxel wider on every side.
void fillArrays(const BrickPool& pool, const glm::ivec3& volumeDims, GradientOperator op,
                VoxelArrays& out) {
  const glm::ivec3 wideOrigin = out.origin - 1, wideDims = out.dims + 2;
  thread_local std::vector<float> wide;
  wide.resize(size_t(wideDims.x) * wideDims.y * wideDims.z);
  thread_local std::vector<int> xs;
  xs.resize(size_t(wideDims.x));
  for (int x = 0; x < wideDims.x; ++x)
    xs[size_t(x)] = std::clamp(wideOrigin.x + x, 0, volumeDims.x - 1);
  for (int z = 0; z < wideDims.z; ++z) {
    const int cz = std::clamp(wideOrigin.z + z, 0, volumeDims.z - 1);
    for (int y = 0; y < wideDims.y; ++y) {
      const int cy = std::clamp(wideOrigin.y + y, 0, volumeDims.y - 1);
      float* row = &wide[(size_t(z) * wideDims.y + y) * wideDims.x];
      for (int x = 0; x < wideDims.x; ++x) row[x] = pool.at({xs[size_t(x)], cy, cz});
    }
  }
  const ptrdiff_t sy = wideDims.x, sz = ptrdiff_t(wideDims.x) * wideDims.y;
  for (int z = 0; z < out.dims.z; ++z)
    for (int y = 0; y < out.dims.y; ++y)
      for (int x = 0; x < out.dims.x; ++x) {
        // clamp(v) and its neighbours lie in `wide`.
        const glm::ivec3 w =
            clampToVolume(out.origin + glm::ivec3(x, y, z), volumeDims) - wideOrigin;
        const float* c = &wide[size_t(w.z * sz + w.y * sy + w.x)];
        out.voxels[(size_t(z) * out.dims.y + y) * out.dims.x + x] = {
            *c, gradientAtInterior(c, sy, sz, op)};
      }
}

}  // namespace

VoxelStorage::VoxelStorage(size_t count) {
  constexpr size_t kHuge = size_t(2) << 20;
  bytes_ = (count * sizeof(VoxelSample) + kHuge - 1) / kHuge * kHuge;
  if (bytes_ == 0) return;
  void* p = std::aligned_alloc(kHuge, bytes_);
  if (!p) throw std::bad_alloc();
  madvise(p, bytes_, MADV_HUGEPAGE);  // advice only: fine if refused
  data_.reset(static_cast<VoxelSample*>(p));
}

void VoxelStorage::Free::operator()(VoxelSample* p) const { std::free(p); }

BlockSet::BlockSet(const format::OctvFile& file, std::span<const format::BlockRecord> blocks,
                   GradientOperator op, double supportLo, double supportHi, Extraction when)
    : file_(file), op_(op), records_(blocks.begin(), blocks.end()), blocks_(blocks.size()) {
  // A margin keeps float rounding of the interpolation from reaching the support.
  const float margin = float(1e-3 * (1.0 + std::abs(supportLo) + std::abs(supportHi)));
  transparentLo_ = float(supportLo) - margin;
  transparentHi_ = float(supportHi) + margin;
  for (size_t i = 0; i < records_.size(); ++i) {
    const format::BlockRecord& b = records_[i];
    blocks_[i].origin = glm::ivec3(b.x, b.y, b.z) - 1;
    blocks_[i].dims = glm::ivec3((1 << b.log2Size) + 2);
  }
  if (when == Extraction::kNow) {
    std::vector<uint32_t> all(records_.size());
    for (uint32_t i = 0; i < all.size(); ++i) all[i] = i;
    extract(all);
  }
}

ExtractStats BlockSet::extract(std::span<const uint32_t> indices) {
  const auto start = std::chrono::steady_clock::now();
  ExtractStats done;
  std::vector<uint32_t> todo;
  for (uint32_t i : indices)
    if (!extracted(i)) todo.push_back(i);
  std::sort(todo.begin(), todo.end());
  todo.erase(std::unique(todo.begin(), todo.end()), todo.end());
  if (todo.empty()) return done;
  const glm::ivec3 dims(file_.dims());
  std::vector<uint8_t> needed(file_.bricks().size(), 0);
  size_t total = 0;
  for (uint32_t i : todo) {
    const format::BlockRecord& b = records_[i];
    const glm::ivec3 o(b.x, b.y, b.z);
    const int s = 1 << b.log2Size;
    markBricks(file_, o - 2, o + s + 2, needed);
    total += blocks_[i].count();
  }
  BrickPool pool(file_, needed, done);
  VoxelStorage storage(total);
  auto transparent = std::make_unique<uint8_t[]>(total);
  size_t at = 0;
  for (uint32_t i : todo) {
    blocks_[i].voxels = storage.data() + at;
    blocks_[i].transparentCell = transparent.get() + at;
    at += blocks_[i].count();
  }
  const float lo = transparentLo_, hi = transparentHi_;
  tbb::parallel_for(size_t(0), todo.size(), [&](size_t n) {
    VoxelArrays& a = blocks_[todo[n]];
    fillArrays(pool, dims, op_, a);
    const size_t sy = size_t(a.dims.x), sz = sy * size_t(a.dims.y);
    std::fill_n(a.transparentCell, a.count(), uint8_t(0));
    for (int z = 0; z + 1 < a.dims.z; ++z)
      for (int y = 0; y + 1 < a.dims.y; ++y)
        for (int x = 0; x + 1 < a.dims.x; ++x) {
          const size_t b = size_t(z) * sz + size_t(y) * sy + size_t(x);
          float mn = a.voxels[b].value, mx = mn;
          for (size_t off : {size_t(1), sy, sy + 1, sz, sz + 1, sz + sy, sz + sy + 1}) {
            mn = std::min(mn, a.voxels[b + off].value);
            mx = std::max(mx, a.voxels[b + off].value);
          }
          // NaN corners compare false and leave the cell marked visible.
          a.transparentCell[b] = uint8_t(mx < lo || mn > hi);
        }
  });
  storage_.push_back(std::move(storage));
  transparent_.push_back(std::move(transparent));
  done.blocks = todo.size();
  done.bytesHeld = total * (sizeof(VoxelSample) + 1);
  done.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  stats_.seconds += done.seconds;
  stats_.bricksDecompressed += done.bricksDecompressed;
  stats_.bytesDecompressed += done.bytesDecompressed;
  stats_.blocks += done.blocks;
  stats_.bytesHeld += done.bytesHeld;
  return done;
}

WholeVolume loadWholeVolume(const format::OctvFile& file, GradientOperator op,
                            ExtractStats& stats) {
  const auto start = std::chrono::steady_clock::now();
  const glm::ivec3 dims(file.dims());
  std::vector<uint8_t> needed(file.bricks().size(), 1);
  BrickPool pool(file, needed, stats);
  WholeVolume w;
  const size_t slice = size_t(dims.x) * dims.y;
  w.storage = VoxelStorage(slice * size_t(dims.z));
  w.arrays.origin = glm::ivec3(0);
  w.arrays.dims = dims;
  w.arrays.voxels = w.storage.data();
  // Slice by slice in parallel, each filled like a one-voxel-thick block.
  tbb::parallel_for(0, dims.z, [&](int z) {
    VoxelArrays s;
    s.origin = glm::ivec3(0, 0, z);
    s.dims = glm::ivec3(dims.x, dims.y, 1);
    s.voxels = w.arrays.voxels + slice * size_t(z);
    fillArrays(pool, dims, op, s);
  });
  stats.bytesHeld += w.arrays.count() * sizeof(VoxelSample);
  stats.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return w;
}

}  // namespace octvol
