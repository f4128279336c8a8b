// octsample: writes one of the synthetic volumes (samples/generators.h) to a raw or
// NIfTI-1 file, streaming it slab by slab so any size fits in memory. The file is
// written through format::AtomicOutput (a temporary beside OUT, renamed at the end)
// and the tools' signal handlers remove that temporary, so neither a failure nor an
// interrupt leaves a partial OUT behind.
#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <future>
#include <string>
#include <vector>

#include "common/progress_bar.h"
#include "common/tool_main.h"
#include "format/atomic_output.h"
#include "format/error.h"
#include "format/run_files.h"
#include "lib/util/number_list.h"
#include "samples/generators.h"
#include "samples/octsample_commands.h"

namespace {

using namespace octvol;
using namespace octvol::samples;

struct Options {
  SampleSpec spec;
  std::string output;
  bool quiet = false;
  bool force = false;  // replace an existing output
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

// A file written under a temporary name (format::AtomicOutput) and renamed to its
// path by commit(); dropped without commit (an error), the temporary is removed.
class OutputFile {
 public:
  OutputFile(const std::string& path, bool gzip, bool overwrite) : atomic_(path, overwrite) {
    const std::string& tmp = atomic_.tempPath();
    fd_ = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd_ < 0) fail("cannot create " + tmp, errno);
    if (gzip) {
      gz_ = gzdopen(fd_, "wb");
      if (!gz_) {
        const int err = errno;
        close();
        fail("cannot start a gzip stream in " + tmp, err);
      }
      gzbuffer(gz_, 1u << 20);
    }
  }
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile() { close(); }

  void write(const void* data, size_t bytes) {
    const char* p = static_cast<const char*>(data);
    while (bytes > 0) {
      const size_t chunk = std::min<size_t>(bytes, size_t(1) << 30);
      if (gz_) {
        if (gzwrite(gz_, p, unsigned(chunk)) != int(chunk))
          failGzip("cannot write " + atomic_.tempPath());
        p += chunk;
        bytes -= chunk;
      } else {
        const ssize_t n = ::write(fd_, p, chunk);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) fail("cannot write " + atomic_.tempPath(), n < 0 ? errno : ENOSPC);
        p += n;
        bytes -= size_t(n);
      }
    }
  }

  void commit() {
    errno = 0;
    const int rc = gz_ ? gzclose(gz_) : ::close(fd_);
    gz_ = nullptr;
    fd_ = -1;
    if (rc != 0) fail("cannot finish " + atomic_.tempPath(), errno);
    atomic_.commit();
  }

 private:
  void close() {
    if (gz_) {
      gzclose(gz_);
    } else if (fd_ >= 0) {
      ::close(fd_);
    }
    gz_ = nullptr;
    fd_ = -1;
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

  format::AtomicOutput atomic_;  // removes the temporary unless committed
  int fd_ = -1;
  gzFile gz_ = nullptr;
};

// ---- Writing -------------------------------------------------------------------------

void writeSample(const Options& options) {
  format::RunFiles files(options.force);
  files.addOutput(options.output, "-o");
  const OutputFormat format = outputFormatFor(options.output);
  const SampleSpec& spec = options.spec;
  const SampleGenerator generator(spec);
  std::array<char, 352> header{};
  if (format != OutputFormat::kRaw) header = niftiHeader(spec);

  OutputFile out(options.output, format == OutputFormat::kNiftiGz, options.force);
  if (format != OutputFormat::kRaw) out.write(header.data(), header.size());

  // Slabs of up to 32 slices and about 64 MiB bound the memory for any volume. Two
  // of them take turns, so that one is written while the next is generated.
  constexpr uint64_t kSlabBytes = uint64_t(64) << 20;
  const uint32_t slabSlices = uint32_t(std::clamp<uint64_t>(kSlabBytes / spec.sliceBytes(), 1, 32));
  std::vector<char> slabs[2];
  for (std::vector<char>& s : slabs) s.resize(spec.sliceBytes() * slabSlices);
  std::future<void> writing;  // after `out`, so it is waited for before out closes
  tools::ProgressBar bar("octsample " + options.output, !options.quiet);
  for (uint32_t z = 0, i = 0; z < spec.dims.z; z += slabSlices, ++i) {
    const uint32_t nz = std::min(slabSlices, spec.dims.z - z);
    char* slab = slabs[i % 2].data();
    generator.fillSlab(z, nz, slab);
    if (writing.valid()) writing.get();  // the other slab is free again; rethrows
    const size_t bytes = spec.sliceBytes() * nz;
    writing = std::async(std::launch::async, [&out, slab, bytes] { out.write(slab, bytes); });
    bar.update(double(z + nz) / spec.dims.z);
  }
  if (writing.valid()) writing.get();
  out.commit();
  bar.finish();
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
  app.add_flag("-f,--force", options.force, "replace OUTPUT if it exists");
  app.add_flag("-q,--quiet", options.quiet, "print nothing on success");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return octvol::tools::commandLineRefused("octsample", app, e);
  }

  return tools::runTool("octsample", [&] {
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
    return 0;
  });
}
