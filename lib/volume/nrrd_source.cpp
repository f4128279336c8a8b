// NRRD (Teem's "nearly raw raster data"), read without Teem: a text header, then the
// voxels in the same file (.nrrd) or in a file the header names (.nhdr + "data file").
//
// The header is read once, up to its blank line (or the end of a detached header),
// and every field that changes what the voxels mean is either honoured or refused
// with a message; fields that only describe (content, labels, min/max...) are
// skipped. Raw voxels read like a raw file with a header (the shared pread() reader);
// gzip-compressed ones are one inflate stream read forward from the data's offset,
// and text ("ascii") ones one token stream, so slabs that arrive in increasing z cost
// one pass and a step back starts again from the top. Nothing the size of the volume
// is allocated here: sizes that the data cannot hold are refused before reading.
//
// World: "space directions" (one vector per axis, the columns of index -> world) and
// "space origin" (the first voxel's centre) give VolumeInfo::affine, converted to RAS
// from the anatomical space named by "space"; each axis's spacing is its direction's
// length. Spaces without an anatomical meaning (scanner-xyz, 3D-right-handed, or a
// bare "space dimension") give the spacing but no affine, since the affine is RAS by
// definition. Without directions, "spacings" gives the spacing.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/nrrd_header.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

using namespace nrrd_detail;

// Deflate emits at least one bit per 258-byte match, so no gzip stream inflates to
// more than ~1032 times its size (as in nifti_source.cpp).
constexpr double kMaxInflation = 1040;

std::string numberText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// ---- Gzip-compressed voxels ----

// Inflates one file region forward (gzip or zlib, concatenated members included),
// reading it in pieces with pread(); rewind() starts again. Owns no descriptor.
class InflateStream {
 public:
  InflateStream(const InputFile& file, uint64_t begin) : file_(file), begin_(begin) {
    if (inflateInit2(&z_, 15 + 32) != Z_OK)
      throw IoError("cannot start inflating " + file.path + ": out of memory");
    in_.resize(256 * 1024);
    filePos_ = begin_;
  }
  ~InflateStream() { inflateEnd(&z_); }
  InflateStream(const InflateStream&) = delete;
  InflateStream& operator=(const InflateStream&) = delete;

  void rewind() {
    inflateReset(&z_);
    z_.avail_in = 0;
    filePos_ = begin_;
    ended_ = false;
  }

  // Up to `n` inflated bytes; fewer only where the compressed data end (complete or
  // cut off: ended() tells which). Throws InputError on damaged data.
  uint64_t read(unsigned char* dst, uint64_t n) {
    uint64_t done = 0;
    while (done < n) {
      if (z_.avail_in == 0 && !refill()) break;
      if (ended_) {
        // Another gzip member may follow; anything else after the stream is not ours.
        if (z_.next_in[0] != 0x1f) break;
        inflateReset(&z_);
        ended_ = false;
      }
      z_.next_out = dst + done;
      z_.avail_out = uInt(std::min<uint64_t>(n - done, uint64_t(1) << 30));
      const uInt before = z_.avail_out;
      const int ret = inflate(&z_, Z_NO_FLUSH);
      done += before - z_.avail_out;
      if (ret == Z_STREAM_END) {
        ended_ = true;
      } else if (ret != Z_OK && ret != Z_BUF_ERROR) {
        throw InputError(file_.path + " holds damaged gzip data (" +
                         (z_.msg ? z_.msg : "inflate error " + std::to_string(ret)) +
                         ") near byte " + std::to_string(filePos_) +
                         "; the file is corrupt, or its encoding is not gzip");
      }
    }
    return done;
  }
  // The data ended where a stream did, not cut off inside one.
  bool ended() const { return ended_; }

 private:
  bool refill() {
    if (filePos_ >= file_.bytes) return false;
    const size_t got = file_.preadFully(
        in_.data(), size_t(std::min<uint64_t>(in_.size(), file_.bytes - filePos_)), filePos_);
    if (got == 0) return false;
    filePos_ += got;
    z_.next_in = in_.data();
    z_.avail_in = uInt(got);
    return true;
  }

  const InputFile& file_;
  uint64_t begin_;
  uint64_t filePos_;
  z_stream z_{};
  std::vector<unsigned char> in_;
  bool ended_ = false;
};

