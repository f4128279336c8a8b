/* The Zstandard HDF5 filter (id 32015); see zstd_filter.h.
 *
 * HDF5 filter contract: the function gets the chunk in *buf (nbytes valid bytes,
 * *buf_size allocated), may replace the buffer, and returns the number of valid
 * bytes in the (new) *buf, or 0 for failure. On failure the buffer is left as it
 * came, so HDF5 still owns and frees it. Buffers are exchanged with HDF5 through
 * H5allocate_memory / H5resize_memory / H5free_memory, the library's own
 * allocator, which is what it frees filter output with. */
#include "format/zstd_filter.h"

#include <stddef.h>
#include <stdint.h>
#include <zstd.h>
#include <zstd_errors.h>

/* No chunk is larger than this: HDF5 caps a chunk at 4 GiB. Anything that claims
 * or grows to more is hostile or corrupt, and is refused before it is allocated. */
#if SIZE_MAX > 0xFFFFFFFFu
#define OCTVOL_ZSTD_MAX_OUTPUT ((size_t)1 << 32)
#else
#define OCTVOL_ZSTD_MAX_OUTPUT ((size_t)SIZE_MAX)
#endif

/* First output guess when a frame does not record its content size. */
#define OCTVOL_ZSTD_MIN_GUESS ((size_t)64 << 10)

static int clamp_level(size_t cd_nelmts, const unsigned int cd_values[]) {
  int level = OCTVOL_ZSTD_DEFAULT_LEVEL;
  if (cd_nelmts > 0 && cd_values != NULL) {
    /* Stored as unsigned; the bit pattern of a negative level reads back as one. */
    level = (int)cd_values[0];
  }
  if (level < ZSTD_minCLevel()) level = ZSTD_minCLevel();
  if (level > ZSTD_maxCLevel()) level = ZSTD_maxCLevel();
  return level;
}

static size_t zstd_compress_chunk(size_t cd_nelmts, const unsigned int cd_values[], size_t nbytes,
                                  size_t* buf_size, void** buf) {
  const size_t bound = ZSTD_compressBound(nbytes);
  if (ZSTD_isError(bound) || bound == 0) return 0;

  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  if (cctx == NULL) return 0;
  size_t result = 0;
  void* out = NULL;
  if (ZSTD_isError(ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel,
                                          clamp_level(cd_nelmts, cd_values))) ||
      ZSTD_isError(ZSTD_CCtx_setParameter(cctx, ZSTD_c_contentSizeFlag, 1)) ||
      ZSTD_isError(ZSTD_CCtx_setParameter(cctx, ZSTD_c_checksumFlag, 0))) {
    goto done;
  }
  out = H5allocate_memory(bound, 0);
  if (out == NULL) goto done;
  result = ZSTD_compress2(cctx, out, bound, *buf, nbytes);
  if (ZSTD_isError(result) || result == 0) {
    result = 0;
    goto done;
  }
  H5free_memory(*buf);
  *buf = out;
  *buf_size = bound;
  out = NULL;

done:
  if (out != NULL) H5free_memory(out);
  ZSTD_freeCCtx(cctx);
  return result;
}

/* Decodes `in` (one or more frames) with the streaming API into a buffer that
 * starts at `guess` bytes and doubles up to OCTVOL_ZSTD_MAX_OUTPUT. On success
 * returns the decoded size, with the buffer in *out / *out_cap; 0 on any error. */
static size_t zstd_decompress_stream(ZSTD_DCtx* dctx, const void* in, size_t in_size, size_t guess,
                                     void** out, size_t* out_cap) {
  size_t cap = guess;
  if (cap < OCTVOL_ZSTD_MIN_GUESS) cap = OCTVOL_ZSTD_MIN_GUESS;
  if (cap > OCTVOL_ZSTD_MAX_OUTPUT) cap = OCTVOL_ZSTD_MAX_OUTPUT;
  void* dst = H5allocate_memory(cap, 0);
  if (dst == NULL) return 0;

  if (ZSTD_isError(ZSTD_DCtx_reset(dctx, ZSTD_reset_session_only))) goto fail;
  ZSTD_inBuffer input = {in, in_size, 0};
  ZSTD_outBuffer output = {dst, cap, 0};
  for (;;) {
    const size_t ret = ZSTD_decompressStream(dctx, &output, &input);
    if (ZSTD_isError(ret)) goto fail;
    if (ret == 0 && input.pos == input.size) break; /* last frame done and flushed */
    if (output.pos == output.size) {
      /* Output full: grow, unless it is already as large as any chunk can be. */
      if (cap >= OCTVOL_ZSTD_MAX_OUTPUT) goto fail;
      size_t grown = cap > OCTVOL_ZSTD_MAX_OUTPUT / 2 ? OCTVOL_ZSTD_MAX_OUTPUT : cap * 2;
      void* bigger = H5resize_memory(dst, grown);
      if (bigger == NULL) goto fail;
      dst = bigger;
      cap = grown;
      output.dst = dst;
      output.size = cap;
    } else if (input.pos == input.size) {
      /* Room left to flush into, no input left, frame unfinished: truncated. */
      goto fail;
    }
  }
  if (output.pos == 0) goto fail; /* 0 is HDF5's failure value anyway */
  *out = dst;
  *out_cap = cap;
  return output.pos;

fail:
  H5free_memory(dst);
  return 0;
}

