// A scalar volume that streams in z-slabs: the input side of octbuild.
//
// Sources never hold the whole volume: readSlab() fills a caller-owned buffer with
// whole xy-slices, so memory follows the slab, not the dataset. Voxels come out in
// the host's (little-endian) byte order, x fastest, then y, then z. Sources report
// bad input by throwing InputError (the data) or IoError (the operating system).
#pragma once

#include <cstdint>
#include <functional>
#include <glm/common.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "format/layout.h"

namespace octvol {

using format::VoxelType;

// The unit of world coordinates and spacing (NIfTI xyzt_units, DICOM's mm, NRRD's
// space units); kUnknown where the input does not say.
using format::SpaceUnit;

// Voxel types that inputs hold but the format does not store. A reader that meets one
// delivers its values as they are (host order) and says so in VolumeInfo::wide;
// openVolume() then hands out a source that stores them losslessly in one of the
// format's types, or refuses them naming the conversion to ask for (see
// lib/volume/wide_source.cpp).
enum class WideType : uint8_t { kNone = 0, kInt32, kUInt32, kFloat64 };
size_t wideBytes(WideType t);
const char* wideTypeName(WideType t);
// Accepts int32, uint32, float64 (and i32, u32, f64, double); nullopt otherwise.
std::optional<WideType> parseWideType(std::string_view name);

struct VolumeInfo {
  glm::u32vec3 dims{0};  // voxels in x, y, z; each >= 1
  VoxelType type = VoxelType::kUInt8;
  WideType wide = WideType::kNone;  // when set, readSlab() delivers this type and `type`
                                    // is not yet meaningful (see WideType)
  glm::dvec3 spacing{1.0};          // voxel spacing in x, y, z (positive)
  double sclSlope = 1.0;            // physical = stored * sclSlope + sclInter
  double sclInter = 0.0;
  // The input says its voxels are label ids (NIfTI's intent code NIFTI_INTENT_LABEL on
  // an integer volume, an .octv of content kind labels): octbuild then builds a label
  // map as --labels does.
  bool labels = false;
  // Index to world: (i, j, k, 1) of a voxel centre (0-based; x, y, z) to world
  // coordinates in spaceUnit, RAS+ as in NIfTI (+x toward the subject's Right, +y
  // Anterior, +z Superior); column-major, as glm stores it. Inputs in LPS (DICOM,
  // most NRRD) are converted. Unset: the input says nothing of orientation, and the
  // world is diag(spacing) (the format's default).
  std::optional<glm::dmat4> affine;
  std::string affineSource;  // where affine came from: "sform", "qform", "DICOM", ...
  SpaceUnit spaceUnit = SpaceUnit::kUnknown;
  std::string description;  // e.g. "NIfTI-1 ch2.nii.gz" for messages and provenance
  std::string format;       // "raw", "NIfTI-1", "NIfTI-2", "NRRD", "DICOM", "TIFF", "HDF5"...

  uint64_t voxelCount() const { return uint64_t(dims.x) * dims.y * dims.z; }
  // Bytes of one voxel as readSlab() delivers it (the wide type's when set).
  size_t sampleBytes() const {
    return wide != WideType::kNone ? wideBytes(wide) : format::voxelBytes(type);
  }
  uint64_t sliceBytes() const { return uint64_t(dims.x) * dims.y * sampleBytes(); }
};

class VolumeSource {
 public:
  virtual ~VolumeSource() = default;
  virtual const VolumeInfo& info() const = 0;
  // Fills dst with slices [z0, z0 + nz), nz * info().sliceBytes() bytes. Slabs are
  // requested in increasing z; a source may rely on that (gzip streams do).
  virtual void readSlab(uint32_t z0, uint32_t nz, void* dst) = 0;

