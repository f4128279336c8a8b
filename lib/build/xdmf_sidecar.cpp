#include "lib/build/xdmf_sidecar.h"

#include <cstdio>
#include <filesystem>

#include "lib/util/text_file.h"

namespace octvol {

namespace {

// XDMF's name and precision of a voxel type.
void numberType(format::VoxelType t, const char*& name, int& precision) {
  switch (t) {
    case format::VoxelType::kUInt8:
      name = "UChar", precision = 1;
      return;
    case format::VoxelType::kUInt16:
      name = "UInt", precision = 2;
      return;
    case format::VoxelType::kInt16:
      name = "Int", precision = 2;
      return;
    case format::VoxelType::kFloat32:
      name = "Float", precision = 4;
      return;
  }
  name = "UChar", precision = 1;
}

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

// &, <, > and quotes, for a file name inside an XML text node.
std::string xmlEscaped(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

std::string xdmfSidecarText(const format::OctvFile& file, const std::string& octvName) {
  const glm::u32vec3 d = file.dims();
  const format::World world = file.world();
  const glm::dmat4& a = world.affine;
  bool axisAligned = true;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      if ((r == c) ? !(a[c][r] > 0) : a[c][r] != 0) axisAligned = false;
  const glm::dvec3 spacing = axisAligned
                                 ? glm::dvec3(a[0][0], a[1][1], a[2][2])
                                 : glm::dvec3(file.header().spacing[0], file.header().spacing[1],
                                              file.header().spacing[2]);
  const glm::dvec3 origin = axisAligned ? glm::dvec3(a[3]) : glm::dvec3(0.0);
  const char* type = nullptr;
  int precision = 0;
  numberType(file.voxelType(), type, precision);
  // XDMF lists dimensions, origin and spacing slowest axis first: z, y, x.
  const std::string dims =
      std::to_string(d.z) + " " + std::to_string(d.y) + " " + std::to_string(d.x);
  std::string x;
  x += "<?xml version=\"1.0\" ?>\n";
  x += "<!-- Written by octbuild: the level-0 voxels of " + xmlEscaped(octvName) +
       ", (z, y, x), x fastest.\n";
  x += "     Reading them needs HDF5's zstd filter (id 32015): octvol installs its plugin\n";
  x += "     where HDF5 looks by default, or set HDF5_PLUGIN_PATH. -->\n";
  if (!axisAligned)
    x += "<!-- The file's world affine is rotated or flipped, which XDMF's ORIGIN_DXDYDZ\n"
         "     geometry cannot say: this grid is in index space, scaled by the spacing.\n"
         "     octvol info prints the affine. -->\n";
  x += "<Xdmf Version=\"2.0\">\n";
  x += "  <Domain>\n";
  x += "    <Grid Name=\"voxels\" GridType=\"Uniform\">\n";
  x += "      <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" + dims + "\"/>\n";
  x += "      <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n";
  x += "        <DataItem Name=\"Origin\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
       "Format=\"XML\">" +
       number(origin.z) + " " + number(origin.y) + " " + number(origin.x) + "</DataItem>\n";
  x += "        <DataItem Name=\"Spacing\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
       "Format=\"XML\">" +
       number(spacing.z) + " " + number(spacing.y) + " " + number(spacing.x) + "</DataItem>\n";
  x += "      </Geometry>\n";
  x += "      <Attribute Name=\"voxels\" AttributeType=\"Scalar\" Center=\"Node\">\n";
  x += "        <DataItem Dimensions=\"" + dims + "\" NumberType=\"" + type + "\" Precision=\"" +
       std::to_string(precision) + "\" Format=\"HDF\">" + xmlEscaped(octvName) +
       ":/voxels</DataItem>\n";
  x += "      </Attribute>\n";
  x += "    </Grid>\n";
  x += "  </Domain>\n";
  x += "</Xdmf>\n";
  return x;
}

std::string xdmfSidecarPath(const std::string& octvPath) { return octvPath + ".xdmf"; }

void writeXdmfSidecar(const std::string& octvPath, bool overwrite) {
  const auto file = format::OctvFile::open(octvPath);
  const std::string name = std::filesystem::path(octvPath).filename().string();
  writeTextAtomically(xdmfSidecarPath(octvPath), xdmfSidecarText(*file, name), overwrite);
}

}  // namespace octvol
