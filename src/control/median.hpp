// The median of a small set of doubles, for the controllers' robust statistics.
#pragma once

#include <algorithm>
#include <cstddef>

namespace nae {

// Median of v[0, n) (the mean of the two middle values when n is even); reorders v.
// 0 for n == 0.
inline double median_in_place(double* v, std::size_t n) {
  if (n == 0) return 0.0;
  std::sort(v, v + n);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace nae