  // Sources that are a plain file region the kernel can read ahead (raw, .nii) say
  // so; octbuild then holds one slab buffer and asks for the next slab with
  // prefetch() instead of reading it into a second buffer on a thread.
  virtual bool canPrefetch() const { return false; }
  // Asks the kernel to read slices [z0, z0 + nz) into the page cache; may block
  // while the requests queue up, so call it from another thread.
  virtual void prefetch(uint32_t /*z0*/, uint32_t /*nz*/) {}
  // Slices [z0, z0 + nz) have been read and will not be asked for again: a source
  // larger than memory drops them from the page cache, so that streaming it does not
  // push out what the writer works on.
  virtual void release(uint32_t /*z0*/, uint32_t /*nz*/) {}
};

enum class ByteOrder { kLittle, kBig };

// What a headerless raw file needs said about it.
struct RawParams {
  glm::u32vec3 dims{0};
  VoxelType type = VoxelType::kUInt8;
  ByteOrder byteOrder = ByteOrder::kLittle;
  uint64_t headerBytes = 0;  // bytes to skip at the start of the file
  glm::dvec3 spacing{1.0};
  WideType wide = WideType::kNone;  // int32, uint32, float64 voxels (then `type` is unused)
};

// What the user said about the input (octbuild's flags): a field is set only when its
// flag was given, whatever the value, so a value equal to a default still counts.
struct VolumeOverrides {
  std::optional<glm::u32vec3> dims;     // --dims
  std::optional<VoxelType> type;        // --type
  std::optional<WideType> wideType;     // --type int32, uint32 or float64 (raw input)
  std::optional<ByteOrder> byteOrder;   // --endian
  std::optional<uint64_t> headerBytes;  // --header
  std::optional<glm::dvec3> spacing;    // --spacing
  std::optional<VoxelType> convert;     // --convert: the stored type for wide input
  std::optional<std::string> series;    // --series: a DICOM folder's SeriesInstanceUID
  // --affine: the index-to-world map (RAS+), replacing what the input says; the
  // spacing becomes its columns' lengths.
  std::optional<glm::dmat4> affine;
};

// Checks dims (non-zero, product and byte size without overflow, within the format's
// 2^31 per axis) and throws InputError naming what is wrong.
void validateDims(const glm::u32vec3& dims, VoxelType type, const std::string& what);

// Why `spacing` cannot be used for a volume of `dims`, or "" when it can: each axis
// finite and in [kMinSpacing, kMaxSpacing], and no axis so much shorter than the
// others that a ray at the renderer's default step would need more samples than it
// allows (see open_volume.cpp).
std::string spacingProblem(const glm::dvec3& spacing, const glm::u32vec3& dims);
constexpr double kMinSpacing = 1e-9;
constexpr double kMaxSpacing = 1e9;

std::unique_ptr<VolumeSource> openRawVolume(const std::string& path, const RawParams& params);
// NIfTI-1, NIfTI-2 and Analyze 7.5: a single file (magic "n+1" / "n+2"), or a header
// x.hdr with its voxels in x.img (magic "ni1" / "ni2", or none for Analyze); each file
// plain or gzip-compressed, told apart by its first bytes, not by its name. Dims, type
// (int32, uint32 and float64 through `wide`), spacing, scaling, space unit and the
// world transform (sform, else qform; none for Analyze) come from the header; a
// selected transform with NaN/Inf or a singular 3x3 part is refused. `spacing`, when
// given, replaces the header's geometry: spacing (then not checked) and transform
// (the affine stays unset).
std::unique_ptr<VolumeSource> openNiftiVolume(const std::string& path,
                                              const std::optional<glm::dvec3>& spacing = {});
// NRRD: a header with its voxels attached (.nrrd) or in the file its "data file" names
// (.nhdr, or .nrrd), raw, gzip or ascii, in either byte order. Dims, type, spacing and
// (from "space directions" and "space origin", converted to RAS) the world affine come
// from the header; int32, uint32 and double voxels are delivered as VolumeInfo::wide.
// `spacing`, when given, replaces the header's (and rescales the affine's axes).
std::unique_ptr<VolumeSource> openNrrdVolume(const std::string& path,
                                             const std::optional<glm::dvec3>& spacing = {});
// A 3D dataset in an HDF5 file, stored (z, y, x) with x fastest. A virtual dataset
// whose source files are missing is refused. `spacing` as for NIfTI.
std::unique_ptr<VolumeSource> openHdf5Volume(const std::string& path, const std::string& dataset,
                                             const std::optional<glm::dvec3>& spacing = {});

// A TIFF stack (lib/image/tiff_stack.h): one multi-page file, a numbered series
// ("slice_%04d.tif", "slice_####.tif") or a folder of numbered .tif slices; every page
// one z slice of one channel. uint32, int32 and float64 pages are delivered as they are
// (VolumeInfo::wide). Spacing and unit from ImageJ's description and the resolution
// tags; `spacing` as for NIfTI. No affine: TIFF has no orientation.
std::unique_ptr<VolumeSource> openTiffVolume(const std::string& spec,
                                             const std::optional<glm::dvec3>& spacing = {});

// Wide input (VolumeInfo::wide, see lib/volume/wide_source.cpp): calls open() for a
// source; one that is not wide comes back as it is (`convert` set is then a
// UsageError). A wide one is scanned and comes back stored in the narrowest type
// that holds every value exactly, or converted to `convert`; InputError when no type
// holds them and `convert` is not set. open() is called again for each pass.
std::unique_ptr<VolumeSource> storeWide(std::function<std::unique_ptr<VolumeSource>()> open,
                                        std::optional<VoxelType> convert);

// A DICOM series: the single-frame slices in `directory` (not its subfolders). Files
// that are not DICOM (no "DICM" after the 128-byte preamble) or hold no pixel data are
// passed over; a folder with no slice is refused. A folder of several series is refused,
// listing them, unless `series` names one's SeriesInstanceUID (UsageError when none
// has it). Slices are ordered by position along the slice normal, not by file name,
// and must make one regular stack (one orientation, size, pixel type and scaling;
// even steps; no gantry tilt; no duplicate or missing slice), else InputError says
// which files differ. uint8/uint16/int16 pixels are kept as stored (int8 as int16),
// 32-bit ones through `wide`; RescaleSlope/Intercept become sclSlope/sclInter; the
// affine comes from the orientation, the first slice's position and the spacing, in
// RAS mm. `spacing`, when given, replaces the file's (and the affine's steps). Each
// readSlab() reads only the files of its slices. Compressed transfer syntaxes are
// decoded by GDCM; multi-frame (enhanced) files are refused.
std::unique_ptr<VolumeSource> openDicomVolume(const std::string& directory,
                                              const std::optional<glm::dvec3>& spacing = {},
                                              const std::optional<std::string>& series = {});

// Picks the reader: "file.h5:/path" for HDF5; FILE.octv for an .octv's level 0; .nrrd
// and .nhdr for NRRD; .nii, .nii.gz, .hdr, .img (and their .gz) for NIfTI/Analyze;
// .tif/.tiff names (series patterns included) for TIFF; a folder is a TIFF stack when
// it holds .tif/.tiff files, else a DICOM series; a file of another name by its first
// bytes (NIfTI, NRRD, TIFF) when no --dims is given; anything else as raw, which needs
// `given.dims`. Every field of
// `given` is honoured or refused: --spacing replaces what a NIfTI/HDF5 file says;
// dims, type, byte order and header bytes describe raw input only, and given with a
// NIfTI or HDF5 input they are refused (UsageError) rather than dropped; --series
// applies to DICOM folders only.
std::unique_ptr<VolumeSource> openVolume(const std::string& spec, const VolumeOverrides& given);
// The same for callers with a complete RawParams (a raw volume): nullptr gives
// nothing; otherwise every field counts as given, dims only when not zero.
std::unique_ptr<VolumeSource> openVolume(const std::string& spec, const RawParams* raw);
// The files opening `spec` reads: the file of "file.h5:/path", both halves of a
// .hdr/.img pair, an NRRD header and its data file, the files of a TIFF series or folder,
// every file directly in a DICOM folder, else `spec` itself (so that no output of a run
// may replace them).
std::vector<std::string> volumeFiles(const std::string& spec);

// Pieces the readers in lib/volume/ share; not for other callers.
namespace volume_detail {

// Voxels stored contiguously from byte `offset` of the file at `path`, described by
// `info` as given (the caller has checked dims and the file's size). The source owns
// its file descriptor; raw and NIfTI .nii files both read through it.
std::unique_ptr<VolumeSource> openContiguousVolume(const std::string& path, const VolumeInfo& info,
                                                   ByteOrder order, uint64_t offset);

// Puts `count` voxels of `type`, stored in `order`, into host order in place.
void toHostOrder(void* data, uint64_t count, VoxelType type, ByteOrder order);
// The same for values of `bytes` bytes each (1, 2, 4 or 8): wide types included.
void toHostOrder(void* data, uint64_t count, size_t bytes, ByteOrder order);

// Up to `n` bytes of `fd` from `offset` into `dst`, short reads and EINTR retried;
// fewer only at the end of the file. Throws IoError naming `path`.
size_t preadUpTo(int fd, const std::string& path, void* dst, size_t n, uint64_t offset);

// The other half of an Analyze/NIfTI pair: "x.hdr" -> "x.img" (wantImage) and back, in
// the name's case, with or without ".gz"; the first that exists, or the plain name.
std::string pairPartner(const std::string& path, bool wantImage);

// The data file an NRRD header at `path` names (resolved against its folder), or
// nullopt when it names none, several, or cannot be read (the opener reports why).
std::optional<std::string> nrrdDataFile(const std::string& path);
// The regular files directly in `directory`, in name order: what a DICOM folder reads.
std::vector<std::string> dicomFolderFiles(const std::string& directory);

}  // namespace volume_detail

}  // namespace octvol