// Reads values of `bytes` bytes in increasing z from a forward stream; the base of
// the gzip and text sources. `skip` uncompressed bytes (gzip's byte skip) come first.
class StreamSource : public VolumeSource {
 public:
  StreamSource(std::unique_ptr<InputFile> file, NrrdHeader h)
      : file_(std::move(file)), h_(std::move(h)) {}
  const VolumeInfo& info() const override { return h_.info; }

 protected:
  std::unique_ptr<InputFile> file_;
  NrrdHeader h_;
};

class GzSource final : public StreamSource {
 public:
  GzSource(std::unique_ptr<InputFile> file, NrrdHeader h, uint64_t begin)
      : StreamSource(std::move(file), std::move(h)), stream_(*file_, begin) {}

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= h_.info.dims.z);
    const uint64_t slice = h_.info.sliceBytes();
    const uint64_t start = uint64_t(h_.byteSkip) + uint64_t(z0) * slice;
    if (start < position_) {
      stream_.rewind();  // a stream reads forward only: start again and skip
      position_ = 0;
    }
    if (start > position_) {
      scratch_.resize(size_t(std::min<uint64_t>(start - position_, uint64_t(1) << 20)));
      while (position_ < start) {
        const uint64_t want = std::min<uint64_t>(start - position_, scratch_.size());
        const uint64_t got = stream_.read(scratch_.data(), want);
        position_ += got;
        if (got < want) throwTruncated(start);
      }
    }
    const uint64_t bytes = uint64_t(nz) * slice;
    position_ += stream_.read(static_cast<unsigned char*>(dst), bytes);
    if (position_ < start + bytes) throwTruncated(start + bytes);
    if (z0 + nz == h_.info.dims.z && !endChecked_) checkEnd();
    volume_detail::toHostOrder(dst, uint64_t(nz) * h_.info.dims.x * h_.info.dims.y,
                               h_.info.sampleBytes(), h_.order);
  }

 private:
  [[noreturn]] void throwTruncated(uint64_t needed) const {
    const std::string how = stream_.ended() ? "the gzip stream ends" : "the gzip stream is cut off";
    throw InputError(file_->path + " is truncated: the header promises " +
                     std::to_string(h_.dataBytes) + " bytes of voxels (" + dimsText(h_.info.dims) +
                     ") after a byte skip of " + std::to_string(h_.byteSkip) +
                     ", so uncompressed byte " + std::to_string(needed) + " was needed, but " +
                     how + " after " + std::to_string(position_) +
                     " bytes; the file is damaged or incomplete");
  }

  // A slice or more after the voxels means the header's sizes or type are wrong.
  void checkEnd() {
    endChecked_ = true;
    const uint64_t slice = h_.info.sliceBytes();
    scratch_.resize(std::max<size_t>(scratch_.size(), size_t(std::min<uint64_t>(slice, 1 << 20))));
    uint64_t extra = 0;
    while (extra < slice) {
      const uint64_t want = std::min<uint64_t>(slice - extra, scratch_.size());
      const uint64_t got = stream_.read(scratch_.data(), want);
      extra += got;
      if (got < want) break;
    }
    position_ += extra;
    if (extra >= slice)
      throw InputError(file_->path + " holds at least a slice (" + std::to_string(slice) +
                       " bytes) more than the voxels its header describes: the header's sizes "
                       "or type do not match the data; fix them in the header");
  }

  InflateStream stream_;
  uint64_t position_ = 0;  // uncompressed bytes read so far
  bool endChecked_ = false;
  std::vector<unsigned char> scratch_;
};

// ---- Text voxels ----

// The smallest magnitude that rounds to infinity as a float: halfway past FLT_MAX.
constexpr double kFloatOverflow = 0x1.ffffffp127;

