// The fixed-layout records of a .octv file, used in place through mmap.
//
// Every record is a plain struct of fixed-width little-endian fields; each field's
// offset is in its comment and static_asserts pin size and alignment, so a reader
// can cast mapped bytes without parsing (NanoVDB's GridData is the model). The
// directory (FileHeader) sits in the HDF5 user block at byte 0; the tables it points
// to are ordinary contiguous HDF5 datasets, and the bricks are the chunks of the
// /voxels dataset. SPEC.md states the same layout in prose.
#pragma once

#include <cstddef>
#include <cstdint>

namespace octvol::format {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the .octv tables are little-endian and are used in place");

// Size of the HDF5 user block that holds the FileHeader; the HDF5 superblock follows.
inline constexpr uint64_t kUserBlockSize = 4096;

enum class VoxelType : uint8_t { kUInt8 = 1, kUInt16 = 2, kInt16 = 3, kFloat32 = 4 };

// The unit of world coordinates and of the spacing (format 1.3's WorldExtension).
enum class SpaceUnit : uint8_t { kUnknown = 0, kMetre = 1, kMillimetre = 2, kMicrometre = 3 };

// Where a table lies in the file: a contiguous HDF5 dataset's raw data.
struct TableRef {
  uint64_t offset;  //  0: byte offset from the start of the file (0 when count == 0)
  uint64_t bytes;   //  8: count * record size
  uint64_t count;   // 16: number of records
};
static_assert(sizeof(TableRef) == 24 && alignof(TableRef) == 8);

// Octree node. The eight children of a node are stored together (paper Figure 1);
// child c covers the octant whose offset is ((c & 1), (c >> 1 & 1), (c >> 2 & 1))
// times half the node's size, in x, y, z.
struct Node {
  float min;            //  0: smallest non-NaN in-volume voxel value of the subtree;
                        //     NaN if all are NaN, +inf for an outside node
  float max;            //  4: largest such value; NaN if all NaN, -inf outside
  uint32_t firstChild;  //  8: index of the first of 8 children, kNoChildren for none
  uint32_t flags;       // 12: NodeFlags
};
static_assert(sizeof(Node) == 16 && alignof(Node) == 4);
inline constexpr uint32_t kNoChildren = 0xFFFFFFFFu;

enum NodeFlags : uint32_t {
  kNodeOutside = 1u << 0,      // entirely outside the volume: no voxels, no children
  kNodeHomogeneous = 1u << 1,  // every in-volume voxel equals min (== max): no children
  kNodeHasNaN = 1u << 2,       // the subtree holds NaN voxels (float volumes)
  kNodeAllNaN = 1u << 3,       // every in-volume voxel is NaN (min and max are NaN)
};

// One brick = one chunk of /voxels, brickSize^3 voxels, x fastest. Bricks are
// indexed x fastest over the brick grid: i = bx + nbx * (by + nby * bz).
struct BrickRef {
  uint64_t offset;    //  0: file offset of the zstd frame (0 for a fill brick)
  uint32_t bytes;     //  8: compressed size in bytes (0 for a fill brick)
  uint32_t flags;     // 12: BrickFlags
  uint64_t checksum;  // 16: XXH3-64 of the compressed bytes
};
static_assert(sizeof(BrickRef) == 24 && alignof(BrickRef) == 8);

enum BrickFlags : uint32_t {
  kBrickFill = 1u << 0,      // every voxel equals the background: no chunk stored
  kBrickConstant = 1u << 1,  // every voxel equals one value other than the background
};

// Block sizes are powers of two 2^k, k in [kMinBlockLog2, kMaxBlockLog2].
inline constexpr int kMinBlockLog2 = 1;
inline constexpr int kMaxBlockLog2 = 6;
inline constexpr int kRatioSlots = 8;  // ratio[k] for block size 2^k, k < 8

// One selection (an intensity range), with its r_i and statistics.
struct SelectionRecord {
  char name[32];                        //   0: NUL-padded UTF-8
  double lo;                            //  32: range, inclusive, in stored voxel units
  double hi;                            //  40
  float ratio[kRatioSlots];             //  48: r for size 2^k; 0 = never a block
  uint64_t blockBegin;                  //  80: first record in the blocks table
  uint64_t blockCount;                  //  88
  uint64_t blocksPerLog2[kRatioSlots];  //  96: number of blocks of size 2^k
  uint64_t nonEmptyVoxels;              // 160: voxels that are not empty (the rule in SPEC.md)
  uint64_t coveredVoxels;               // 168: in-volume voxels inside the blocks
  uint64_t reserved[2];                 // 176
};
static_assert(sizeof(SelectionRecord) == 192 && alignof(SelectionRecord) == 8);

// A block: the octant of size 2^log2Size at origin (x, y, z), in voxels. Blocks of
// one selection are stored in octree depth-first order (children 0..7), so every
// octant's blocks are one contiguous run.
struct BlockRecord {
  uint32_t x;        //  0
  uint32_t y;        //  4
  uint32_t z;        //  8
  uint8_t log2Size;  // 12
  uint8_t pad[3];    // 13: zero
};
static_assert(sizeof(BlockRecord) == 16 && alignof(BlockRecord) == 4);

// The tables the header points to, in header order: the index of each one's checksum.
enum TableIndex : int {
  kTableNodes,
  kTableBricks,
  kTableSelections,
  kTableBlocks,
  kTableProvenance,
  kTableCount
};

// The directory: at byte 0 of the file, in the HDF5 user block.
struct FileHeader {
  char magic[8];          //   0: kMagic
  uint16_t major;         //   8
  uint16_t minor;         //  10
  uint32_t headerBytes;   //  12: sizeof(FileHeader)
  uint64_t fileBytes;     //  16: size of the whole file (catches truncation)
  uint32_t dims[3];       //  24: voxels in x, y, z
  uint8_t voxelType;      //  36: VoxelType
  uint8_t brickLog2;      //  37: brick edge = 2^brickLog2
  uint8_t leafLog2;       //  38: octree leaf edge = 2^leafLog2
  uint8_t rootLog2;       //  39: root edge = 2^rootLog2 >= every dim
  double spacing[3];      //  40: voxel spacing in x, y, z (mm where the input says so)
  double sclSlope;        //  64: physical = stored * sclSlope + sclInter (NIfTI)
  double sclInter;        //  72
  double background;      //  80: the fill value; fill bricks hold only this
  double valueMin;        //  88: smallest non-NaN voxel value
  double valueMax;        //  96: largest non-NaN voxel value
  uint64_t nanVoxels;     // 104: number of NaN voxels (float32 only)
  uint32_t brickGrid[3];  // 112: bricks in x, y, z
  uint32_t zstdLevel;     // 124
  TableRef nodes;         // 128: Node records, root first
  TableRef bricks;        // 152: BrickRef records
  TableRef selections;    // 176: SelectionRecord records
  TableRef blocks;        // 200: BlockRecord records of all selections
  TableRef provenance;    // 224: UTF-8 JSON bytes (count = bytes)
  uint64_t tableChecksums[kTableCount];  // 248: XXH3-64 of each table's bytes, TableIndex
                                         //      order (format 1.1; zero in 1.0)
  uint64_t reserved;                     // 288: zero
  uint64_t checksum;                     // 296: XXH3-64 of bytes [0, 296)
};
static_assert(sizeof(FileHeader) == 304 && alignof(FileHeader) == 8);
static_assert(offsetof(FileHeader, tableChecksums) == 248 && offsetof(FileHeader, reserved) == 288);
static_assert(offsetof(FileHeader, checksum) == 296);

// ---- Format 1.2: the resolution pyramid ----------------------------------------

// How a voxel of level k+1 is made from the (up to) 2x2x2 voxels of level k under it.
enum class Reduction : uint8_t {
  kMean = 1,  // the mean of the non-NaN voxels, rounded to nearest for integer types
  kMax = 2,   // the largest non-NaN voxel (labels, vessels, MIP)
  kMode = 3,  // the most frequent value, the smallest of equals (labels)
};

// Level k >= 1 of the pyramid: a volume of its own, half of level k-1 per axis
// (odd sizes rounded up), voxel (i, j, k) covering voxels [2^k i, 2^k (i+1)) of
// level 0 per axis. Same brick, leaf and voxel type as level 0; its own octree,
// bricks (the chunks of /levels/<k>/voxels) and selections.
struct LevelRecord {
  uint32_t dims[3];                           //   0: ceil(level-0 dims / 2^level)
  uint32_t brickGrid[3];                      //  12: ceil(dims / B)
  uint8_t level;                              //  24: k (1 for the first record, then 2, ...)
  uint8_t rootLog2;                           //  25: root edge of this level's octree
  uint8_t reduction;                          //  26: Reduction
  uint8_t pad[5];                             //  27: zero
  TableRef nodes;                             //  32: /levels/<k>/nodes
  TableRef bricks;                            //  56: /levels/<k>/bricks
  TableRef selections;                        //  80: /levels/<k>/selections
  TableRef blocks;                            // 104: /levels/<k>/blocks
  uint64_t tableChecksums[kTableProvenance];  // 128: XXH3-64 of nodes, bricks, selections, blocks
};
static_assert(sizeof(LevelRecord) == 160 && alignof(LevelRecord) == 8);

// Bytes [304, 344) of the user block from format 1.2 on (FileHeader::headerBytes = 344):
// where the pyramid's level table lies. Readers of 1.0 and 1.1 ignore it.
struct HeaderExtension {
  TableRef levels;          // 304: LevelRecord records, levels 1, 2, ... (none: count 0)
  uint64_t levelsChecksum;  // 328: XXH3-64 of the level table's bytes
  uint64_t checksum;        // 336: XXH3-64 of bytes [304, 336)
};
static_assert(sizeof(HeaderExtension) == 40 && alignof(HeaderExtension) == 8);
inline constexpr uint32_t kHeaderExtensionOffset = 304;

// Bytes [344, 456) of the user block from format 1.3 on (FileHeader::headerBytes = 456):
// where the volume lies in the world. Readers of 1.0 .. 1.2 ignore it.
struct WorldExtension {
  double affine[12];  // 344: world = A (i, j, k, 1) for voxel centre (i, j, k) of level 0:
                      //      the 3x4 matrix A, row-major; RAS+ as NIfTI has it
  uint8_t spaceUnit;  // 440: SpaceUnit of the world and of FileHeader::spacing
  uint8_t oriented;   // 441: 1 when the input stated an orientation (NIfTI sform or qform,
                      //      DICOM, NRRD space directions, an affine given); 0 when A is the
                      //      default diag(spacing) with zero origin
  uint8_t pad[6];     // 442: zero
  uint64_t checksum;  // 448: XXH3-64 of bytes [344, 448)
};
static_assert(sizeof(WorldExtension) == 112 && alignof(WorldExtension) == 8);
inline constexpr uint32_t kWorldExtensionOffset = 344;
inline constexpr int kMaxLevels = 32;  // level 0 and at most 31 coarser ones

// ---- Format 1.4: what the values are, and how they are spread ------------------

// What a voxel value means. Every level of the pyramid is of level 0's kind.
enum class ContentKind : uint8_t {
  kIntensity = 0,  // a measurement (CT, MRI, microscopy): values compare and average
  kLabels = 1,     // a label map: each value names a segment, 0 the unlabelled voxels
};

// Bytes [456, 536) of the user block from format 1.4 on (FileHeader::headerBytes = 536):
// the content kind and where level 0's value histogram lies (format/value_histogram.h
// states its rule). Readers of 1.0 .. 1.3 ignore it.
struct ValueExtension {
  uint8_t content;             // 456: ContentKind
  uint8_t counted;             // 457: 1 when the histogram and the counts below were made;
                               //      0 when not (every field below is then zero)
  uint8_t pad[2];              // 458: zero
  int32_t log2BinWidth;        // 460: bins are 2^log2BinWidth wide (>= 0 for integer types)
  int64_t firstBin;            // 464: bin 0 holds the values v with floor(v / width) = firstBin
  TableRef histogram;          // 472: /histogram: u64 voxel counts of bins 0, 1, ... (record 8)
  uint64_t histogramChecksum;  // 496: XXH3-64 of the histogram table's bytes
  uint64_t nanVoxels;          // 504: float32 voxels that are NaN,
  uint64_t posInfVoxels;       // 512: +Inf
  uint64_t negInfVoxels;       // 520: and -Inf (the three sum to FileHeader::nanVoxels)
  uint64_t checksum;           // 528: XXH3-64 of bytes [456, 528)
};
static_assert(sizeof(ValueExtension) == 80 && alignof(ValueExtension) == 8);
static_assert(offsetof(ValueExtension, firstBin) == 8 && offsetof(ValueExtension, checksum) == 72);
inline constexpr uint32_t kValueExtensionOffset = 456;

inline constexpr size_t voxelBytes(VoxelType t) {
  switch (t) {
    case VoxelType::kUInt8:
      return 1;
    case VoxelType::kUInt16:
    case VoxelType::kInt16:
      return 2;
    case VoxelType::kFloat32:
      return 4;
  }
  return 0;
}

}  // namespace octvol::format
