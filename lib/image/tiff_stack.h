// A stack of greyscale TIFF pages read as z slices, through OpenImageIO.
//
// The input is named one of three ways:
//  - one TIFF file: each page (OpenImageIO subimage) is one z slice, in file order;
//  - a numbered series, written as a printf-style pattern with one %d, %Nd or %0Nd
//    ("slice_%04d.tif"), or with one run of N '#' standing for N zero-padded digits
//    ("slice_####.tif", the same as %0Nd); "%%" is a literal '%'. The placeholder must
//    be in the file name, not in a folder. Every file in the pattern's folder whose
//    name the pattern prints for some number counts; the numbers must run without a
//    gap from the lowest found to the highest, and a missing one is named. Each file
//    holds one page;
//  - a folder: its .tif/.tiff files, ordered by the last run of digits in each name,
//    which must all share the text around that number (so a stray "preview.tif" is
//    refused, not taken as a slice); gaps are refused as for a pattern.
// A name that exists as a file is always that file, whatever it contains.
//
// Every page must have the same width, height, one channel and one sample type:
// uint8, uint16, int16, float32, uint32, int32 or float64 with 8, 16, 32 or 64 bits
// per sample. Colour, grey+alpha, volume (ImageDepth > 1), other bit depths and
// other types are refused with a message saying what to convert to.
//
// Spacing, as ImageJ and TIFF record it: x and y are 1 / XResolution and
// 1 / YResolution, in ResolutionUnit (inch, centimetre) or, where that is "none", in
// the unit of an ImageJ ImageDescription ("ImageJ=...\nunit=micron\nspacing=2.5"),
// whose spacing= gives z. An axis the file says nothing of is 1 (in the unit of the
// others); the unit is then reported as one of micrometre, millimetre or metre, the
// values converted to it (nm -> um, cm and inch -> mm). ImageJ hyperstacks with more
// than one channel or with time frames are refused, as is an ImageJ file whose
// "images=" disagrees with its page count. The first page of the first file is
// the one whose metadata counts.
//
// Errors: InputError for a bad or inconsistent file (the message names the file and
// page), IoError when a file cannot be opened or listed. Nothing here allocates more
// than the caller's slice buffer and OpenImageIO's strip/tile buffers, and a page
// whose size could not come from its file (more than 65536 bytes per byte of file)
// is refused before it is read.
//
// Performance: a multi-page file is read by seeking OpenImageIO to each page; libtiff
// before 4.5.1 seeks from the first page every time, so its cost grows with the square
// of the page count (on Debian 12's 4.5.0 about a minute per pass over 3000 small
// pages); a numbered series has no such cost.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace octvol {

enum class TiffSample : uint8_t { kUInt8, kUInt16, kInt16, kFloat32, kUInt32, kInt32, kFloat64 };
size_t tiffSampleBytes(TiffSample s);
const char* tiffSampleName(TiffSample s);

// The length unit of TiffStackInfo::spacing; kUnknown where the file names none.
enum class TiffUnit : uint8_t { kUnknown, kMetre, kMillimetre, kMicrometre };

struct TiffStackInfo {
  uint32_t width = 0, height = 0, depth = 0;  // depth: pages, the z slices
  TiffSample sample = TiffSample::kUInt8;
  std::array<double, 3> spacing{1.0, 1.0, 1.0};  // x, y, z, in `unit`; not yet checked
  TiffUnit unit = TiffUnit::kUnknown;
  bool series = false;             // numbered files rather than one file's pages
  std::vector<std::string> files;  // in z order; one entry for a multi-page file
  std::string description;         // e.g. "TIFF stack.tif" or "TIFF series slice_%04d.tif"
};

// True when `spec` is not an existing file and its file name holds a series
// placeholder (%d, %Nd, %0Nd or a run of '#').
bool isTiffSeriesPattern(const std::string& spec);

// The pages of one TIFF file, counted by walking its directory chain (TIFF and
// BigTIFF) without decoding them. Throws InputError for a chain that leaves the file,
// loops, or is empty, and IoError when the file cannot be opened.
uint32_t tiffPageCount(const std::string& path);

// The files opening `spec` would read, for keeping outputs off them: the file itself,
// a series' matching files, a folder's .tif files. Never throws; what cannot be
// listed is left out (opening reports it).
std::vector<std::string> tiffStackFiles(const std::string& spec);

// An open stack. Owns its OpenImageIO reader (a multi-page file stays open; a series
// opens one file per readSlice() call). Not thread-safe: one reader at a time.
class TiffStack {
 public:
  // Opens `spec` (see above) and checks every page. Throws InputError or IoError.
  static std::unique_ptr<TiffStack> open(const std::string& spec);
  ~TiffStack();
  TiffStack(const TiffStack&) = delete;
  TiffStack& operator=(const TiffStack&) = delete;

  const TiffStackInfo& info() const;
  // Fills dst with slice z: width * height samples of info().sample, host byte order,
  // x fastest, row 0 first (the file's first row). Throws InputError when the page
  // cannot be decoded (a truncated or damaged file) or has changed since open().
  void readSlice(uint32_t z, void* dst);

  struct Impl;

 private:
  explicit TiffStack(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace octvol