// Numbers separated by white space or commas, read forward through a buffer.
class TextSource final : public StreamSource {
 public:
  TextSource(std::unique_ptr<InputFile> file, NrrdHeader h, uint64_t begin)
      : StreamSource(std::move(file), std::move(h)), begin_(begin), filePos_(begin) {
    buffer_.resize(64 * 1024);
  }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= h_.info.dims.z);
    const uint64_t perSlice = uint64_t(h_.info.dims.x) * h_.info.dims.y;
    const uint64_t first = uint64_t(z0) * perSlice;
    if (first < index_) {
      filePos_ = begin_;
      have_ = used_ = 0;
      index_ = 0;
    }
    std::string token;
    while (index_ < first) {
      if (!nextToken(token)) throwTruncated();
      ++index_;
    }
    auto* out = static_cast<unsigned char*>(dst);
    const size_t bytes = h_.info.sampleBytes();
    for (uint64_t i = 0; i < uint64_t(nz) * perSlice; ++i) {
      if (!nextToken(token)) throwTruncated();
      store(token, out + i * bytes);
      ++index_;
    }
    if (index_ == h_.info.voxelCount() && nextToken(token))
      throw InputError(file_->path + " holds more values than its header's sizes (" +
                       dimsText(h_.info.dims) + ") describe, the first extra being \"" +
                       token.substr(0, 40) +
                       "\": the sizes do not match the data; fix them in the header");
  }

 private:
  [[noreturn]] void throwTruncated() const {
    throw InputError(file_->path + " is truncated: the header promises " +
                     std::to_string(h_.info.voxelCount()) + " values (" + dimsText(h_.info.dims) +
                     "), but the text ends after " + std::to_string(index_) +
                     "; the file is incomplete or its sizes are wrong");
  }

  int nextChar() {
    if (used_ == have_) {
      if (filePos_ >= file_->bytes) return -1;
      have_ = file_->preadFully(buffer_.data(), buffer_.size(), filePos_);
      used_ = 0;
      if (have_ == 0) return -1;
      filePos_ += have_;
    }
    return buffer_[used_++];
  }

  bool nextToken(std::string& token) {
    token.clear();
    int c;
    do {
      c = nextChar();
    } while (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ',');
    while (c >= 0 && c != ' ' && c != '\t' && c != '\n' && c != '\r' && c != ',') {
      if (token.size() >= 64)
        throw InputError(file_->path + ": value " + std::to_string(index_) +
                         " is longer than any number; the data are not ascii numbers");
      token += char(c);
      c = nextChar();
    }
    return !token.empty();
  }

  // One value, checked to fit the voxel type, in host order.
  void store(const std::string& t, unsigned char* out) const {
    const char* b = t.data();
    const char* e = b + t.size();
    if (b != e && *b == '+') ++b;
    auto bad = [&](const char* what) {
      throw InputError(file_->path + ": value " + std::to_string(index_) + " \"" + t + "\" " +
                       what + "; fix the data or the header's type");
    };
    if (h_.isFloat) {
      double v = 0;
      const auto [end, ec] = std::from_chars(b, e, v);
      if (end != e || ec == std::errc::invalid_argument) bad("is not a number");
      const bool isDouble = h_.info.wide == WideType::kFloat64;
      if (ec == std::errc::result_out_of_range ||
          (!isDouble && std::isfinite(v) && std::abs(v) >= kFloatOverflow))
        bad("is out of the range of the header's type");
      if (isDouble) {
        std::memcpy(out, &v, 8);
      } else {
        const auto f = float(v);
        std::memcpy(out, &f, 4);
      }
      return;
    }
    int64_t v = 0;
    const auto [end, ec] = std::from_chars(b, e, v);
    if (end != e || ec != std::errc()) bad("is not a whole number");
    int64_t lo = 0, hi = 0;
    const size_t bytes = h_.info.sampleBytes();
    if (h_.isSigned) {
      hi = bytes == 2 ? std::numeric_limits<int16_t>::max() : std::numeric_limits<int32_t>::max();
      lo = -hi - 1;
    } else {
      hi = bytes == 1   ? std::numeric_limits<uint8_t>::max()
           : bytes == 2 ? std::numeric_limits<uint16_t>::max()
                        : std::numeric_limits<uint32_t>::max();
    }
    if (v < lo || v > hi) bad("is out of the range of the header's type");
    if (bytes == 1) {
      out[0] = uint8_t(v);
    } else if (bytes == 2) {
      const auto s = uint16_t(v);
      std::memcpy(out, &s, 2);
    } else {
      const auto s = uint32_t(v);
      std::memcpy(out, &s, 4);
    }
  }

  uint64_t begin_;
  uint64_t filePos_;
  uint64_t index_ = 0;  // values read so far
  std::vector<unsigned char> buffer_;
  size_t have_ = 0, used_ = 0;
};

// ---- Opening ----

// The offset after `lines` more lines from `from` in the data file.
uint64_t skipLines(const InputFile& data, uint64_t from, uint64_t lines, const std::string& hdr) {
  std::vector<unsigned char> buf(64 * 1024);
  uint64_t at = from, seen = 0;
  while (seen < lines) {
    const size_t got = data.preadFully(buf.data(), buf.size(), at);
    if (got == 0)
      throw InputError(hdr + ": line skip " + std::to_string(lines) + ", but " + data.path +
                       " ends after " + std::to_string(seen) +
                       " lines of data; fix the header's line skip");
    size_t i = 0;
    for (; i < got && seen < lines; ++i)
      if (buf[i] == '\n') ++seen;
    at += i;
  }
  return at;
}

