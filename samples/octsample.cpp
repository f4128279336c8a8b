// octsample: writes one of the synthetic volumes (samples/generators.h) to a raw or
// NIfTI-1 file, streaming it slab by slab so any size fits in memory. The file is
// written under a temporary name and renamed at the end, so a failure never leaves
// a partial OUT behind.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <future>
#include <string>
#include <vector>

#include "format/error.h"
#include "samples/generators.h"
#include "samples/octsample_commands.h"

namespace {

using namespace octvol;
using namespace octvol::samples;

struct Options {
  SampleSpec spec;
  std::string output;
  bool quiet = false;
};

enum class OutputFormat { kRaw, kNifti, kNiftiGz };

OutputFormat outputFormatFor(const std::string& path) {
  auto endsWith = [&](std::string_view s) {
    return path.size() > s.size() && path.compare(path.size() - s.size(), s.size(), s) == 0;
  };
  if (endsWith(".raw")) return OutputFormat::kRaw;
  if (endsWith(".nii")) return OutputFormat::kNifti;
  if (endsWith(".nii.gz")) return OutputFormat::kNiftiGz;
  throw UsageError("-o " + path + ": the name must end in .raw, .nii or .nii.gz");
}

}  // namespace

glm::u32vec3 octvol::samples::parseDims(const std::string& text) {
  glm::u32vec3 dims(0);
  const char* p = text.data();
  const char* end = text.data() + text.size();
  for (int a = 0; a < 3; ++a) {
    uint64_t v = 0;
    const auto [next, ec] = std::from_chars(p, end, v);
    const bool sepOk = a == 2 ? next == end : (next != end && (*next == ',' || *next == 'x'));
    if (ec != std::errc() || !sepOk || v == 0 || v > (uint64_t(1) << 31)) {
      throw UsageError("--dims " + text +
                       ": expected three whole numbers X,Y,Z, each in [1, 2^31]");
    }
    dims[a] = uint32_t(v);
    p = next + 1;
  }
  return dims;
}

