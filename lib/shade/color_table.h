// Colour tables for label maps: integer label id -> colour, opacity and name.
//
// A label map (an atlas, a segmentation) stores a region id per voxel; a colour
// table says how each region looks. Atlases ship their tables in a handful of
// formats, so load() recognises the format by the file's content, not its name:
// FreeSurfer's and 3D Slicer's "index name r g b [a]", ITK-SNAP's label
// descriptions, FSLeyes' .lut, and MRIcron's (also ImageJ's) 256-entry .lut,
// binary or text, with label names from an .txt beside it. The formats, and how
// each one's alpha is read, are described in lib/shade/TRANSFER_FUNCTIONS.md
// ("Colour tables for label maps").
//
// Label 0 is the background in every one of these tools, so it is always
// transparent (a = 0) here, whatever the file gives it; it keeps its name. When no
// table is given, generated() colours labels 1..max with well-separated hues.
//
// A ColorTable is a small value type: it owns its entries, sorted by id; pointers
// from find() and iterators stay valid while the table lives and is not assigned to.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace octvol {

struct LabelColor {
  int64_t id = 0;
  // Colour, not premultiplied, and opacity: a = 255 opaque, 0 invisible.
  uint8_t r = 0, g = 0, b = 0, a = 0;
  std::string name;  // empty where the source gives none (a bare .lut, generated())
};

// Where a table came from; for reports and messages ("read as a FreeSurfer table").
enum class ColorTableFormat {
  kGenerated,      // generated(): no file
  kFreeSurfer,     // index name r g b [transparency [tissue]], FreeSurferColorLUT.txt
  kSlicer,         // "# Color table file" header, then index name r g b opacity
  kItkSnap,        // IDX R G B A VIS MSH "LABEL"
  kFsleyes,        // index r g b name..., colours in [0, 1]
  kMricronBinary,  // 768 bytes: 256 reds, 256 greens, 256 blues
  kMricronText,    // "* ..." header, then "S index r g b" rows
};
// "FreeSurfer colour table", "MRIcron binary .lut", ...
const char* colorTableFormatName(ColorTableFormat format);

class ColorTable {
 public:
  // Files above this are refused unread: the largest real tables are a few hundred KiB.
  static constexpr uint64_t kMaxFileBytes = 16u << 20;
  // generated() materialises every entry; beyond this it is refused (generatedColor()
  // colours any id without a table).
  static constexpr int64_t kMaxGeneratedLabel = int64_t(1) << 20;

  ColorTable() = default;
  // Entries in any order; throws UsageError for a negative id, a repeated id or no
  // entries. Label 0, if present, is made transparent.
  ColorTable(std::vector<LabelColor> entries, ColorTableFormat format);

  // Reads the table at `path`, recognising its format by content. For a name ending in
  // .lut (an MRIcron table), label names come from the same name with .txt, if that
  // exists, and then only the ids it lists are present. Throws IoError when the file
  // cannot be opened or read or is not a regular file (a folder, a FIFO: checked
  // before reading, so nothing hangs), and UsageError naming the file, the line, what
  // is wrong and what is expected for anything else: an unknown format, a repeated or
  // negative id, a value out of range, an empty table, a file over kMaxFileBytes.
  static ColorTable load(const std::string& path);
  // The same from bytes already read; `fileName` is for messages only, and no names
  // file is looked for.
  static ColorTable parse(const std::string& bytes, const std::string& fileName);

  // The default palette: label 0 transparent ("background"), labels 1..maxLabel opaque
  // with hues a golden-ratio turn apart, without names. Deterministic. Throws
  // UsageError unless 0 <= maxLabel <= kMaxGeneratedLabel.
  static ColorTable generated(int64_t maxLabel);
  // generated()'s entry for any id >= 0, without building a table.
  static LabelColor generatedColor(int64_t id);

  // The entry for `id`, or null if the table has none. O(log size).
  const LabelColor* find(int64_t id) const;

  size_t size() const { return entries_.size(); }
  bool empty() const { return entries_.empty(); }
  // Entries in ascending id order.
  const std::vector<LabelColor>& entries() const { return entries_; }
  std::vector<LabelColor>::const_iterator begin() const { return entries_.begin(); }
  std::vector<LabelColor>::const_iterator end() const { return entries_.end(); }
  // The largest id; -1 for an empty table.
  int64_t maxId() const { return entries_.empty() ? -1 : entries_.back().id; }
  ColorTableFormat format() const { return format_; }

 private:
  std::vector<LabelColor> entries_;
  ColorTableFormat format_ = ColorTableFormat::kGenerated;
};

}  // namespace octvol
