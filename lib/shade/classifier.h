// Classification for one view: the transfer function as a lookup table over its
// support, with alpha corrected for the sample spacing. Every renderer classifies
// through this one table (the raycaster per sample, TM's shader from the same
// entries), so their colours agree bit for bit where they sample the same value.
#pragma once

#include <algorithm>
#include <glm/vec3.hpp>
#include <limits>
#include <vector>

#include "lib/shade/transfer_function.h"

namespace octvol {

// Classification for one view: a lookup table over the transfer function's
// support, alpha corrected for the step (1 - (1 - a)^step).
class Classifier {
 public:
  Classifier(const TransferFunction& tf, double step, int entries = 1024);

  // Where v falls in the table; false outside the support (alpha 0 there).
  struct Lookup {
    int i;
    float t;
  };
  [[gnu::always_inline]] bool locate(float v, Lookup& at) const {
    const float x = (v - lo_) * scale_;
    if (!(x >= 0.0f) || x > last_) return false;
    at.i = std::min(int(x), int(last_) - 1);
    at.t = x - float(at.i);
    return true;
  }
  // Alpha for one step, from a table of its own (4 bytes an entry), so that
  // transparent samples never touch the colours.
  [[gnu::always_inline]] float alpha(const Lookup& at) const {
    const float a = alpha_[size_t(at.i)], b = alpha_[size_t(at.i) + 1];
    return a + at.t * (b - a);
  }
  [[gnu::always_inline]] glm::vec3 colour(const Lookup& at) const {
    const glm::vec3& a = rgb_[size_t(at.i)];
    const glm::vec3& b = rgb_[size_t(at.i) + 1];
    return a + at.t * (b - a);
  }

  // Values v <= zeroBelow() and v >= zeroAbove() classify to alpha 0 exactly (locate()
  // fails, or blends two entries of alpha 0), in this table's float arithmetic and
  // whatever the step (a corrected 0 is 0). -inf / +inf where no value below / above
  // the support is known to be transparent in that way.
  float zeroBelow() const { return zeroBelow_; }
  float zeroAbove() const { return zeroAbove_; }

  // The table itself, for a renderer that classifies elsewhere (TM's shader): entry
  // x = (v - lo()) * scale() is visible for 0 <= x <= last(); last() < 0 means nothing is.
  float lo() const { return lo_; }
  float scale() const { return scale_; }
  float last() const { return last_; }
  const std::vector<float>& alphaTable() const { return alpha_; }
  const std::vector<glm::vec3>& colourTable() const { return rgb_; }

 private:
  bool zeroAt(float v) const {
    Lookup at;
    return !locate(v, at) || alpha(at) == 0.0f;
  }
  void findZeroEnds();
  float lo_ = 0, scale_ = 0, last_ = 0;
  float zeroBelow_ = -std::numeric_limits<float>::infinity();
  float zeroAbove_ = std::numeric_limits<float>::infinity();
  std::vector<float> alpha_;
  std::vector<glm::vec3> rgb_;
};

}  // namespace octvol