namespace {

// ---- NIfTI-1 header ----------------------------------------------------------------

template <typename T>
void put(std::array<char, 352>& h, size_t offset, T value) {
  std::memcpy(h.data() + offset, &value, sizeof(T));
}

// The 348-byte header, then 4 zero bytes (no extensions), so the voxels start at 352.
// Unit spacing, identity qform and sform, scl_slope 1: the voxels are the values.
std::array<char, 352> niftiHeader(const SampleSpec& spec) {
  constexpr int32_t kHeaderSize = 348;
  if (std::max({spec.dims.x, spec.dims.y, spec.dims.z}) > 32767) {
    throw UsageError("NIfTI-1 allows at most 32767 voxels per axis; write a .raw file instead");
  }
  std::array<char, 352> h{};
  const std::string descrip =
      std::string("octsample ") + sampleKindName(spec.kind) + " seed " + std::to_string(spec.seed);
  const int16_t dim[8] = {
      3, int16_t(spec.dims.x), int16_t(spec.dims.y), int16_t(spec.dims.z), 1, 1, 1, 1};
  // Field by field, at the offsets of the NIfTI-1 standard (nifti1.h).
  put<int32_t>(h, 0, kHeaderSize);  // sizeof_hdr
  h[38] = 'r';                      // regular
  for (int i = 0; i < 8; ++i) {
    put<int16_t>(h, 40 + 2 * size_t(i), dim[i]);  // dim[8]
    put<float>(h, 76 + 4 * size_t(i), 1.0f);      // pixdim[8]; pixdim[0] is qfac
  }
  put<int16_t>(h, 70, int16_t(spec.float32 ? 16 : 2));  // datatype: FLOAT32 or UINT8
  put<int16_t>(h, 72, int16_t(spec.float32 ? 32 : 8));  // bitpix
  put<float>(h, 108, 352.0f);                           // vox_offset
  put<float>(h, 112, 1.0f);                             // scl_slope
  h[123] = 2;                                           // xyzt_units: millimetres
  std::memcpy(h.data() + 148, descrip.data(), std::min<size_t>(descrip.size(), 79));  // descrip
  put<int16_t>(h, 252, 1);                // qform_code: scanner
  put<int16_t>(h, 254, 1);                // sform_code: scanner
  put<float>(h, 280, 1.0f);               // srow_x = (1, 0, 0, 0)
  put<float>(h, 300, 1.0f);               // srow_y = (0, 1, 0, 0)
  put<float>(h, 320, 1.0f);               // srow_z = (0, 0, 1, 0)
  std::memcpy(h.data() + 344, "n+1", 4);  // magic
  return h;
}

// ---- Output file -------------------------------------------------------------------

// The temporary file a signal handler removes if Ctrl-C or a kill stops us, so an
// interrupted run leaves nothing behind either. Set while such a file exists.
volatile std::sig_atomic_t tmpFileExists = 0;
char tmpFilePath[4096];

extern "C" void removeTmpFileAndDie(int sig) {
  if (tmpFileExists) unlink(tmpFilePath);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

// A file written under OUT.tmp-XXXXXX and renamed to OUT by commit(); dropped
// without commit (an error), the temporary file is removed.
class OutputFile {
 public:
  OutputFile(const std::string& path, bool gzip) : path_(path), tmpPath_(path + ".tmp-XXXXXX") {
    fd_ = mkstemp(tmpPath_.data());
    if (fd_ < 0) fail("cannot create a file next to " + path_, errno);
    if (tmpPath_.size() < sizeof tmpFilePath) {
      std::memcpy(tmpFilePath, tmpPath_.c_str(), tmpPath_.size() + 1);
      tmpFileExists = 1;
      for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, removeTmpFileAndDie);
    }
    // mkstemp makes the file private; give it the permissions a plain create would.
    const mode_t mask = umask(0);
    umask(mask);
    fchmod(fd_, 0666 & ~mask);
    if (gzip) {
      gz_ = gzdopen(fd_, "wb");
      if (!gz_) {
        const int err = errno;
        discard();
        fail("cannot start a gzip stream in " + tmpPath_, err);
      }
      gzbuffer(gz_, 1u << 20);
    }
  }
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile() {
    if (!committed_) discard();
  }

  void write(const void* data, size_t bytes) {
    const char* p = static_cast<const char*>(data);
    while (bytes > 0) {
      const size_t chunk = std::min<size_t>(bytes, size_t(1) << 30);
      if (gz_) {
        if (gzwrite(gz_, p, unsigned(chunk)) != int(chunk)) failGzip("cannot write " + tmpPath_);
        p += chunk;
        bytes -= chunk;
      } else {
        const ssize_t n = ::write(fd_, p, chunk);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) fail("cannot write " + tmpPath_, n < 0 ? errno : ENOSPC);
        p += n;
        bytes -= size_t(n);
      }
    }
  }

  void commit() {
    errno = 0;
    const int rc = gz_ ? gzclose(gz_) : close(fd_);
    gz_ = nullptr;
    fd_ = -1;
    if (rc != 0) fail("cannot finish " + tmpPath_, errno);
    if (std::rename(tmpPath_.c_str(), path_.c_str()) != 0) {
      fail("cannot rename " + tmpPath_ + " to " + path_, errno);
    }
    committed_ = true;
    tmpFileExists = 0;
  }

 private:
  void discard() {
    if (gz_) {
      gzclose(gz_);
    } else if (fd_ >= 0) {
      close(fd_);
    }
    gz_ = nullptr;
    fd_ = -1;
    unlink(tmpPath_.c_str());
    tmpFileExists = 0;
  }

  [[noreturn]] static void fail(const std::string& what, int err) {
    throw IoError(what + ": " + std::strerror(err ? err : EIO));
  }
  [[noreturn]] void failGzip(const std::string& what) const {
    int zerr = 0;
    const char* message = gzerror(gz_, &zerr);
    if (zerr == Z_ERRNO) fail(what, errno);
    throw IoError(what + ": " + message);
  }

  std::string path_, tmpPath_;
  int fd_ = -1;
  gzFile gz_ = nullptr;
  bool committed_ = false;
};

// ---- Writing -------------------------------------------------------------------------

