// Walking one DICOM file's elements (PS3.5 section 7): the meta header in explicit VR
// little endian, then the data set in its transfer syntax, every length checked
// against the file before anything is read or skipped.
#include "lib/volume/dicom_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "format/error.h"

namespace octvol::dicom_detail {

namespace {

constexpr uint64_t kPreambleBytes = 128;
constexpr uint32_t kUndefinedLength = 0xFFFFFFFFu;
constexpr int kMaxDepth = 32;             // nested sequences; real files use a handful
constexpr uint64_t kMaxKeptValue = 1024;  // longest value of a kept tag (UIDs are 64)

constexpr uint32_t tagOf(uint16_t group, uint16_t element) {
  return uint32_t(group) << 16 | element;
}
constexpr uint32_t kItem = tagOf(0xFFFE, 0xE000);
constexpr uint32_t kItemEnd = tagOf(0xFFFE, 0xE00D);
constexpr uint32_t kSequenceEnd = tagOf(0xFFFE, 0xE0DD);
constexpr uint32_t kTransferSyntax = tagOf(0x0002, 0x0010);
constexpr uint32_t kPixelData = tagOf(0x7FE0, 0x0010);

std::string tagText(uint32_t tag) {
  char text[16];
  std::snprintf(text, sizeof text, "(%04X,%04X)", tag >> 16, tag & 0xFFFF);
  return text;
}

// ---- Bytes of the file ----

// pread() through a 64 KiB window, so that walking many small elements costs few calls.
class FileBytes {
 public:
  explicit FileBytes(const std::string& path) : path_(path) {
    // O_NONBLOCK: a FIFO put in place of the file after the caller's check does not hang.
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd_ < 0)
      throw IoError("cannot open " + path + ": " + std::strerror(errno) +
                    "; check the folder's permissions");
    struct stat st {};
    if (::fstat(fd_, &st) != 0) {
      const int err = errno;
      ::close(fd_);
      throw IoError("cannot stat " + path + ": " + std::strerror(err));
    }
    if (!S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw InputError(path + " is not a regular file");
    }
    size_ = uint64_t(st.st_size);
  }
  ~FileBytes() { ::close(fd_); }
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;

  uint64_t size() const { return size_; }

  // Copies [offset, offset + n) into dst; false when the file ends before.
  bool read(uint64_t offset, size_t n, void* dst) {
    if (offset > size_ || n > size_ - offset) return false;
    auto* out = static_cast<unsigned char*>(dst);
    while (n > 0) {
      if (offset < windowStart_ || offset >= windowStart_ + windowBytes_) fill(offset);
      const size_t from = size_t(offset - windowStart_);
      const size_t take = std::min(n, windowBytes_ - from);
      std::memcpy(out, window_ + from, take);
      out += take;
      offset += take;
      n -= take;
    }
    return true;
  }

 private:
  void fill(uint64_t offset) {
    windowStart_ = offset;
    windowBytes_ = 0;
    while (windowBytes_ == 0) {
      const ssize_t r = ::pread(fd_, window_, sizeof window_, off_t(offset));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) throw IoError("cannot read " + path_ + ": " + std::strerror(errno));
      if (r == 0)
        throw InputError(path_ + " became shorter while it was read; was it being written?");
      windowBytes_ = size_t(r);
    }
  }

  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
  unsigned char window_[64 * 1024];
  uint64_t windowStart_ = 0;
  size_t windowBytes_ = 0;
};

// ---- Values ----

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  size_t first = 0;
  while (first < s.size() && s[first] == ' ') ++first;
  return s.substr(first);
}

// Element headers and the walk over them.
class Walker {
 public:
  Walker(FileBytes& bytes, DicomFile& out) : bytes_(bytes), out_(out) {}

  void walk() {
    uint64_t pos = kPreambleBytes + 4;
    // The meta header (group 0002) is always explicit VR little endian.
    const Encoding meta{true, false};
    while (pos < bytes_.size()) {
      uint16_t group = 0;
      if (!bytes_.read(pos, 2, &group) || group != 0x0002) break;
      const Header h = header(pos, meta, bytes_.size());
      if (h.length == kUndefinedLength) fail(h, "has an undefined length in the meta header");
      if (h.tag == kTransferSyntax) out_.transferSyntax = text(h);
      pos = h.value + h.length;
    }
    const Encoding data = dataEncoding();
    uint32_t previous = 0;
    while (pos < bytes_.size()) {
      const Header h = header(pos, data, bytes_.size());
      // Tags ascend in a data set (PS3.5 7.1); out of order means damage.
      if (h.tag <= previous) fail(h, "follows " + tagText(previous) + ": tags out of order");
      previous = h.tag;
      if (h.tag == kPixelData) {
        pixelData(h, data);
        return;  // what follows (padding, signatures) is not needed
      }
      if (h.length == kUndefinedLength) {
        pos = sequence(h, data, 1);
      } else {
        keep(h, data);
        pos = h.value + h.length;
      }
    }
  }

