// MATLAB reference mode: see matlab_reference.hpp and docs/algorithm.md.
#include "metric/matlab_reference.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "metric/noise_estimator.hpp"
#include "metric/quality_metric.hpp"

namespace nae {
namespace matlab_reference {
namespace {

// Pixel at (x, y) with the frame extended by replicating its edge.
inline int replicated(const ImageView& v, int x, int y) {
  x = std::clamp(x, 0, v.width - 1);
  y = std::clamp(y, 0, v.height - 1);
  return v.at(x, y);
}

// Immerkaer's kernel [1 -2 1; -2 4 -2; 1 -2 1] at (x, y), zeros outside the frame.
inline int laplacian_zero_padded(const ImageView& v, int x, int y) {
  static constexpr int k[3][3] = {{1, -2, 1}, {-2, 4, -2}, {1, -2, 1}};
  int sum = 0;
  for (int dy = -1; dy <= 1; ++dy) {
    const int yy = y + dy;
    if (yy < 0 || yy >= v.height) continue;
    for (int dx = -1; dx <= 1; ++dx) {
      const int xx = x + dx;
      if (xx < 0 || xx >= v.width) continue;
      sum += k[dy + 1][dx + 1] * v.at(xx, yy);
    }
  }
  return sum;
}

// Cell boundaries of MATLAB's 1+h*(i-1) : h*(i-1)+h with h = extent/cells (0-based, half-open).
std::vector<int> cell_bounds(int extent, int cells) {
  std::vector<int> b(static_cast<std::size_t>(cells) + 1);
  const double h = static_cast<double>(extent) / cells;
  for (int i = 0; i <= cells; ++i) b[static_cast<std::size_t>(i)] = static_cast<int>(std::ceil(h * i));
  b.back() = extent;
  return b;
}

}  // namespace

void sobel_m2(const ImageView& v, std::vector<std::int32_t>& m2) {
  m2.resize(v.pixel_count());
  std::size_t i = 0;
  for (int y = 0; y < v.height; ++y) {
    for (int x = 0; x < v.width; ++x, ++i) {
      auto p = [&](int dx, int dy) { return replicated(v, x + dx, y + dy); };
      const int gx = (p(1, -1) + 2 * p(1, 0) + p(1, 1)) - (p(-1, -1) + 2 * p(-1, 0) + p(-1, 1));
      const int gy = (p(-1, 1) + 2 * p(0, 1) + p(1, 1)) - (p(-1, -1) + 2 * p(0, -1) + p(1, -1));
      m2[i] = gx * gx + gy * gy;
    }
  }
}

std::size_t percentile_index(std::size_t n, double p) {
  const long long k = std::llround(static_cast<double>(n) * p);  // half away from zero
  return static_cast<std::size_t>(std::clamp<long long>(k, 1, static_cast<long long>(n)));
}

NoiseTerm noise(const ImageView& plane, const MetricParams& params) {
  if (!plane.valid() || plane.width < 3 || plane.height < 3) return {};
  std::vector<std::int32_t> m2;
  sobel_m2(plane, m2);
  return noise(plane, m2, params);
}

NoiseTerm noise(const ImageView& plane, const std::vector<std::int32_t>& m2,
                const MetricParams& params) {
  NoiseTerm out;
  if (!plane.valid() || plane.width < 3 || plane.height < 3 || m2.size() != plane.pixel_count())
    return out;
  std::vector<std::int32_t> sorted = m2;
  const std::size_t k = percentile_index(sorted.size(), params.percentile) - 1;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
  const std::int32_t threshold = sorted[k];

  double masked_sum = 0.0, all_sum = 0.0;
  std::uint64_t ns = 0;
  std::size_t i = 0;
  for (int y = 0; y < plane.height; ++y) {
    for (int x = 0; x < plane.width; ++x, ++i) {
      const double l = std::abs(laplacian_zero_padded(plane, x, y));
      all_sum += l;
      const int v = plane.at(x, y);
      if (m2[i] <= threshold && v >= params.tau_low && v <= params.tau_high) {
        masked_sum += l;
        ++ns;
      }
    }
  }
  const double n = static_cast<double>(plane.pixel_count());
  out.samples = ns;
  if (static_cast<double>(ns) < n * params.min_noise_fraction) {
    out.fallback = true;
    const double interior = static_cast<double>(plane.width - 2) * (plane.height - 2);
    out.sigma = kImmerkaerScale * all_sum / interior;
  } else {
    out.sigma = kImmerkaerScale * masked_sum / static_cast<double>(ns);
  }
  return out;
}

GradientTerm gradient(const ImageView& gray, const MetricParams& params,
                      std::vector<double>& cell_means) {
  cell_means.clear();
  if (!gray.valid()) return {};
  std::vector<std::int32_t> m2;
  sobel_m2(gray, m2);
  return gradient(gray, m2, params, cell_means);
}

GradientTerm gradient(const ImageView& gray, const std::vector<std::int32_t>& m2,
                      const MetricParams& params, std::vector<double>& cell_means) {
  GradientTerm out;
  cell_means.clear();
  if (!gray.valid() || m2.size() != gray.pixel_count()) return out;
  const int rows = std::min(params.grid_rows, gray.height);
  const int cols = std::min(params.grid_cols, gray.width);
  const std::vector<int> rb = cell_bounds(gray.height, rows), cb = cell_bounds(gray.width, cols);
  cell_means.assign(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols), 0.0);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      double sum = 0.0;
      for (int y = rb[static_cast<std::size_t>(i)]; y < rb[static_cast<std::size_t>(i) + 1]; ++y) {
        for (int x = cb[static_cast<std::size_t>(j)]; x < cb[static_cast<std::size_t>(j) + 1]; ++x) {
          const double g = std::sqrt(static_cast<double>(
                               m2[static_cast<std::size_t>(y) * static_cast<std::size_t>(gray.width) +
                                  static_cast<std::size_t>(x)])) /
                           kMaxSobelMagnitude;
          sum += map_gradient_exact(g, params.gamma, params.lambda);
        }
      }
      const double count = static_cast<double>(rb[static_cast<std::size_t>(i) + 1] - rb[static_cast<std::size_t>(i)]) *
                           (cb[static_cast<std::size_t>(j) + 1] - cb[static_cast<std::size_t>(j)]);
      cell_means[static_cast<std::size_t>(i) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(j)] =
          sum / count;
    }
  }
  const double cells = static_cast<double>(cell_means.size());
  double mean = 0.0;
  for (double c : cell_means) mean += c;
  mean /= cells;
  out.informative = mean > 0.0;
  if (!out.informative || cell_means.size() < 2) {
    out.uniform = out.informative;
    return out;
  }
  double var = 0.0;
  for (double c : cell_means) var += (c - mean) * (c - mean);
  const double sd = std::sqrt(var / (cells - 1.0));  // MATLAB std(): N-1
  if (sd <= mean * 1e-12) {
    out.uniform = true;
    return out;
  }
  out.ratio = mean / sd;
  return out;
}

ImageView rgb2gray(const ImageView& r, const ImageView& g, const ImageView& b,
                   std::vector<std::uint8_t>& out) {
  if (!r.valid() || !g.valid() || !b.valid() || r.width != g.width || r.width != b.width ||
      r.height != g.height || r.height != b.height)
    return {};
  out.resize(r.pixel_count());
  std::size_t i = 0;
  for (int y = 0; y < r.height; ++y) {
    for (int x = 0; x < r.width; ++x, ++i) {
      const double v = 0.298936021293775 * r.at(x, y) + 0.587043074451121 * g.at(x, y) +
                       0.114020904255103 * b.at(x, y);
      out[i] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
  return ImageView(out.data(), r.width, r.height, r.width);
}

}  // namespace matlab_reference
}  // namespace nae
