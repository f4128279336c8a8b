// TIFF stacks as volumes: one multi-page file, a numbered series, or a folder of
// slices (lib/image/tiff_stack.h says how each is named and what is checked). Slabs
// are read page by page into the caller's buffer, so memory follows the slab.
#include <filesystem>

#include "format/error.h"
#include "lib/image/tiff_stack.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

std::string floatText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// The volume's type for a TIFF sample type: a format type, or a wide one that
// openVolume() then stores losslessly or refuses.
void setType(TiffSample s, VolumeInfo& info) {
  switch (s) {
    case TiffSample::kUInt8:
      info.type = VoxelType::kUInt8;
      return;
    case TiffSample::kUInt16:
      info.type = VoxelType::kUInt16;
      return;
    case TiffSample::kInt16:
      info.type = VoxelType::kInt16;
      return;
    case TiffSample::kFloat32:
      info.type = VoxelType::kFloat32;
      return;
    case TiffSample::kUInt32:
      info.wide = WideType::kUInt32;
      return;
    case TiffSample::kInt32:
      info.wide = WideType::kInt32;
      return;
    case TiffSample::kFloat64:
      info.wide = WideType::kFloat64;
      return;
  }
}

SpaceUnit spaceUnitOf(TiffUnit u) {
  switch (u) {
    case TiffUnit::kMetre:
      return SpaceUnit::kMetre;
    case TiffUnit::kMillimetre:
      return SpaceUnit::kMillimetre;
    case TiffUnit::kMicrometre:
      return SpaceUnit::kMicrometre;
    case TiffUnit::kUnknown:
      break;
  }
  return SpaceUnit::kUnknown;
}

class TiffSource final : public VolumeSource {
 public:
  TiffSource(std::unique_ptr<TiffStack> stack, const VolumeInfo& info)
      : stack_(std::move(stack)), info_(info) {}

  const VolumeInfo& info() const override { return info_; }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= info_.dims.z);
    auto* out = static_cast<unsigned char*>(dst);
    for (uint32_t i = 0; i < nz; ++i) stack_->readSlice(z0 + i, out + i * info_.sliceBytes());
  }

 private:
  std::unique_ptr<TiffStack> stack_;
  VolumeInfo info_;
};

}  // namespace

std::unique_ptr<VolumeSource> openTiffVolume(const std::string& spec,
                                             const std::optional<glm::dvec3>& spacing) {
  std::unique_ptr<TiffStack> stack = TiffStack::open(spec);
  const TiffStackInfo& t = stack->info();
  VolumeInfo info;
  info.dims = glm::u32vec3(t.width, t.height, t.depth);
  setType(t.sample, info);
  // The checks validateDims() makes, on the type as delivered (wide ones included).
  validateDims(info.dims, info.wide != WideType::kNone ? VoxelType::kFloat32 : info.type, spec);
  if (info.voxelCount() > (~uint64_t(0)) / info.sampleBytes())
    throw InputError(spec + ": the stack is too large to address");
  info.spaceUnit = spaceUnitOf(t.unit);
  if (spacing) {
    info.spacing = *spacing;  // the user's, checked by openVolume
  } else {
    info.spacing = glm::dvec3(t.spacing[0], t.spacing[1], t.spacing[2]);
    if (const std::string why = spacingProblem(info.spacing, info.dims); !why.empty())
      throw InputError(spec + ": the spacing its metadata gives (" + floatText(info.spacing.x) +
                       ", " + floatText(info.spacing.y) + ", " + floatText(info.spacing.z) +
                       " from XResolution, YResolution and ImageJ's spacing=) cannot be used: " +
                       why + "; pass --spacing X,Y,Z with the real spacing");
  }
  info.format = t.series ? "TIFF series" : "TIFF";
  info.description = t.description;
  return std::make_unique<TiffSource>(std::move(stack), info);
}

}  // namespace octvol
