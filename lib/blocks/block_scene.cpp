#include "lib/blocks/block_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

#include "format/error.h"
#include "format/morton.h"
#include "lib/blocks/block_order.h"

namespace octvol {

namespace {

// Appends `b`, or (when larger than a brick) its octants of brick size in
// depth-first order, so that the list stays depth-first.
void splitToBricks(const format::BlockRecord& b, int brickLog2,
                   std::vector<format::BlockRecord>& out) {
  if (b.log2Size <= brickLog2) {
    out.push_back(b);
    return;
  }
  const uint32_t h = 1u << (b.log2Size - 1);
  for (uint32_t c = 0; c < 8; ++c) {
    format::BlockRecord child = b;
    child.x += (c & 1) * h;
    child.y += (c >> 1 & 1) * h;
    child.z += (c >> 2 & 1) * h;
    child.log2Size = uint8_t(b.log2Size - 1);
    splitToBricks(child, brickLog2, out);
  }
}

// Bytes the reference's per-brick lists take in all: the keyed list sorted here,
// the scene's blocks and bricks, and a frame's order, footprints and flags.
constexpr uint64_t kReferenceBytesPerBrick = 160;

// The lists must be whole for a frame, unlike bricks, which stream through the
// cache under any budget: a budget below this still renders (streaming bricks).
constexpr uint64_t kListBudgetFloor = uint64_t(64) << 20;

std::string inUnits(uint64_t bytes) {
  char text[32];
  if (bytes >= uint64_t(1) << 30)
    std::snprintf(text, sizeof(text), "%.1f GiB", double(bytes) / double(uint64_t(1) << 30));
  else
    std::snprintf(text, sizeof(text), "%.1f MiB", double(bytes) / double(uint64_t(1) << 20));
  return text;
}

// One block per brick of the volume meeting `clip`, in depth-first (Morton) order.
// Throws UsageError, before allocating, when their lists would exceed `budget` (or
// kListBudgetFloor, if larger).
std::vector<format::BlockRecord> everyBrick(const format::OctvFile& file, const ClipBox& clip,
                                            uint64_t budget) {
  const glm::u32vec3 g = file.brickGrid();
  const int log2 = file.header().brickLog2;
  const double edge = double(1u << log2);
  // Bricks whose voxel box [b B - 0.5, (b + 1) B - 0.5) meets the clip box.
  glm::u32vec3 lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = uint32_t(std::clamp(std::floor((double(clip.lo[a]) + 0.5) / edge), 0.0, double(g[a])));
    hi[a] = uint32_t(std::clamp(std::ceil((double(clip.hi[a]) + 0.5) / edge), 0.0, double(g[a])));
  }
  const uint64_t count = uint64_t(hi.x - std::min(lo.x, hi.x)) * (hi.y - std::min(lo.y, hi.y)) *
                         (hi.z - std::min(lo.z, hi.z));
  const uint64_t limit = std::max(budget, kListBudgetFloor);
  if (count * kReferenceBytesPerBrick > limit)
    throw UsageError("rendering this frame needs " + inUnits(count * kReferenceBytesPerBrick) +
                     " (the reference's list of " + std::to_string(count) +
                     " bricks, every brick of the volume), more than the memory budget of " +
                     inUnits(limit) + "; raise --memory or render a --subvolume");
  std::vector<std::pair<uint64_t, format::BlockRecord>> keyed;
  keyed.reserve(count);
  for (uint32_t z = lo.z; z < hi.z; ++z)
    for (uint32_t y = lo.y; y < hi.y; ++y)
      for (uint32_t x = lo.x; x < hi.x; ++x) {
        format::BlockRecord r{};
        r.x = x << log2;
        r.y = y << log2;
        r.z = z << log2;
        r.log2Size = uint8_t(log2);
        keyed.push_back({format::mortonKey(r.x, r.y, r.z), r});
      }
  std::sort(keyed.begin(), keyed.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<format::BlockRecord> out;
  out.reserve(keyed.size());
  for (const auto& k : keyed) out.push_back(k.second);
  return out;
}

}  // namespace

BlockScene::BlockScene(const format::OctvFile& file, const BlockSceneSetup& setup)
    : file_(file),
      clip_(subvolumeClip(file.dims(), setup.subvolumeLo, setup.subvolumeHi)),
      rootLog2_(file.header().rootLog2) {
  const int brickLog2 = file.header().brickLog2;
  std::vector<format::BlockRecord> chosen;
  if (setup.wholeVolume) {
    chosen =
        everyBrick(file, clip_, setup.memoryBudget ? setup.memoryBudget : defaultMemoryBudget());
    note_ = "reference: the whole volume, no octree selection";
  } else {
    ChosenSelection c = chooseSelection(file, setup.selection, setup.supportLo, setup.supportHi);
    chosen = std::move(c.blocks);
    note_ = std::move(c.note);
    coversSupport_ = c.coversSupport;
    // The scene keeps its own blocks; what choosing read of the tables (all the nodes,
    // when it derived them) need not stay resident.
    file.releaseTables();
  }
  std::vector<format::BlockRecord> split;
  split.reserve(chosen.size());
  for (const format::BlockRecord& b : chosen) splitToBricks(b, brickLog2, split);
  // Only blocks meeting the subvolume, still in depth-first order.
  blocks_ = blocksMeeting(split, clip_);
  selected_ = setup.wholeVolume ? blocks_.size() : blocksMeeting(chosen, clip_).size();
  if (setup.share) {
    const BlockShare& share = *setup.share;
    OCTVOL_CHECK(share.count >= 1 && share.index >= 0 && share.index < share.count);
    partition_ = std::make_unique<BlockPartition>(blocks_, clip_, brickLog2,
                                                  glm::ivec3(file.brickGrid()), share.count);
    // This part's blocks, still in depth-first order.
    const BrickBox& mine = partition_->box(share.index);
    std::erase_if(blocks_, [&](const format::BlockRecord& b) {
      return !mine.contains(glm::ivec3(int(b.x), int(b.y), int(b.z)) >> brickLog2);
    });
  }
  bricks_.resize(blocks_.size());
  for (size_t i = 0; i < blocks_.size(); ++i) {
    const format::BlockRecord& b = blocks_[i];
    bricks_[i] = uint32_t(file.brickIndex(glm::u32vec3(b.x, b.y, b.z) >> uint32_t(brickLog2)));
  }
  if (setup.wholeVolume) {
    // Blocks every voxel of whose padded brick (it and its neighbours) is the
    // background: a sample there is exactly the background value.
    const std::span<const format::BrickRef> refs = file.bricks();
    const glm::ivec3 grid(file.brickGrid());
    auto fill = [&](const glm::ivec3& c) {
      if (glm::any(glm::lessThan(c, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(c, grid)))
        return true;  // past the volume: clamped to the bricks inside
      return (refs[file.brickIndex(glm::u32vec3(c))].flags & format::kBrickFill) != 0;
    };
    background_.resize(blocks_.size());
    for (size_t i = 0; i < blocks_.size(); ++i) {
      const glm::ivec3 c =
          glm::ivec3(blocks_[i].x, blocks_[i].y, blocks_[i].z) >> glm::ivec3(brickLog2);
      bool all = true;
      for (int d = 0; d < 27 && all; ++d)
        all = fill(c + glm::ivec3(d % 3 - 1, d / 3 % 3 - 1, d / 9 - 1));
      background_[i] = all;
    }
  }
  BrickCacheSetup cs;
  cs.budgetBytes = setup.memoryBudget;
  cs.gradient = setup.gradient;
  cs.flagTransparent = !setup.wholeVolume;
  cs.supportLo = setup.supportLo;
  cs.supportHi = setup.supportHi;
  cs.zeroBelow = setup.zeroBelow;
  cs.zeroAbove = setup.zeroAbove;
  cache_ = std::make_unique<BrickCache>(file, cs);
}

std::vector<uint32_t> BlockScene::frontToBack(const RaySource& rays) const {
  return octvol::frontToBack(blocks_, rootLog2_, rays);
}

std::vector<uint32_t> BlockScene::bricksOf(const std::vector<uint32_t>& blocks) const {
  std::vector<uint32_t> out;
  std::vector<uint8_t> seen;
  for (uint32_t b : blocks) {
    const uint32_t k = bricks_[b];
    if (k >= seen.size()) seen.resize(size_t(k) + 1, 0);
    if (seen[k]) continue;
    seen[k] = 1;
    out.push_back(k);
  }
  return out;
}

}  // namespace octvol