 private:
  struct Encoding {
    bool explicitVr = true;
    bool bigEndian = false;
  };
  struct Header {
    uint32_t tag = 0;
    char vr[3] = {0, 0, 0};  // "" in implicit VR and for items
    uint64_t value = 0;      // offset of the value
    uint64_t length = 0;     // kUndefinedLength, or bytes (checked to fit)
  };

  [[noreturn]] void fail(const Header& h, const std::string& what) const {
    throw InputError(out_.path + ": element " + tagText(h.tag) + " at byte " +
                     std::to_string(h.value) + " " + what +
                     "; the file is damaged or truncated: replace it or remove it from the folder");
  }
  [[noreturn]] void truncated(uint64_t at, const std::string& what) const {
    throw InputError(out_.path + " is truncated: " + what + " at byte " + std::to_string(at) +
                     " runs past its end (" + std::to_string(bytes_.size()) +
                     " bytes); replace the file or remove it from the folder");
  }

  uint16_t u16(const unsigned char* p, bool big) const {
    return big ? uint16_t(p[0] << 8 | p[1]) : uint16_t(p[1] << 8 | p[0]);
  }
  uint32_t u32(const unsigned char* p, bool big) const {
    return big ? uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]
               : uint32_t(p[3]) << 24 | uint32_t(p[2]) << 16 | uint32_t(p[1]) << 8 | p[0];
  }

  static bool longForm(const char* vr) {
    for (const char* v :
         {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "SV", "UC", "UN", "UR", "UT", "UV"})
      if (vr[0] == v[0] && vr[1] == v[1]) return true;
    return false;
  }

  // The element header at `pos`; a defined length must end by `end`.
  Header header(uint64_t pos, const Encoding& enc, uint64_t end) const {
    unsigned char b[12];
    Header h;
    if (!bytes_.read(pos, 8, b) || pos + 8 > end) truncated(pos, "an element header");
    h.tag = uint32_t(u16(b, enc.bigEndian)) << 16 | u16(b + 2, enc.bigEndian);
    if (h.tag >> 16 == 0xFFFE || !enc.explicitVr) {
      // Items and delimiters carry no VR in any transfer syntax.
      h.length = u32(b + 4, enc.bigEndian);
      h.value = pos + 8;
    } else {
      h.vr[0] = char(b[4]);
      h.vr[1] = char(b[5]);
      h.value = pos + 8;
      if (!(h.vr[0] >= 'A' && h.vr[0] <= 'Z' && h.vr[1] >= 'A' && h.vr[1] <= 'Z'))
        fail(h, "has no valid VR (the bytes are not a DICOM element)");
      if (longForm(h.vr)) {
        if (!bytes_.read(pos + 8, 4, b + 8) || pos + 12 > end) truncated(pos, "an element header");
        h.length = u32(b + 8, enc.bigEndian);
        h.value = pos + 12;
      } else {
        h.length = u16(b + 6, enc.bigEndian);
      }
    }
    if (h.length != kUndefinedLength && (h.value > end || h.length > end - h.value))
      truncated(h.value,
                "the " + std::to_string(h.length) + "-byte value of element " + tagText(h.tag));
    return h;
  }

  Encoding dataEncoding() {
    const std::string& ts = out_.transferSyntax;
    if (ts.empty())
      throw InputError(out_.path +
                       ": the meta header names no transfer syntax (0002,0010); the file is "
                       "damaged: replace it or remove it from the folder");
    if (ts == "1.2.840.10008.1.2") return {false, false};
    if (ts == "1.2.840.10008.1.2.1") return {true, false};
    if (ts == "1.2.840.10008.1.2.2") {
      out_.bigEndian = true;
      return {true, true};
    }
    if (ts == "1.2.840.10008.1.2.1.99")
      throw InputError(out_.path +
                       " uses the deflated transfer syntax, which is not read; convert the "
                       "series with gdcmconv --raw");
    // JPEG, JPEG-LS, JPEG 2000, HTJ2K, MPEG (1.2.840.10008.1.2.4.*) and RLE (.2.5):
    // explicit VR little endian with the pixels in fragments, for GDCM to decode.
    if (ts.rfind("1.2.840.10008.1.2.4.", 0) == 0 || ts == "1.2.840.10008.1.2.5") {
      out_.encapsulated = true;
      return {true, false};
    }
    throw InputError(out_.path + ": transfer syntax " + ts +
                     " is not one this reader knows; convert the series with gdcmconv --raw");
  }

  // Skips the undefined-length element `h` (a sequence: items until its delimiter);
  // returns the position after it.
  uint64_t sequence(const Header& h, const Encoding& enc, int depth) {
    Encoding inner = enc;
    if (enc.explicitVr) {
      if (std::strcmp(h.vr, "UN") == 0)
        inner = {false, false};  // undefined-length UN: implicit VR little endian (CP-246)
      else if (std::strcmp(h.vr, "SQ") != 0)
        fail(h, std::string("has an undefined length, which VR ") + h.vr + " cannot have");
    }
    if (depth > kMaxDepth)
      fail(h, "nests sequences more than " + std::to_string(kMaxDepth) + " deep");
    uint64_t pos = h.value;
    for (;;) {
      const Header item = header(pos, inner, bytes_.size());
      if (item.tag == kSequenceEnd) return item.value;
      if (item.tag != kItem) fail(item, "stands where a sequence item should be");
      pos = item.length == kUndefinedLength ? itemBody(item.value, inner, depth)
                                            : item.value + item.length;
    }
  }

  // An undefined-length item's elements, up to its delimiter.
  uint64_t itemBody(uint64_t pos, const Encoding& enc, int depth) {
    for (;;) {
      const Header h = header(pos, enc, bytes_.size());
      if (h.tag == kItemEnd) return h.value;
      if (h.tag >> 16 == 0xFFFE) fail(h, "stands where an element of an item should be");
      pos = h.length == kUndefinedLength ? sequence(h, enc, depth + 1) : h.value + h.length;
    }
  }

  void pixelData(const Header& h, const Encoding& enc) {
    out_.hasPixelData = true;
    if (h.length != kUndefinedLength) {
      if (out_.encapsulated)
        fail(h, "holds native pixel data, but the transfer syntax " + out_.transferSyntax +
                    " is a compressed one");
      out_.pixelData = {h.value, h.length};
      return;
    }
    if (!out_.encapsulated)
      fail(h, "holds pixel fragments, but the transfer syntax " + out_.transferSyntax +
                  " is not a compressed one");
    // Items: the basic offset table, then the fragments, then the delimiter.
    uint64_t pos = h.value;
    bool table = true;
    for (;;) {
      const Header item = header(pos, enc, bytes_.size());
      if (item.tag == kSequenceEnd) break;
      if (item.tag != kItem || item.length == kUndefinedLength)
        fail(item, "stands where a pixel fragment should be");
      if (!table) out_.fragments.push_back({item.value, item.length});
      table = false;
      pos = item.value + item.length;
    }
    if (out_.fragments.empty()) fail(h, "holds no pixel fragments");
  }

  // ---- The values kept ----

  std::string text(const Header& h) const {
    if (h.length > kMaxKeptValue)
      fail(h, "is " + std::to_string(h.length) + " bytes long, far longer than such a value");
    std::string s(size_t(h.length), '\0');
    bytes_.read(h.value, s.size(), s.data());
    return trimmed(std::move(s));
  }

  // A decimal string (DS) or integer string (IS) list, each value finite; `count`
  // values exactly when count > 0. Empty: absent.
  std::vector<double> numbers(const Header& h, size_t count, const char* name) const {
    const std::string s = text(h);
    std::vector<double> out;
    if (s.empty()) return out;
    size_t start = 0;
    for (;;) {
      const size_t end = std::min(s.find('\\', start), s.size());
      const std::string item = trimmed(s.substr(start, end - start));
      char* stop = nullptr;
      const double v = std::strtod(item.c_str(), &stop);
      if (item.empty() || *stop != '\0' || !std::isfinite(v))
        fail(h, std::string("(") + name + ") holds \"" + s + "\", not a list of numbers");
      out.push_back(v);
      if (end == s.size()) break;
      start = end + 1;
    }
    if (count > 0 && out.size() != count)
      fail(h, std::string("(") + name + ") holds " + std::to_string(out.size()) + " numbers, not " +
                  std::to_string(count));
    return out;
  }

  std::optional<double> number(const Header& h, const char* name) const {
    const std::vector<double> v = numbers(h, 0, name);
    if (v.empty()) return std::nullopt;
    return v.front();  // a DS of several values where one is meant: the first
  }

  std::optional<int64_t> integer(const Header& h, const char* name) const {
    const std::optional<double> v = number(h, name);
    if (!v) return std::nullopt;
    if (*v != std::floor(*v) || std::fabs(*v) > 9e15)
      fail(h, std::string("(") + name + ") is " + std::to_string(*v) + ", not a whole number");
    return int64_t(*v);
  }

  std::optional<uint16_t> unsignedShort(const Header& h, const Encoding& enc,
                                        const char* name) const {
    if (h.length == 0) return std::nullopt;
    if (h.vr[0] && std::strcmp(h.vr, "US") != 0 && std::strcmp(h.vr, "SS") != 0)
      fail(h, std::string("(") + name + ") has VR " + h.vr + ", not US");
    if (h.length != 2)
      fail(h, std::string("(") + name + ") is " + std::to_string(h.length) + " bytes long, not 2");
    unsigned char b[2];
    bytes_.read(h.value, 2, b);
    return u16(b, enc.bigEndian);
  }

  void keep(const Header& h, const Encoding& enc) {
    switch (h.tag) {
      case tagOf(0x0008, 0x0016):
        out_.sopClass = text(h);
        break;
      case tagOf(0x0008, 0x0060):
        out_.modality = text(h);
        break;
      case tagOf(0x0008, 0x103E):
        out_.seriesDescription = text(h);
        break;
      case tagOf(0x0018, 0x0050):
        out_.sliceThickness = number(h, "SliceThickness");
        break;
      case tagOf(0x0018, 0x0088):
        out_.spacingBetweenSlices = number(h, "SpacingBetweenSlices");
        break;
      case tagOf(0x0020, 0x000E):
        out_.seriesUid = text(h);
        break;
      case tagOf(0x0020, 0x0013):
        out_.instanceNumber = integer(h, "InstanceNumber");
        break;
      case tagOf(0x0020, 0x0032):
        out_.position = numbers(h, 3, "ImagePositionPatient");
        break;
      case tagOf(0x0020, 0x0037):
        out_.orientation = numbers(h, 6, "ImageOrientationPatient");
        break;
      case tagOf(0x0028, 0x0002):
        out_.samplesPerPixel = unsignedShort(h, enc, "SamplesPerPixel");
        break;
      case tagOf(0x0028, 0x0004):
        out_.photometric = text(h);
        break;
      case tagOf(0x0028, 0x0008):
        out_.numberOfFrames = integer(h, "NumberOfFrames");
        break;
      case tagOf(0x0028, 0x0010):
        out_.rows = unsignedShort(h, enc, "Rows");
        break;
      case tagOf(0x0028, 0x0011):
        out_.columns = unsignedShort(h, enc, "Columns");
        break;
      case tagOf(0x0028, 0x0030):
        out_.pixelSpacing = numbers(h, 2, "PixelSpacing");
        break;
      case tagOf(0x0028, 0x0100):
        out_.bitsAllocated = unsignedShort(h, enc, "BitsAllocated");
        break;
      case tagOf(0x0028, 0x0101):
        out_.bitsStored = unsignedShort(h, enc, "BitsStored");
        break;
      case tagOf(0x0028, 0x0102):
        out_.highBit = unsignedShort(h, enc, "HighBit");
        break;
      case tagOf(0x0028, 0x0103):
        out_.pixelRepresentation = unsignedShort(h, enc, "PixelRepresentation");
        break;
      case tagOf(0x0028, 0x1052):
        out_.rescaleIntercept = number(h, "RescaleIntercept");
        break;
      case tagOf(0x0028, 0x1053):
        out_.rescaleSlope = number(h, "RescaleSlope");
        break;
      case tagOf(0x0028, 0x1054):
        out_.rescaleType = text(h);
        break;
      default:
        break;
    }
  }

  FileBytes& bytes_;
  DicomFile& out_;
};

}  // namespace

std::optional<DicomFile> readDicomFile(const std::string& path) {
  FileBytes bytes(path);
  char magic[4];
  if (!bytes.read(kPreambleBytes, 4, magic) || std::memcmp(magic, "DICM", 4) != 0)
    return std::nullopt;
  DicomFile out;
  out.path = path;
  Walker(bytes, out).walk();
  return out;
}

}  // namespace octvol::dicom_detail
