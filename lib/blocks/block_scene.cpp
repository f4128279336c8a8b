#include "lib/blocks/block_scene.h"

#include <algorithm>
#include <glm/common.hpp>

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

// One block per brick of the volume, in depth-first (Morton) order.
std::vector<format::BlockRecord> everyBrick(const format::OctvFile& file) {
  const glm::u32vec3 g = file.brickGrid();
  const int log2 = file.header().brickLog2;
  std::vector<std::pair<uint64_t, format::BlockRecord>> keyed;
  keyed.reserve(size_t(g.x) * g.y * g.z);
  for (uint32_t z = 0; z < g.z; ++z)
    for (uint32_t y = 0; y < g.y; ++y)
      for (uint32_t x = 0; x < g.x; ++x) {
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
    chosen = everyBrick(file);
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
  bricks_.resize(blocks_.size());
  for (size_t i = 0; i < blocks_.size(); ++i) {
    const format::BlockRecord& b = blocks_[i];
    bricks_[i] = uint32_t(file.brickIndex(glm::u32vec3(b.x, b.y, b.z) >> uint32_t(brickLog2)));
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

std::vector<uint32_t> BlockScene::frontToBack(const glm::dvec3& direction) const {
  return octvol::frontToBack(blocks_, rootLog2_, direction);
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
