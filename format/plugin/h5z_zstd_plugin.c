/* Dynamic-plugin entry points for the zstd filter (id 32015), built as the module
 * h5zzstd_octvol. HDF5 dlopens every library on HDF5_PLUGIN_PATH when it meets a
 * filter it does not know, and asks each for its type and class; with the path
 * pointing at this module, h5dump, h5py and other HDF5 tools read octvol's
 * zstd-compressed datasets. The module builds with -fvisibility=hidden, so only
 * these two symbols are exported. */
#include <H5PLpublic.h>
#include <hdf5.h>

#include "format/zstd_filter.h"

#define OCTVOL_PLUGIN_EXPORT __attribute__((visibility("default")))

OCTVOL_PLUGIN_EXPORT H5PL_type_t H5PLget_plugin_type(void);
OCTVOL_PLUGIN_EXPORT const void* H5PLget_plugin_info(void);

H5PL_type_t H5PLget_plugin_type(void) { return H5PL_TYPE_FILTER; }

const void* H5PLget_plugin_info(void) { return &octvol_zstd_filter_class; }
