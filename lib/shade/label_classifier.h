// Classification of label maps (atlases, segmentations): a sample takes the label of
// its nearest voxel and that label's colour from a colour table (color_table.h), so
// no colour appears between two regions that neither has, as trilinear ids would
// give (ids 1 and 3 blend to 2 along their border). Opacity is the table's alpha per
// unit length, corrected for the step as Classifier does; label 0 and labels the
// table lacks are transparent. Shading reads the gradient of the stored ids, which at
// a border between two regions (or a region and the background) is normal to it:
// lighting is two-sided, so its sign does not matter.
#pragma once

#include <cstdint>
#include <glm/vec4.hpp>
#include <vector>

#include "lib/shade/color_table.h"
#include "lib/shade/transfer_function.h"

namespace octvol {

class LabelClassifier {
 public:
  // Throws UsageError for a table whose ids exceed kMaxLabel.
  LabelClassifier(const ColorTable& table, double step);

  static constexpr int64_t kMaxLabel = 65535;  // the ids int16 and uint16 hold

  // The colour (not premultiplied) and the step's alpha of label `id` (a stored
  // value); alpha 0 for ids the table lacks, label 0, and values that are no ids.
  [[gnu::always_inline]] const glm::vec4& at(float id) const {
    const int64_t i = int64_t(id);
    if (!(id >= 0.0f) || i >= int64_t(rgba_.size()) || float(i) != id) return rgba_[0];
    return rgba_[size_t(i)];
  }

  // A transfer function whose support covers every label the table shows (ids >= 1
  // with a > 0, lowest to highest, as [lowest - 0.5, highest + 0.5]; every id from 1
  // when it shows none): what picks the block selection (so a table showing labels
  // 37 and 38 draws from a selection octbuild stored for 37:38) and marks cells
  // transparent, so that cells of hidden labels and background alone are skipped.
  // Its colours are never drawn.
  static TransferFunction support(const ColorTable& table);

 private:
  std::vector<glm::vec4> rgba_;  // by id; entry 0 stays transparent
};

}  // namespace octvol
