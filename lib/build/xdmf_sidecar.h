// The XDMF sidecar (FILE.octv.xdmf): a small XML file that lets ParaView, VisIt and
// VTK's XDMF readers open an .octv's level-0 voxels as a 3-D image, with spacing and
// origin, straight from /voxels (they need the zstd plugin where HDF5 looks for it).
#pragma once

#include <string>

#include "format/reader.h"

namespace octvol {

// The XDMF 2 text for `file`, whose voxels the XML names as `octvName:/voxels`
// (relative to the sidecar's folder). An axis-aligned world affine with positive
// diagonal gives the origin and spacing; any other (rotated, flipped) cannot be said
// by XDMF's ORIGIN_DXDYDZ geometry, so the index-space grid with the spacing is
// written and a comment says so.
std::string xdmfSidecarText(const format::OctvFile& file, const std::string& octvName);

// The sidecar's path for an .octv path: PATH + ".xdmf".
std::string xdmfSidecarPath(const std::string& octvPath);

// Writes xdmfSidecarPath(octvPath) for the file at octvPath, atomically; an existing
// sidecar is replaced only with `overwrite`. Throws IoError or FormatError.
void writeXdmfSidecar(const std::string& octvPath, bool overwrite);

}  // namespace octvol
