// A DICOM series (a folder of single-frame slices) as a volume source.
//
// The folder's files are scanned once, headers only (dicom_file.cpp: each file's
// structure is checked there, never by GDCM's parser). One series is chosen, its
// slices are ordered by their position along the slice normal (never by file name),
// and the geometry is checked to be a regular grid: one orientation, one size and
// pixel type, evenly spaced positions straight along the normal. readSlab() then
// reads only the files of the slices asked for, so memory follows the slab. Native
// and RLE pixels are read here; the JPEG family (baseline, lossless, JPEG-LS,
// JPEG 2000) is decoded by GDCM from the fragments the walk found whole, in a child
// process, since GDCM may abort on damaged data (see decodeIsolated()).
#include <fcntl.h>
#include <gdcmDataElement.h>
#include <gdcmFragment.h>
#include <gdcmImage.h>
#include <gdcmPhotometricInterpretation.h>
#include <gdcmPixelFormat.h>
#include <gdcmSequenceOfFragments.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <glm/geometric.hpp>
#include <map>
#include <thread>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/dicom_file.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

using dicom_detail::DicomFile;
namespace fs = std::filesystem;

// Positions come as decimal strings of limited precision, so the checks below allow
// for rounding: a step may differ from the series' typical step by 1%; a slice may
// sit a quarter of the smallest pixel off the normal through the first slice; an
// orientation component may differ by 1e-3 (about 0.06 degrees).
constexpr double kStepTolerance = 0.01;
constexpr double kLateralTolerance = 0.25;
constexpr double kOrientationTolerance = 1e-3;