static size_t zstd_decompress_chunk(size_t nbytes, size_t* buf_size, void** buf) {
  const unsigned long long content = ZSTD_getFrameContentSize(*buf, nbytes);
  if (content == ZSTD_CONTENTSIZE_ERROR) return 0; /* not a zstd frame, or too short */
  if (content != ZSTD_CONTENTSIZE_UNKNOWN && content > (unsigned long long)OCTVOL_ZSTD_MAX_OUTPUT)
    return 0; /* claims more than any chunk holds */
  /* Each block decodes to at most ZSTD_BLOCKSIZE_MAX bytes and costs at least a
   * 3-byte header, so a frame this short cannot hold what it claims: refuse it
   * rather than allocate for it. */
  if (content != ZSTD_CONTENTSIZE_UNKNOWN &&
      content > ((unsigned long long)nbytes / 3 + 1) * (unsigned long long)ZSTD_BLOCKSIZE_MAX)
    return 0;

  ZSTD_DCtx* dctx = ZSTD_createDCtx();
  if (dctx == NULL) return 0;
  void* out = NULL;
  size_t cap = 0;
  size_t result = 0;

  if (content != ZSTD_CONTENTSIZE_UNKNOWN && content > 0) {
    /* Usual case: one frame that records its size; decode it in one pass. */
    cap = (size_t)content;
    out = H5allocate_memory(cap, 0);
    if (out == NULL) goto done;
    result = ZSTD_decompressDCtx(dctx, out, cap, *buf, nbytes);
    if (!ZSTD_isError(result)) {
      if (result != cap) result = 0; /* cannot happen for a valid frame */
      goto done;
    }
    const ZSTD_ErrorCode code = ZSTD_getErrorCode(result);
    result = 0;
    H5free_memory(out);
    out = NULL;
    /* Several frames back to back hold more than the first one says: stream them.
     * Every other error is a corrupt or hostile chunk. */
    if (code != ZSTD_error_dstSize_tooSmall) goto done;
    result = zstd_decompress_stream(
        dctx, *buf, nbytes, cap > OCTVOL_ZSTD_MAX_OUTPUT / 2 ? OCTVOL_ZSTD_MAX_OUTPUT : cap * 2,
        &out, &cap);
  } else {
    /* Size not recorded (a streamed frame), or an empty first frame that may be
     * followed by others: grow the output as it decodes. */
    size_t guess = nbytes > OCTVOL_ZSTD_MAX_OUTPUT / 4 ? OCTVOL_ZSTD_MAX_OUTPUT : nbytes * 4;
    result = zstd_decompress_stream(dctx, *buf, nbytes, guess, &out, &cap);
  }

done:
  ZSTD_freeDCtx(dctx);
  if (result == 0) {
    if (out != NULL) H5free_memory(out);
    return 0;
  }
  H5free_memory(*buf);
  *buf = out;
  *buf_size = cap;
  return result;
}

static size_t octvol_zstd_filter(unsigned int flags, size_t cd_nelmts,
                                 const unsigned int cd_values[], size_t nbytes, size_t* buf_size,
                                 void** buf) {
  if (buf == NULL || *buf == NULL || buf_size == NULL || nbytes == 0) return 0;
  if (flags & H5Z_FLAG_REVERSE) return zstd_decompress_chunk(nbytes, buf_size, buf);
  return zstd_compress_chunk(cd_nelmts, cd_values, nbytes, buf_size, buf);
}

const H5Z_class2_t octvol_zstd_filter_class = {
    H5Z_CLASS_T_VERS,                             /* version */
    (H5Z_filter_t)OCTVOL_H5Z_FILTER_ZSTD,         /* id */
    1,                                            /* encoder_present */
    1,                                            /* decoder_present */
    "Zstandard compression: http://www.zstd.net", /* name */
    NULL,                                         /* can_apply */
    NULL,                                         /* set_local */
    octvol_zstd_filter,                           /* filter */
};

int octvol_register_zstd_filter(void) {
  htri_t avail = 0;
  H5E_BEGIN_TRY { avail = H5Zfilter_avail((H5Z_filter_t)OCTVOL_H5Z_FILTER_ZSTD); }
  H5E_END_TRY;
  if (avail > 0) return 0;
  if (H5Zregister(&octvol_zstd_filter_class) < 0) return -1;
  return 0;
}
