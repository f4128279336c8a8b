#include "lib/rc/sample_grid.h"

#include <algorithm>

namespace octvol {

Classifier::Classifier(const TransferFunction& tf, double step, int entries) {
  if (!(tf.supportLo() <= tf.supportHi()) || entries < 2) {
    last_ = -1;  // nothing is ever visible
    return;
  }
  const double lo = tf.supportLo(), hi = tf.supportHi();
  const double span = hi > lo ? hi - lo : 1.0;
  table_ = tf.table(lo, lo + span, entries);
  for (auto& e : table_) e[3] = float(1.0 - std::pow(1.0 - double(std::clamp(e[3], 0.0f, 1.0f)), step));
  lo_ = float(lo);
  scale_ = float(double(entries - 1) / span);
  last_ = float(entries - 1);
}

}  // namespace octvol