void writeSample(const Options& options) {
  const OutputFormat format = outputFormatFor(options.output);
  const SampleSpec& spec = options.spec;
  const SampleGenerator generator(spec);
  std::array<char, 352> header{};
  if (format != OutputFormat::kRaw) header = niftiHeader(spec);

  OutputFile out(options.output, format == OutputFormat::kNiftiGz);
  if (format != OutputFormat::kRaw) out.write(header.data(), header.size());

  // Slabs of up to 32 slices and about 64 MiB bound the memory for any volume. Two
  // of them take turns, so that one is written while the next is generated.
  constexpr uint64_t kSlabBytes = uint64_t(64) << 20;
  const uint32_t slabSlices = uint32_t(std::clamp<uint64_t>(kSlabBytes / spec.sliceBytes(), 1, 32));
  std::vector<char> slabs[2];
  for (std::vector<char>& s : slabs) s.resize(spec.sliceBytes() * slabSlices);
  std::future<void> writing;  // after `out`, so it is waited for before out closes
  const bool progress = !options.quiet && isatty(STDERR_FILENO);
  int shown = -1;
  for (uint32_t z = 0, i = 0; z < spec.dims.z; z += slabSlices, ++i) {
    const uint32_t nz = std::min(slabSlices, spec.dims.z - z);
    char* slab = slabs[i % 2].data();
    generator.fillSlab(z, nz, slab);
    if (writing.valid()) writing.get();  // the other slab is free again; rethrows
    const size_t bytes = spec.sliceBytes() * nz;
    writing = std::async(std::launch::async, [&out, slab, bytes] { out.write(slab, bytes); });
    const int percent = int(uint64_t(z + nz) * 100 / spec.dims.z);
    if (progress && percent != shown) {
      std::fprintf(stderr, "\roctsample: %3d%%", percent);
      shown = percent;
    }
  }
  if (writing.valid()) writing.get();
  out.commit();
  if (progress) std::fprintf(stderr, "\r               \r");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string_view(argv[1]) == "truth") return runTruth(argc - 1, argv + 1);
  CLI::App app{
      "Writes a synthetic volume as a raw or NIfTI-1 file.\n"
      "Kinds: knot (256^3), vessels (419x419x1218), marschner-lobb (41^3), "
      "demo (64x64x48); default sizes in parentheses.",
      "octsample"};
  app.footer(
      "Output by name: .raw (headerless, x fastest), .nii or .nii.gz (NIfTI-1).\n"
      "Unless -q, prints the kind, dims and type, e.g. `knot 256x256x256 uint8 -> knot.raw`,\n"
      "for octbuild's --dims and --type.\n\n"
      "Examples:\n"
      "  octsample knot -o knot.raw\n"
      "  octsample marschner-lobb --float -o ml.nii.gz\n"
      "  octsample vessels --dims 2048,2048,1024 --seed 7 -o big-vessels.raw\n\n"
      "`octsample truth marschner-lobb -o truth.exr ...` renders the analytic ground truth\n"
      "(see octsample truth --help).");
  std::string kindName, dimsText;
  Options options;
  bool float32 = false;
  uint64_t seed = 1;
  app.add_option("kind", kindName, "knot, vessels, marschner-lobb (or ml), demo")->required();
  app.add_option("-o,--output", options.output, "output file: .raw, .nii or .nii.gz")->required();
  app.add_option("--dims", dimsText, "size in voxels as X,Y,Z (default: the kind's own)");
  app.add_flag("--float", float32, "write float32 values in [0, 1] instead of uint8");
  app.add_option("--seed", seed, "picks the vessel tree (default 1)");
  app.add_flag("-q,--quiet", options.quiet, "print nothing on success");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 1;
  }

  try {
    const auto kind = parseSampleKind(kindName);
    if (!kind) {
      throw UsageError("unknown sample kind '" + kindName +
                       "'; expected knot, vessels, marschner-lobb (ml) or demo");
    }
    options.spec = defaultSpec(*kind);
    if (!dimsText.empty()) options.spec.dims = parseDims(dimsText);
    options.spec.float32 = float32;
    options.spec.seed = seed;
    writeSample(options);
    if (!options.quiet) {
      const glm::u32vec3 d = options.spec.dims;
      std::printf("%s %ux%ux%u %s -> %s\n", sampleKindName(*kind), d.x, d.y, d.z,
                  float32 ? "float32" : "uint8", options.output.c_str());
    }
  } catch (const std::exception& e) {  // our Errors, and bad_alloc for a slab too big
    std::fprintf(stderr, "octsample: %s\n", e.what());
    return 1;
  }
  return 0;
}
