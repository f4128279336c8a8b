#include "lib/build/pyramid.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "format/error.h"

namespace octvol {

namespace {

glm::u32vec3 halved(const glm::u32vec3& d) { return (d + glm::u32vec3(1)) / 2u; }

// NaN and +-Inf (--nan): left out of every group, like NaN alone used to be.
bool isNonFinite(float v) { return !std::isfinite(v); }
template <class T>
bool isNonFinite(T) {
  return false;
}

// One voxel of the coarser level from the n voxels of its group.
template <class T>
T reduceGroup(T* v, int n, format::Reduction reduction) {
  // NaN and +-Inf drop out; a group of only those stays one of them (its first).
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (!isNonFinite(v[i])) v[m++] = v[i];
  if (m == 0) return v[0];
  switch (reduction) {
    case format::Reduction::kMean: {
      double sum = 0;
      for (int i = 0; i < m; ++i) sum += double(v[i]);
      if constexpr (std::is_floating_point_v<T>)
        return T(sum / m);
      else
        return T(std::floor(sum / m + 0.5));  // to nearest, halves up: stays in T's range
    }
    case format::Reduction::kMax:
      return *std::max_element(v, v + m);
    case format::Reduction::kMode: {
      std::sort(v, v + m);
      T best = v[0];
      int bestRun = 0;
      for (int i = 0; i < m;) {
        int j = i;
        while (j < m && v[j] == v[i]) ++j;
        if (j - i > bestRun) best = v[i], bestRun = j - i;  // the first of equals: smallest
        i = j;
      }
      return best;
    }
  }
  return v[0];
}

}  // namespace

int maxLevelCount(const glm::u32vec3& dims) {
  int count = 1;
  for (glm::u32vec3 d = dims; d != glm::u32vec3(1); d = halved(d)) ++count;
  return count;
}

int autoLevelCount(const glm::u32vec3& dims, int brickLog2) {
  const uint32_t brick = 1u << brickLog2;
  int count = 1;
  for (glm::u32vec3 d = dims; d.x > brick || d.y > brick || d.z > brick; d = halved(d)) ++count;
  return std::min(count, format::kMaxLevels);
}

std::vector<glm::u32vec3> pyramidDims(const glm::u32vec3& dims, int count) {
  std::vector<glm::u32vec3> out{dims};
  for (int k = 1; k < count; ++k) out.push_back(halved(out.back()));
  return out;
}

const char* reductionName(format::Reduction r) {
  switch (r) {
    case format::Reduction::kMean:
      return "mean";
    case format::Reduction::kMax:
      return "max";
    case format::Reduction::kMode:
      return "mode";
  }
  return "?";
}

format::Reduction parseReduction(const std::string& name) {
  if (name == "mean") return format::Reduction::kMean;
  if (name == "max") return format::Reduction::kMax;
  if (name == "mode") return format::Reduction::kMode;
  throw UsageError("--reduce " + name +
                   ": give mean (intensities), max or mode (labels: never a mean)");
}

template <class T>
void reduceSlices(const T* lower, const T* upper, const glm::u32vec3& finerDims,
                  format::Reduction reduction, T* out) {
  const uint32_t fx = finerDims.x, fy = finerDims.y;
  const uint32_t cx = (fx + 1) / 2, cy = (fy + 1) / 2;
  tbb::parallel_for(
      tbb::blocked_range<uint32_t>(0, cy), [&](const tbb::blocked_range<uint32_t>& r) {
        T group[8];
        for (uint32_t y = r.begin(); y != r.end(); ++y) {
          const uint32_t y0 = 2 * y, y1 = std::min(2 * y + 1, fy - 1);
          uint32_t x = 0;
          // Whole groups of an integer mean or max: reduceGroup()'s value, one pass.
          if constexpr (std::is_integral_v<T>)
            if (upper && y1 == y0 + 1) {
              const T *a = lower + size_t(y0) * fx, *b = lower + size_t(y1) * fx;
              const T *c = upper + size_t(y0) * fx, *d = upper + size_t(y1) * fx;
              T* o = out + size_t(y) * cx;
              if (reduction == format::Reduction::kMean)
                for (; x < fx / 2; ++x) {
                  const int32_t sum = int32_t(a[2 * x]) + a[2 * x + 1] + b[2 * x] + b[2 * x + 1] +
                                      c[2 * x] + c[2 * x + 1] + d[2 * x] + d[2 * x + 1];
                  o[x] = T((sum + 4) >> 3);  // floor(sum / 8 + 1/2)
                }
              else if (reduction == format::Reduction::kMax)
                for (; x < fx / 2; ++x)
                  o[x] = std::max({a[2 * x], a[2 * x + 1], b[2 * x], b[2 * x + 1], c[2 * x],
                                   c[2 * x + 1], d[2 * x], d[2 * x + 1]});
            }
          for (; x < cx; ++x) {
            const uint32_t x0 = 2 * x, x1 = std::min(2 * x + 1, fx - 1);
            int n = 0;
            for (const T* s : {lower, upper}) {
              if (!s) continue;
              for (uint32_t yy = y0; yy <= y1; ++yy)
                for (uint32_t xx = x0; xx <= x1; ++xx) group[n++] = s[size_t(yy) * fx + xx];
            }
            out[size_t(y) * cx + x] = reduceGroup(group, n, reduction);
          }
        }
      });
}

template void reduceSlices<uint8_t>(const uint8_t*, const uint8_t*, const glm::u32vec3&,
                                    format::Reduction, uint8_t*);
template void reduceSlices<uint16_t>(const uint16_t*, const uint16_t*, const glm::u32vec3&,
                                     format::Reduction, uint16_t*);
template void reduceSlices<int16_t>(const int16_t*, const int16_t*, const glm::u32vec3&,
                                    format::Reduction, int16_t*);
template void reduceSlices<float>(const float*, const float*, const glm::u32vec3&,
                                  format::Reduction, float*);

}  // namespace octvol