std::string num(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

std::string fileName(const std::string& path) { return fs::path(path).filename().string(); }

// "slice.dcm (instance 12, at 40.5 mm)" for messages.
std::string sliceText(const DicomFile& f, double along) {
  std::string s = fileName(f.path) + " (";
  if (f.instanceNumber) s += "instance " + std::to_string(*f.instanceNumber) + ", ";
  return s + "at " + num(along) + " mm along the slice normal)";
}

// ---- The folder's series ----

struct Scan {
  std::map<std::string, std::vector<DicomFile>> series;  // by SeriesInstanceUID
  size_t files = 0, notDicom = 0, noPixels = 0;
};

// Every regular file directly in `dir`, in name order. Links to files count; folders,
// FIFOs and devices are passed over without being opened.
std::vector<std::string> regularFiles(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) throw IoError("cannot list the folder " + dir + ": " + ec.message());
  for (const fs::directory_entry& e : it) {
    std::error_code fileEc;
    if (e.is_regular_file(fileEc)) out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

Scan scanFolder(const std::string& dir) {
  Scan scan;
  for (const std::string& path : regularFiles(dir)) {
    ++scan.files;
    std::optional<DicomFile> f = dicom_detail::readDicomFile(path);
    if (!f) {
      ++scan.notDicom;
    } else if (!f->hasPixelData) {
      ++scan.noPixels;  // a DICOMDIR, a report, a presentation state: not a slice
    } else {
      scan.series[f->seriesUid].push_back(std::move(*f));
    }
  }
  return scan;
}

std::string seriesList(const Scan& scan) {
  std::string out;
  for (const auto& [uid, files] : scan.series) {
    const DicomFile& f = files.front();
    out += "\n  " + (uid.empty() ? std::string("(no SeriesInstanceUID)") : uid) + "  ";
    if (!f.modality.empty()) out += f.modality + " ";
    out += "\"" + f.seriesDescription + "\", " + std::to_string(files.size()) +
           (files.size() == 1 ? " slice" : " slices");
  }
  return out;
}

std::vector<DicomFile> chooseSeries(Scan& scan, const std::string& dir,
                                    const std::optional<std::string>& wanted) {
  if (scan.series.empty())
    throw InputError(dir + " holds no DICOM images: of its " + std::to_string(scan.files) +
                     " files, " + std::to_string(scan.notDicom) + " are not DICOM (no \"DICM\" " +
                     "after a 128-byte preamble) and " + std::to_string(scan.noPixels) +
                     " have no pixel data, and it has no .tif/.tiff files (a folder of those "
                     "is read as a TIFF stack); give the folder that holds the slices");
  if (wanted) {
    const auto it = scan.series.find(*wanted);
    if (it == scan.series.end())
      throw UsageError("--series " + *wanted + ": " + dir +
                       " holds no series of that SeriesInstanceUID; it holds:" + seriesList(scan));
    return std::move(it->second);
  }
  if (scan.series.size() > 1)
    throw InputError(dir + " holds " + std::to_string(scan.series.size()) +
                     " DICOM series; choose one with --series UID:" + seriesList(scan));
  return std::move(scan.series.begin()->second);
}

// ---- One slice's pixels ----

// How a slice's stored values become voxels.
struct PixelLayout {
  glm::u32vec3 dims{0};  // columns, rows, slices
  uint16_t bitsAllocated = 16, bitsStored = 16, highBit = 15;
  bool isSigned = false;
  bool widenInt8 = false;  // signed 8-bit stored, delivered as int16 (the format has no int8)
  size_t storedBytes() const { return bitsAllocated / 8u; }
  uint64_t storedSliceBytes() const { return uint64_t(dims.x) * dims.y * storedBytes(); }
};

// Checks the pixel description of one file and returns it (dims.z unset).
PixelLayout pixelLayout(const DicomFile& f) {
  auto refuse = [&](const std::string& what) { throw InputError(f.path + ": " + what); };
  if (f.numberOfFrames && *f.numberOfFrames != 1)
    refuse("holds " + std::to_string(*f.numberOfFrames) +
           " frames; multi-frame (enhanced) DICOM is not read: convert it to one file per "
           "slice, or to NIfTI (e.g. with dcm2niix)");
  if (!f.rows || !f.columns || *f.rows == 0 || *f.columns == 0)
    refuse("has no Rows/Columns (0028,0010/0011), or a zero one; the file is damaged");
  if (f.samplesPerPixel.value_or(1) != 1)
    refuse("has " + std::to_string(*f.samplesPerPixel) +
           " samples per pixel (colour); only single-sample (greyscale) images make a volume");
  if (!f.photometric.empty() && f.photometric != "MONOCHROME1" && f.photometric != "MONOCHROME2")
    refuse("has PhotometricInterpretation " + f.photometric +
           "; only MONOCHROME1 and MONOCHROME2 (greyscale) images make a volume");
  PixelLayout p;
  p.dims = glm::u32vec3(*f.columns, *f.rows, 0);
  if (!f.bitsAllocated) refuse("has no BitsAllocated (0028,0100); the file is damaged");
  p.bitsAllocated = *f.bitsAllocated;
  if (p.bitsAllocated != 8 && p.bitsAllocated != 16 && p.bitsAllocated != 32)
    refuse("has BitsAllocated " + std::to_string(p.bitsAllocated) +
           "; only 8, 16 and 32 bits per pixel are read");
  p.bitsStored = f.bitsStored.value_or(p.bitsAllocated);
  p.highBit = f.highBit.value_or(uint16_t(p.bitsStored - 1));
  if (p.bitsStored == 0 || p.bitsStored > p.bitsAllocated || p.highBit >= p.bitsAllocated ||
      p.highBit + 1 < p.bitsStored)
    refuse("BitsAllocated " + std::to_string(p.bitsAllocated) + ", BitsStored " +
           std::to_string(p.bitsStored) + " and HighBit " + std::to_string(p.highBit) +
           " do not fit together; the file is damaged");
  const uint16_t representation = f.pixelRepresentation.value_or(0);
  if (representation > 1)
    refuse("has PixelRepresentation " + std::to_string(representation) +
           "; it must be 0 (unsigned) or 1 (signed)");
  p.isSigned = representation == 1;
  p.widenInt8 = p.isSigned && p.bitsAllocated == 8;
  return p;
}

void typeOf(const PixelLayout& p, VolumeInfo& info) {
  switch (p.bitsAllocated) {
    case 8:
      info.type = p.isSigned ? VoxelType::kInt16 : VoxelType::kUInt8;
      break;
    case 16:
      info.type = p.isSigned ? VoxelType::kInt16 : VoxelType::kUInt16;
      break;
    default:
      info.wide = p.isSigned ? WideType::kInt32 : WideType::kUInt32;
      break;
  }
}

// Keeps the BitsStored bits that end at HighBit (the rest may hold overlays), as
// signed values when the pixels are signed. In place, `count` values of T.
template <class T>
void keepStoredBits(T* v, uint64_t count, const PixelLayout& p) {
  if (p.bitsStored == p.bitsAllocated) return;
  using U = std::make_unsigned_t<T>;
  const unsigned shift = p.highBit + 1u - p.bitsStored;
  const U mask = U((uint64_t(1) << p.bitsStored) - 1);
  const U signBit = U(uint64_t(1) << (p.bitsStored - 1));
  for (uint64_t i = 0; i < count; ++i) {
    U u = U(U(v[i]) >> shift) & mask;
    if (p.isSigned && (u & signBit)) u = U(u | U(~mask));
    v[i] = T(u);
  }
}

void keepStoredBits(void* data, uint64_t count, const PixelLayout& p) {
  switch (p.bitsAllocated) {
    case 8:
      keepStoredBits(static_cast<int8_t*>(data), count, p);
      break;
    case 16:
      keepStoredBits(static_cast<int16_t*>(data), count, p);
      break;
    default:
      keepStoredBits(static_cast<int32_t*>(data), count, p);
      break;
  }
}

// GDCM reports through its own streams; its messages are replaced by ours.
void quietGdcm() {
  static const bool once = [] {
    gdcm::Trace::SetDebug(false);
    gdcm::Trace::SetWarning(false);
    gdcm::Trace::SetError(false);
    return true;
  }();
  (void)once;
}

// Reads `[r.offset, r.offset + r.bytes)` of the open file.
void preadFully(int fd, const std::string& path, const dicom_detail::ByteRange& r, void* dst) {
  if (volume_detail::preadUpTo(fd, path, dst, size_t(r.bytes), r.offset) != r.bytes)
    throw InputError(path + " became shorter while it was read; was it being written?");
}

struct FdCloser {
  int fd;
  ~FdCloser() { ::close(fd); }
};

// GDCM's decoding of `fragments` into `dst` (storedSliceBytes()); false when it fails.
bool gdcmDecode(const DicomFile& f, const PixelLayout& p, gdcm::SequenceOfFragments& fragments,
                void* dst) {
  const gdcm::TransferSyntax::TSType ts = gdcm::TransferSyntax::GetTSType(f.transferSyntax.c_str());
  if (ts == gdcm::TransferSyntax::TS_END) return false;
  gdcm::Image image;
  image.SetNumberOfDimensions(2);
  image.SetDimension(0, p.dims.x);
  image.SetDimension(1, p.dims.y);
  image.SetPixelFormat(
      gdcm::PixelFormat(1, p.bitsAllocated, p.bitsStored, p.highBit, p.isSigned ? 1 : 0));
  image.SetPhotometricInterpretation(f.photometric == "MONOCHROME1"
                                         ? gdcm::PhotometricInterpretation::MONOCHROME1
                                         : gdcm::PhotometricInterpretation::MONOCHROME2);
  image.SetTransferSyntax(gdcm::TransferSyntax(ts));
  gdcm::DataElement pixels(gdcm::Tag(0x7FE0, 0x0010));
  pixels.SetVLToUndefined();  // (GDCM asserts unless this comes before the VR)
  pixels.SetVR(gdcm::VR::OB);
  pixels.SetValue(fragments);
  image.SetDataElement(pixels);
  try {
    return image.GetBufferLength() == p.storedSliceBytes() &&
           image.GetBuffer(static_cast<char*>(dst));
  } catch (const std::exception&) {
    return false;
  }
}

// A decoder that may abort: Debian's GDCM asserts (and its codecs crash) on damaged
// JPEG data rather than report it. So it runs in a child process that writes the
// pixels to memory shared with this one; a child that dies, fails or takes more than
// kDecodeSeconds is a slice that cannot be decoded, not a crash of the build. The
// child does no I/O (the fragments were read here) and leaves by _exit().
constexpr int kDecodeSeconds = 120;

bool decodeIsolated(const DicomFile& f, const PixelLayout& p, gdcm::SequenceOfFragments& fragments,
                    void* dst) {
  const size_t bytes = size_t(p.storedSliceBytes());
  void* shared = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (shared == MAP_FAILED)
    throw IoError("cannot map " + std::to_string(bytes) +
                  " bytes to decode a slice: " + std::strerror(errno));
  struct Unmap {
    void* at;
    size_t bytes;
    ~Unmap() { ::munmap(at, bytes); }
  } unmap{shared, bytes};
  const pid_t child = ::fork();
  if (child < 0)
    throw IoError("cannot start a process to decode " + f.path + ": " + std::strerror(errno));
  if (child == 0) {
    // Its assertion messages and core files are of no use to anyone.
    const struct rlimit noCore { 0, 0 };
    ::setrlimit(RLIMIT_CORE, &noCore);
    const int devNull = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (devNull >= 0) ::dup2(devNull, STDERR_FILENO);
    bool ok = false;
    try {
      ok = gdcmDecode(f, p, fragments, shared);
    } catch (...) {
      ok = false;
    }
    ::_exit(ok ? 0 : 1);
  }
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(kDecodeSeconds);
  for (auto wait = std::chrono::microseconds(50);;) {
    const pid_t done = ::waitpid(child, &status, WNOHANG);
    if (done == child) break;
    if (done < 0 && errno != EINTR)
      throw IoError("cannot wait for the process decoding " + f.path + ": " + std::strerror(errno));
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(child, SIGKILL);
      while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
      }
      return false;
    }
    std::this_thread::sleep_for(wait);
    wait = std::min(wait * 2, std::chrono::microseconds(20000));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return false;
  std::memcpy(dst, shared, bytes);
  return true;
}

// RLE Lossless (PS3.5 annex G), decoded here: GDCM's decoder reads past its buffers on
// a damaged stream. A 64-byte header gives the segments' offsets, one segment per byte
// of the sample (most significant first), each PackBits-coded: a count byte n, then
// n + 1 literal bytes (n >= 0) or one byte repeated 1 - n times (n in [-127, -1]).
void decodeRle(const DicomFile& f, const std::vector<unsigned char>& data, const PixelLayout& p,
               void* dst) {
  auto damaged = [&](const std::string& what) {
    throw InputError(f.path + ": its RLE-compressed pixel data is damaged (" + what +
                     "); replace the file or remove it from the folder");
  };
  auto u32 = [&](size_t at) {
    return uint32_t(data[at]) | uint32_t(data[at + 1]) << 8 | uint32_t(data[at + 2]) << 16 |
           uint32_t(data[at + 3]) << 24;
  };
  if (data.size() < 64) damaged("no 64-byte header");
  const size_t bytes = p.storedBytes();
  if (u32(0) != bytes)
    damaged(std::to_string(u32(0)) + " segments for " + std::to_string(bytes) + "-byte pixels");
  const uint64_t pixels = uint64_t(p.dims.x) * p.dims.y;
  auto* out = static_cast<unsigned char*>(dst);
  for (size_t seg = 0; seg < bytes; ++seg) {
    const uint64_t begin = u32(4 + 4 * seg);
    const uint64_t end = seg + 1 < bytes ? u32(8 + 4 * seg) : data.size();
    if (begin < 64 || begin > end || end > data.size()) damaged("a segment offset out of range");
    // Segment `seg` holds byte (bytes - 1 - seg) of each little-endian value.
    unsigned char* to = out + (bytes - 1 - seg);
    uint64_t done = 0;
    for (uint64_t at = begin; at < end && done < pixels;) {
      const int n = int8_t(data[at++]);
      if (n >= 0) {
        if (uint64_t(n) + 1 > end - at || done + uint64_t(n) + 1 > pixels)
          damaged("a literal run past its end");
        for (int i = 0; i <= n; ++i) to[bytes * done++] = data[at++];
      } else if (n != -128) {
        if (at >= end || done + uint64_t(1 - n) > pixels) damaged("a repeat run past its end");
        const unsigned char v = data[at++];
        for (int i = 0; i < 1 - n; ++i) to[bytes * done++] = v;
      }
    }
    if (done != pixels)
      damaged("a segment decodes to " + std::to_string(done) + " bytes, not " +
              std::to_string(pixels));
  }
}

// The compressed fragments of `f` decoded into `dst` (storedSliceBytes()): RLE here,
// the JPEG family by GDCM (through libjpeg, CharLS, OpenJPEG).
void decodeFragments(const DicomFile& f, const PixelLayout& p, void* dst) {
  const int fd = ::open(f.path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw IoError("cannot open " + f.path + ": " + std::strerror(errno));
  const FdCloser closer{fd};
  if (f.transferSyntax == "1.2.840.10008.1.2.5") {
    // One frame is one fragment (PS3.5 G.2); more are joined, to be lenient.
    std::vector<unsigned char> data;
    for (const dicom_detail::ByteRange& r : f.fragments) {
      if (r.bytes > p.storedSliceBytes() * 2 + 1024 || data.size() > p.storedSliceBytes() * 2)
        throw InputError(f.path + ": its RLE pixel data is larger than RLE can make a " +
                         std::to_string(p.dims.x) + "x" + std::to_string(p.dims.y) +
                         " image; the file is damaged");
      const size_t at = data.size();
      data.resize(at + size_t(r.bytes));
      preadFully(fd, f.path, r, data.data() + at);
    }
    decodeRle(f, data, p, dst);
    return;
  }
  gdcm::SmartPointer<gdcm::SequenceOfFragments> fragments = new gdcm::SequenceOfFragments;
  std::vector<char> bytes;
  for (const dicom_detail::ByteRange& r : f.fragments) {
    bytes.resize(size_t(r.bytes));
    preadFully(fd, f.path, r, bytes.data());
    gdcm::Fragment fragment;
    fragment.SetByteValue(bytes.data(), uint32_t(bytes.size()));
    fragments->AddFragment(fragment);
  }
  if (!decodeIsolated(f, p, *fragments, dst))
    throw InputError(f.path + ": GDCM could not decode its pixel data (transfer syntax " +
                     f.transferSyntax +
                     "); the file is damaged, or its compression is not one GDCM reads: "
                     "convert the series with gdcmconv --raw");
}

// ---- The source ----

class DicomSource final : public VolumeSource {
 public:
  DicomSource(std::vector<DicomFile> slices, const PixelLayout& layout, const VolumeInfo& info)
      : slices_(std::move(slices)), layout_(layout), info_(info) {}

  const VolumeInfo& info() const override { return info_; }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= info_.dims.z);
    auto* out = static_cast<unsigned char*>(dst);
    for (uint32_t k = 0; k < nz; ++k) readSlice(slices_[z0 + k], out + k * info_.sliceBytes());
  }

 private:
  void readSlice(const DicomFile& scanned, unsigned char* dst) {
    // Read afresh: the file may have changed since the scan, and must still agree.
    std::optional<DicomFile> f = dicom_detail::readDicomFile(scanned.path);
    if (!f || !f->hasPixelData || f->rows != scanned.rows || f->columns != scanned.columns ||
        f->bitsAllocated != scanned.bitsAllocated || f->encapsulated != scanned.encapsulated)
      throw InputError(scanned.path +
                       " changed after the folder was scanned; run again when the series is "
                       "complete");
    const uint64_t count = uint64_t(layout_.dims.x) * layout_.dims.y;
    const uint64_t stored = layout_.storedSliceBytes();
    void* target = dst;
    if (layout_.widenInt8) {
      scratch_.resize(size_t(stored));
      target = scratch_.data();
    }
    if (f->encapsulated) {
      decodeFragments(*f, layout_, target);
    } else {
      if (f->pixelData.bytes < stored)
        throw InputError(f->path + ": its pixel data holds " + std::to_string(f->pixelData.bytes) +
                         " bytes, fewer than the " + std::to_string(stored) + " of a " +
                         std::to_string(layout_.dims.x) + "x" + std::to_string(layout_.dims.y) +
                         " image of " + std::to_string(layout_.bitsAllocated) +
                         "-bit pixels; the file is damaged");
      const int fd = ::open(f->path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
      if (fd < 0) throw IoError("cannot open " + f->path + ": " + std::strerror(errno));
      const FdCloser closer{fd};
      preadFully(fd, f->path, {f->pixelData.offset, stored}, target);
      volume_detail::toHostOrder(target, count, layout_.storedBytes(),
                                 f->bigEndian ? ByteOrder::kBig : ByteOrder::kLittle);
    }
    keepStoredBits(target, count, layout_);
    if (layout_.widenInt8) {
      const auto* from = reinterpret_cast<const int8_t*>(scratch_.data());
      for (uint64_t i = 0; i < count; ++i) {
        const int16_t v = from[i];
        std::memcpy(dst + 2 * i, &v, 2);
      }
    }
  }

  std::vector<DicomFile> slices_;  // in z order
  PixelLayout layout_;
  VolumeInfo info_;
  std::vector<unsigned char> scratch_;
};

// ---- Geometry ----

struct Geometry {
  glm::dvec3 row{0}, column{0}, normal{0};  // unit vectors, LPS
  std::vector<double> along;                // each slice's position on the normal, sorted
  double step = 1.0;
};

glm::dvec3 vec3(const std::vector<double>& v, size_t first) {
  return {v[first], v[first + 1], v[first + 2]};
}

// The series' common orientation; sorts `slices` along its normal and checks the
// positions make one evenly spaced stack.
Geometry orderSlices(std::vector<DicomFile>& slices, double minPixel) {
  const DicomFile& ref = slices.front();
  for (const DicomFile& f : slices) {
    if (f.orientation.empty() || f.position.empty())
      throw InputError(f.path +
                       " has no ImageOrientationPatient/ImagePositionPatient (0020,0037/0032), "
                       "so its place in the volume is unknown; only cross-sectional series "
                       "(CT, MR, PET...) with these make a volume");
    for (size_t i = 0; i < 6; ++i)
      if (std::fabs(f.orientation[i] - ref.orientation[i]) > kOrientationTolerance)
        throw InputError(
            "the series mixes slice orientations: " + fileName(ref.path) + " and " +
            fileName(f.path) +
            " differ in ImageOrientationPatient (scouts or several stacks in one series?); "
            "move the slices of one stack to a folder of their own");
  }
  Geometry g;
  const glm::dvec3 row = vec3(ref.orientation, 0), column = vec3(ref.orientation, 3);
  if (std::fabs(glm::length(row) - 1) > 0.01 || std::fabs(glm::length(column) - 1) > 0.01 ||
      std::fabs(glm::dot(row, column)) > 0.01)
    throw InputError(ref.path +
                     ": ImageOrientationPatient is not two perpendicular unit vectors; the "
                     "file is damaged");
  g.row = glm::normalize(row);
  g.column = glm::normalize(column);
  g.normal = glm::normalize(glm::cross(g.row, g.column));

  std::vector<std::pair<double, size_t>> order;
  for (size_t i = 0; i < slices.size(); ++i)
    order.emplace_back(glm::dot(vec3(slices[i].position, 0), g.normal), i);
  std::stable_sort(order.begin(), order.end());
  std::vector<DicomFile> sorted;
  for (const auto& [along, i] : order) {
    sorted.push_back(std::move(slices[i]));
    g.along.push_back(along);
  }
  slices = std::move(sorted);
  if (slices.size() == 1) return g;

  std::vector<double> steps;
  for (size_t i = 1; i < slices.size(); ++i) {
    const double d = g.along[i] - g.along[i - 1];
    if (d < 0.01 * minPixel)
      throw InputError("two slices of the series lie at the same position: " +
                       sliceText(slices[i - 1], g.along[i - 1]) + " and " +
                       sliceText(slices[i], g.along[i]) +
                       " (several echoes, phases or time points in one series?); keep one "
                       "stack in the folder");
    steps.push_back(d);
  }
  std::vector<double> median = steps;
  std::nth_element(median.begin(), median.begin() + ptrdiff_t(median.size() / 2), median.end());
  g.step = median[median.size() / 2];
  for (size_t i = 0; i < steps.size(); ++i) {
    const double d = steps[i];
    if (std::fabs(d - g.step) <= kStepTolerance * g.step) continue;
    const double k = std::round(d / g.step);
    const std::string between =
        sliceText(slices[i], g.along[i]) + " and " + sliceText(slices[i + 1], g.along[i + 1]);
    if (k >= 2 && std::fabs(d - k * g.step) <= kStepTolerance * g.step * k)
      throw InputError("the series is missing " + std::to_string(int64_t(k) - 1) +
                       (k == 2 ? " slice" : " slices") + " between " + between + ": they are " +
                       num(d) + " mm apart, the other slices " + num(g.step) +
                       " mm; add the missing files to the folder");
    throw InputError("the series' slices are unevenly spaced: " + between + " are " + num(d) +
                     " mm apart, most slices " + num(g.step) +
                     " mm; a volume needs a regular grid (resample the series first)");
  }
  // Gantry tilt: positions that move within the slice plane from slice to slice.
  const glm::dvec3 first = vec3(slices.front().position, 0);
  for (size_t i = 1; i < slices.size(); ++i) {
    const glm::dvec3 offset = vec3(slices[i].position, 0) - first;
    const glm::dvec3 lateral = offset - glm::dot(offset, g.normal) * g.normal;
    if (glm::length(lateral) > kLateralTolerance * minPixel) {
      const double degrees =
          std::atan2(glm::length(lateral), g.along[i] - g.along[0]) * 180.0 / M_PI;
      throw InputError("the series' slices do not lie straight along their normal: " +
                       sliceText(slices[i], g.along[i]) + " is " + num(glm::length(lateral)) +
                       " mm sideways of the first slice's, a tilt of " + num(degrees) +
                       " degrees (gantry tilt); such a stack is not a regular grid: correct "
                       "the tilt first (e.g. dcm2niix does)");
    }
  }
  return g;
}

// The first file that differs from the first slice in size, pixel type or scaling.
// (Transfer syntaxes may differ: each slice is read on its own.)
void checkSameKind(const std::vector<DicomFile>& slices) {
  const DicomFile& ref = slices.front();
  for (const DicomFile& f : slices) {
    (void)pixelLayout(f);  // each file's own description is sound
    auto differ = [&](const std::string& what, const std::string& a, const std::string& b) {
      throw InputError("the slices of the series differ in " + what + ": " + fileName(ref.path) +
                       " has " + a + ", " + fileName(f.path) + " has " + b +
                       "; a volume needs every slice alike: move the odd ones out of the folder");
    };
    auto size = [](const DicomFile& s) {
      return std::to_string(s.columns.value_or(0)) + "x" + std::to_string(s.rows.value_or(0)) +
             " pixels";
    };
    if (f.rows != ref.rows || f.columns != ref.columns) differ("size", size(ref), size(f));
    auto type = [](const DicomFile& s) {
      return std::to_string(s.bitsAllocated.value_or(0)) + "-bit " +
             (s.pixelRepresentation.value_or(0) ? "signed" : "unsigned") + " pixels (" +
             std::to_string(s.bitsStored.value_or(s.bitsAllocated.value_or(0))) + " stored)";
    };
    if (f.bitsAllocated != ref.bitsAllocated || f.bitsStored != ref.bitsStored ||
        f.highBit != ref.highBit || f.pixelRepresentation != ref.pixelRepresentation)
      differ("pixel type", type(ref), type(f));
    auto spacing = [](const DicomFile& s) {
      return s.pixelSpacing.empty()
                 ? std::string("no PixelSpacing")
                 : "PixelSpacing " + num(s.pixelSpacing[0]) + "\\" + num(s.pixelSpacing[1]);
    };
    if (f.pixelSpacing.size() != ref.pixelSpacing.size() ||
        (!f.pixelSpacing.empty() &&
         (std::fabs(f.pixelSpacing[0] - ref.pixelSpacing[0]) > 1e-6 * ref.pixelSpacing[0] ||
          std::fabs(f.pixelSpacing[1] - ref.pixelSpacing[1]) > 1e-6 * ref.pixelSpacing[1])))
      differ("pixel spacing", spacing(ref), spacing(f));
    auto scaling = [](const DicomFile& s) {
      return "RescaleSlope " + num(s.rescaleSlope.value_or(1)) + " and RescaleIntercept " +
             num(s.rescaleIntercept.value_or(0));
    };
    // The format keeps one slope and intercept per volume, so stored values must mean
    // the same in every slice (PET series often scale each slice apart).
    if (f.rescaleSlope.value_or(1) != ref.rescaleSlope.value_or(1) ||
        f.rescaleIntercept.value_or(0) != ref.rescaleIntercept.value_or(0))
      throw InputError("the slices of the series differ in scaling: " + fileName(ref.path) +
                       " has " + scaling(ref) + ", " + fileName(f.path) + " has " + scaling(f) +
                       "; their stored values mean different things and a volume keeps one "
                       "scaling: convert the series to real units first (e.g. to float NIfTI "
                       "with dcm2niix)");
  }
}

}  // namespace

