#include "lib/build/export.h"

#include <fcntl.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

#include "format/atomic_output.h"
#include "format/error.h"

namespace octvol {

namespace {

void writeAll(int fd, const uint8_t* p, size_t n, const std::string& path) {
  while (n > 0) {
    ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw IoError("cannot write " + path + ": " + std::strerror(errno));
    }
    p += w;
    n -= size_t(w);
  }
}

}  // namespace

void exportRaw(const format::OctvFile& file, const std::string& outPath,
               const ExportOptions& options) {
  format::AtomicOutput out(outPath, options.overwrite);
  int fd = ::open(out.tempPath().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError("cannot create " + out.tempPath() + ": " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};

  const glm::u32vec3 dims = file.dims(), grid = file.brickGrid();
  const uint32_t b = file.brickSize();
  const size_t vb = format::voxelBytes(file.voxelType());
  const size_t rowBytes = size_t(dims.x) * vb;
  const size_t brickBytes = file.brickBytes();
  std::vector<uint8_t> layer(size_t(grid.x) * grid.y * brickBytes);
  std::vector<uint8_t> rows(rowBytes * dims.y * b);

  for (uint32_t bz = 0; bz < grid.z; ++bz) {
    tbb::parallel_for(uint32_t(0), grid.x * grid.y, [&](uint32_t i) {
      const glm::u32vec3 brick(i % grid.x, i / grid.x, bz);
      file.readBrick(file.brickIndex(brick), layer.data() + size_t(i) * brickBytes);
    });
    const uint32_t slices = std::min(b, dims.z - bz * b);
    for (uint32_t z = 0; z < slices; ++z)
      for (uint32_t y = 0; y < dims.y; ++y)
        for (uint32_t bx = 0; bx < grid.x; ++bx) {
          const uint32_t by = y / b;
          const uint8_t* src = layer.data() + (size_t(by) * grid.x + bx) * brickBytes +
                               ((size_t(z) * b + (y % b)) * b) * vb;
          const uint32_t x0 = bx * b, nx = std::min(b, dims.x - x0);
          std::memcpy(rows.data() + (size_t(z) * dims.y + y) * rowBytes + size_t(x0) * vb, src,
                      nx * vb);
        }
    const size_t bytes = size_t(slices) * dims.y * rowBytes;
    // Swapping is its own inverse: the readers' host-order conversion gives the output order.
    volume_detail::toHostOrder(rows.data(), bytes / vb, file.voxelType(), options.byteOrder);
    writeAll(fd, rows.data(), bytes, out.tempPath());
    if (options.progress) options.progress(double(bz + 1) / grid.z);
  }
  out.commit();
}

}  // namespace octvol
