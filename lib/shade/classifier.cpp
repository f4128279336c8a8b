#include "lib/shade/classifier.h"

#include <cmath>

namespace octvol {

Classifier::Classifier(const TransferFunction& tf, double step, int entries) {
  if (!(tf.supportLo() <= tf.supportHi()) || entries < 2) {
    last_ = -1;  // nothing is ever visible
    return;
  }
  const double lo = tf.supportLo(), hi = tf.supportHi();
  const double span = hi > lo ? hi - lo : 1.0;
  const auto table = tf.table(lo, lo + span, entries);
  alpha_.resize(table.size());
  rgb_.resize(table.size());
  for (size_t i = 0; i < table.size(); ++i) {
    alpha_[i] = float(1.0 - std::pow(1.0 - double(std::clamp(table[i][3], 0.0f, 1.0f)), step));
    rgb_[i] = glm::vec3(table[i][0], table[i][1], table[i][2]);
  }
  lo_ = float(lo);
  scale_ = float(double(entries - 1) / span);
  last_ = float(entries - 1);
}

}  // namespace octvol