std::unique_ptr<VolumeSource> openDicomVolume(const std::string& directory,
                                              const std::optional<glm::dvec3>& spacing,
                                              const std::optional<std::string>& series) {
  quietGdcm();
  Scan scan = scanFolder(directory);
  std::vector<DicomFile> slices = chooseSeries(scan, directory, series);
  checkSameKind(slices);
  PixelLayout layout = pixelLayout(slices.front());

  VolumeInfo info;
  info.format = "DICOM";
  typeOf(layout, info);
  glm::dvec3 pixel(1.0);
  const std::vector<double> pixelSpacing = slices.front().pixelSpacing;  // alike in all
  if (!pixelSpacing.empty()) {
    // PixelSpacing is (between rows, between columns): y first, then x.
    pixel = glm::dvec3(pixelSpacing[1], pixelSpacing[0], 1.0);
    if (!(pixel.x > 0) || !(pixel.y > 0))
      throw InputError(slices.front().path + ": PixelSpacing " + num(pixelSpacing[0]) + "\\" +
                       num(pixelSpacing[1]) + " is not positive; pass --spacing X,Y,Z");
  } else if (!spacing) {
    throw InputError(slices.front().path +
                     " has no PixelSpacing (0028,0030), so the voxel size is unknown; pass "
                     "--spacing X,Y,Z in mm");
  }
  const double minPixel = spacing ? std::min(spacing->x, spacing->y) : std::min(pixel.x, pixel.y);
  const Geometry g = orderSlices(slices, minPixel);
  const DicomFile& ref = slices.front();  // the first in z
  layout.dims.z = uint32_t(slices.size());
  info.dims = layout.dims;
  validateDims(info.dims, info.type, directory);

  double step = g.step;
  if (slices.size() == 1)  // no neighbour to measure: what the header says, else 1 mm
    step = ref.spacingBetweenSlices.value_or(ref.sliceThickness.value_or(1.0));
  if (spacing) {
    info.spacing = *spacing;  // the user's, checked by openVolume
  } else {
    info.spacing = glm::dvec3(pixel.x, pixel.y, step);
    if (const std::string why = spacingProblem(info.spacing, info.dims); !why.empty())
      throw InputError(directory + ": the series' " + why + "; pass --spacing X,Y,Z in mm");
  }

  // Index to world in LPS (DICOM's patient space), then to RAS by negating x and y.
  glm::dmat4 lps(1.0);
  lps[0] = glm::dvec4(g.row * info.spacing.x, 0);
  lps[1] = glm::dvec4(g.column * info.spacing.y, 0);
  lps[2] = glm::dvec4(g.normal * info.spacing.z, 0);
  lps[3] = glm::dvec4(vec3(slices.front().position, 0), 1);
  const glm::dmat4 rasFromLps(glm::dvec4(-1, 0, 0, 0), glm::dvec4(0, -1, 0, 0),
                              glm::dvec4(0, 0, 1, 0), glm::dvec4(0, 0, 0, 1));
  info.affine = rasFromLps * lps;
  info.affineSource = "DICOM";
  info.spaceUnit = SpaceUnit::kMillimetre;
  // Stored values as they are; the slope and intercept give real units (HU for CT).
  info.sclSlope = ref.rescaleSlope.value_or(1.0);
  info.sclInter = ref.rescaleIntercept.value_or(0.0);
  if (!std::isfinite(info.sclSlope) || info.sclSlope == 0) {
    info.sclSlope = 1.0;
    info.sclInter = 0.0;
  }
  info.description = "DICOM " + (ref.modality.empty() ? std::string() : ref.modality + " ") +
                     "series " + (ref.seriesUid.empty() ? std::string("(no UID)") : ref.seriesUid) +
                     (ref.seriesDescription.empty() ? "" : " \"" + ref.seriesDescription + "\"") +
                     ", " + std::to_string(slices.size()) + " slices in " +
                     fs::path(directory).filename().string();
  return std::make_unique<DicomSource>(std::move(slices), layout, info);
}

std::vector<std::string> volume_detail::dicomFolderFiles(const std::string& directory) {
  return regularFiles(directory);
}

}  // namespace octvol
