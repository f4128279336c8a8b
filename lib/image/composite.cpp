#include "lib/image/composite.h"

namespace octvol {

void compositeUnder(float* front, const float* behind, size_t pixels) {
  for (size_t i = 0; i < pixels; ++i, front += 4, behind += 4) {
    const float t = 1.0f - front[3];
    front[0] += t * behind[0];
    front[1] += t * behind[1];
    front[2] += t * behind[2];
    front[3] += t * behind[3];
  }
}

void combineMaximum(float* into, const float* other, size_t pixels) {
  for (size_t i = 0; i < pixels; ++i, into += 4, other += 4) {
    if (other[0] <= 0) continue;
    if (into[0] <= 0 || other[3] > into[3]) into[3] = other[3];
    into[0] = 1;
  }
}

}  // namespace octvol