std::string typeText(const VolumeInfo& info) {
  return info.wide != WideType::kNone ? wideTypeName(info.wide) : format::voxelTypeName(info.type);
}

}  // namespace

std::unique_ptr<VolumeSource> openNrrdVolume(const std::string& path,
                                             const std::optional<glm::dvec3>& spacing) {
  const InputFile header(path, "");
  const HeaderText text = readHeaderText(header);
  NrrdHeader h = parseHeader(path, text, spacing);
  if (h.attached && !text.blankLine)
    throw InputError(path +
                     ": the header names no data file and no blank line ends it, so no voxels "
                     "follow; add \"data file: NAME\" or the missing data");

  auto data =
      std::make_unique<InputFile>(h.dataPath, h.attached ? "" : "the data file of " + path + ",");
  uint64_t begin = h.attached ? text.end : 0;
  if (h.lineSkip > 0) begin = skipLines(*data, begin, h.lineSkip, path);
  const std::string what = std::to_string(h.dataBytes) + " bytes of voxels (" +
                           dimsText(h.info.dims) + " " + typeText(h.info) + ")";

  switch (h.encoding) {
    case Encoding::kRaw: {
      uint64_t offset = 0;
      if (h.byteSkip == -1) {
        if (data->bytes < begin || data->bytes - begin < h.dataBytes)
          throw InputError(data->path + " is truncated: the header promises " + what +
                           " at the end of the file (byte skip -1), but only " +
                           std::to_string(data->bytes > begin ? data->bytes - begin : 0) +
                           " bytes follow the header; the file is incomplete or its sizes "
                           "are wrong");
        offset = data->bytes - h.dataBytes;
      } else {
        offset = begin + uint64_t(h.byteSkip);
        const uint64_t found = data->bytes > offset ? data->bytes - offset : 0;
        if (found < h.dataBytes)
          throw InputError(data->path + " is truncated: the header promises " + what +
                           " from byte " + std::to_string(offset) + ", so expected " +
                           std::to_string(h.dataBytes) + " bytes, found " + std::to_string(found) +
                           "; the file is incomplete or its sizes are " + "wrong");
        // A slice or more beyond the voxels: written with other sizes than it states.
        if (found - h.dataBytes >= h.info.sliceBytes())
          throw InputError(data->path + " holds " + std::to_string(found - h.dataBytes) +
                           " bytes after the " + what + " its header describes from byte " +
                           std::to_string(offset) +
                           ": the header's sizes or type do not match the data; fix them "
                           "(or give byte skip -1 if the voxels end the file)");
      }
      data.reset();  // the pread() reader opens its own
      return volume_detail::openContiguousVolume(h.dataPath, h.info, h.order, offset);
    }
    case Encoding::kGzip: {
      const double most = double(data->bytes - std::min(begin, data->bytes)) * kMaxInflation;
      if (double(h.dataBytes) + double(h.byteSkip) > most)
        throw InputError(data->path + " is truncated: the header promises " + what +
                         " after a byte skip of " + std::to_string(h.byteSkip) + ", but the " +
                         std::to_string(data->bytes - std::min(begin, data->bytes)) +
                         " gzip-compressed bytes from byte " + std::to_string(begin) +
                         " inflate to at most " + numberText(most) +
                         "; the file is incomplete or its sizes are wrong");
      return std::make_unique<GzSource>(std::move(data), std::move(h), begin);
    }
    case Encoding::kText: {
      // Each value takes a character and a separator (the last none).
      const uint64_t bytes = data->bytes - std::min(begin, data->bytes);
      if (h.info.voxelCount() > bytes / 2 + 1)
        throw InputError(data->path + " is truncated: the header promises " +
                         std::to_string(h.info.voxelCount()) + " ascii values (" +
                         dimsText(h.info.dims) + "), which need at least " +
                         std::to_string(2 * h.info.voxelCount() - 1) + " bytes, found " +
                         std::to_string(bytes) + "; the file is incomplete or its sizes are wrong");
      return std::make_unique<TextSource>(std::move(data), std::move(h), begin);
    }
  }
  OCTVOL_CHECK(false);
  return nullptr;
}

}  // namespace octvol
