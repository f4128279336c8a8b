#include "lib/shade/label_classifier.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "format/error.h"

namespace octvol {

LabelClassifier::LabelClassifier(const ColorTable& table, double step) {
  if (table.maxId() > kMaxLabel)
    throw UsageError("the colour table has label " + std::to_string(table.maxId()) +
                     "; label maps hold ids up to " + std::to_string(kMaxLabel));
  rgba_.assign(size_t(std::max<int64_t>(table.maxId(), 0)) + 1, glm::vec4(0.0f));
  for (const LabelColor& c : table) {
    if (c.id <= 0) continue;
    const double a = double(c.a) / 255.0;
    // 1 - (1 - a)^step, as Classifier corrects a transfer function's alpha.
    const double corrected = a >= 1.0 ? 1.0 : 1.0 - std::pow(1.0 - a, step);
    rgba_[size_t(c.id)] =
        glm::vec4(float(c.r) / 255.0f, float(c.g) / 255.0f, float(c.b) / 255.0f, float(corrected));
  }
}

TransferFunction LabelClassifier::support(const ColorTable& table) {
  int64_t lowest = -1, highest = -1;
  for (const LabelColor& c : table) {
    if (c.id < 1 || c.a == 0) continue;
    if (lowest < 0) lowest = c.id;  // entries are sorted by id
    highest = c.id;
  }
  if (lowest < 0) lowest = 1, highest = std::max<int64_t>(table.maxId(), 1);
  return TransferFunction({{double(lowest) - 0.5, 1, 1, 1, 1}, {double(highest) + 0.5, 1, 1, 1, 1}},
                          TfInterpolation::kLinear);
}

}  // namespace octvol
