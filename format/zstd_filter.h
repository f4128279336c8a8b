/* The Zstandard HDF5 filter, registered id 32015 (H5Z_FILTER_ZSTD).
 *
 * Same id and cd_values convention as the widely used HDF5 zstd plugin
 * (HDF5Plugin-Zstandard, hdf5plugin, h5py users): cd_values[0], optional, is the
 * compression level (an int stored as unsigned, so negative "fast" levels survive
 * the cast; clamped to zstd's range; default 3). Every chunk is one zstd frame that
 * records its content size, so any zstd-32015 reader decodes what this filter
 * writes, and this filter decodes their frames (content size present or not,
 * several frames back to back).
 *
 * The same class serves two builds: it is linked into octvol_format (the library
 * registers it in-process with octvol_register_zstd_filter) and into the dynamic
 * plugin h5zzstd_octvol (format/plugin/h5z_zstd_plugin.c), which h5dump and other
 * HDF5 tools load through HDF5_PLUGIN_PATH. */
#ifndef OCTVOL_FORMAT_ZSTD_FILTER_H
#define OCTVOL_FORMAT_ZSTD_FILTER_H

#include <hdf5.h>

#ifdef __cplusplus
extern "C" {
#endif

#define OCTVOL_H5Z_FILTER_ZSTD 32015
/* The level used when cd_values is empty. */
#define OCTVOL_ZSTD_DEFAULT_LEVEL 3

/* Encoder and decoder for filter id OCTVOL_H5Z_FILTER_ZSTD. */
extern const H5Z_class2_t octvol_zstd_filter_class;

/* Makes the filter available to this process: registers octvol_zstd_filter_class
 * with H5Zregister unless H5Zfilter_avail already reports id 32015 (registered
 * earlier, or found as a plugin on HDF5_PLUGIN_PATH). Cheap to call again: it
 * re-checks, so it also recovers after H5close(). Returns 0 on success, -1 on
 * failure. Not thread-safe (neither is serial HDF5). */
int octvol_register_zstd_filter(void);

#ifdef __cplusplus
}
#endif

#endif /* OCTVOL_FORMAT_ZSTD_FILTER_H */
