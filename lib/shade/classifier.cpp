#include "lib/shade/classifier.h"

#include <cmath>

namespace octvol {

Classifier::Classifier(const TransferFunction& tf, double step, int entries) {
  if (!(tf.supportLo() <= tf.supportHi()) || entries < 2) {
    last_ = -1;  // nothing is ever visible
    zeroBelow_ = std::numeric_limits<float>::infinity();
    zeroAbove_ = -std::numeric_limits<float>::infinity();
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
  findZeroEnds();
}

void Classifier::findZeroEnds() {
  const float inf = std::numeric_limits<float>::infinity();
  size_t first = 0, last = alpha_.size();
  while (first < alpha_.size() && !(alpha_[first] > 0.0f)) ++first;
  if (first == alpha_.size()) {  // no entry is visible: no value is
    zeroBelow_ = inf;
    zeroAbove_ = -inf;
    return;
  }
  while (!(alpha_[last - 1] > 0.0f)) --last;
  // A guess from the entry before the first visible one (after the last), then
  // float steps outwards until locate() and alpha() agree that it is 0 there; x in
  // locate() is monotonic in v, so every value further out is 0 too.
  auto walk = [&](float v, float towards) {
    for (int n = 0; n < 4096 && std::isfinite(v); ++n, v = std::nextafter(v, towards))
      if (zeroAt(v)) return v;
    return towards;
  };
  zeroBelow_ = walk(lo_ + float(first) / scale_ - 1.0f / scale_, -inf);
  zeroAbove_ = walk(lo_ + float(last) / scale_, inf);
}

}  // namespace octvol
