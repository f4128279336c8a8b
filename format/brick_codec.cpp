#include "format/brick_codec.h"

#include <xxhash.h>
#include <zstd.h>

#include <memory>

#include "format/error.h"

namespace octvol::format {

namespace {

struct CCtxDeleter {
  void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};
struct DCtxDeleter {
  void operator()(ZSTD_DCtx* d) const { ZSTD_freeDCtx(d); }
};

ZSTD_CCtx* threadCCtx() {
  thread_local std::unique_ptr<ZSTD_CCtx, CCtxDeleter> ctx(ZSTD_createCCtx());
  return ctx.get();
}

ZSTD_DCtx* threadDCtx() {
  thread_local std::unique_ptr<ZSTD_DCtx, DCtxDeleter> ctx(ZSTD_createDCtx());
  return ctx.get();
}

}  // namespace

uint64_t checksum64(const void* data, size_t bytes) { return XXH3_64bits(data, bytes); }

size_t maxFrameBytes(size_t srcBytes) { return ZSTD_compressBound(srcBytes); }

void compressBrick(const void* src, size_t srcBytes, int level, CompressedBrick& out) {
  ZSTD_CCtx* ctx = threadCCtx();
  OCTVOL_CHECK(ctx != nullptr);
  ZSTD_CCtx_reset(ctx, ZSTD_reset_session_and_parameters);
  ZSTD_CCtx_setParameter(ctx, ZSTD_c_compressionLevel, level);
  ZSTD_CCtx_setParameter(ctx, ZSTD_c_checksumFlag, 1);
  ZSTD_CCtx_setParameter(ctx, ZSTD_c_contentSizeFlag, 1);
  out.bytes.resize(ZSTD_compressBound(srcBytes));
  size_t n = ZSTD_compress2(ctx, out.bytes.data(), out.bytes.size(), src, srcBytes);
  if (ZSTD_isError(n)) throw Error(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
  out.bytes.resize(n);
  out.checksum = checksum64(out.bytes.data(), n);
}

void decompressBrick(const uint8_t* frame, size_t frameBytes, uint64_t checksum, void* dst,
                     size_t dstBytes, const std::string& where) {
  if (checksum64(frame, frameBytes) != checksum)
    throw FormatError(where +
                      ": checksum mismatch, the file is damaged (rebuild it with octbuild)");
  unsigned long long content = ZSTD_getFrameContentSize(frame, frameBytes);
  if (content != dstBytes)
    throw FormatError(where + ": frame holds " +
                      (content == ZSTD_CONTENTSIZE_ERROR ? std::string("no valid zstd frame")
                                                         : std::to_string(content) + " bytes") +
                      ", expected " + std::to_string(dstBytes));
  size_t n = ZSTD_decompressDCtx(threadDCtx(), dst, dstBytes, frame, frameBytes);
  if (ZSTD_isError(n) || n != dstBytes)
    throw FormatError(where + ": cannot decompress (" +
                      (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "short output") + ")");
}

}  // namespace octvol::format
