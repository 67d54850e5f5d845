// The metric exactly as the authors' MATLAB computes it (Metric_Our.m of
// Shin et al., IROS 2019), for reproducing the paper's numbers
// (MetricParams::reference = MetricReference::Matlab).  Scalar and
// double-precision: several times slower than the default path, and not meant
// for live frames.  What differs from the default path, and why the default
// keeps its own rules, is in docs/algorithm.md ("MATLAB reference mode").
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "image/image_view.hpp"

namespace nae {

struct MetricParams;

namespace matlab_reference {

// sigma_noise of one 8-bit plane (Metric_Our.m, steps 1-4):
// - squared Sobel magnitude at every pixel, borders included, the image extended
//   by replicating its edge (imgradient -> imfilter 'replicate');
// - threshold = the int32(H*W*p)-th smallest of those values (1-based, rounded
//   half away from zero as MATLAB's int32() does, at least the 1st); homogeneous
//   = at or below it, ties included;
// - unsaturated = tau_low <= I <= tau_high;
// - Immerkaer's Laplacian-like kernel by conv2 with zero padding, so border
//   pixels see zeros outside the frame;
// - sigma = sqrt(pi/2) / (6 N_S) * sum |L| over the mask; when N_S < H*W*
//   min_noise_fraction, sqrt(pi/2) / (6 (W-2)(H-2)) * sum |L| over every pixel.
// min_noise_samples is not used (MATLAB has no such rule).  Frames smaller than
// 3x3 give sigma 0, samples 0 (MATLAB divides by zero there).
struct NoiseTerm {
  double sigma = 0.0;
  std::uint64_t samples = 0;  // N_S
  bool fallback = false;
};
NoiseTerm noise(const ImageView& plane, const MetricParams& params);
// The same with the plane's sobel_m2() already computed (gray frames share it
// with gradient()).
NoiseTerm noise(const ImageView& plane, const std::vector<std::int32_t>& m2,
                const MetricParams& params);

// gx^2 + gy^2 of the 3x3 Sobel pair at every pixel, row-major, with the frame
// extended by replicating its edge (MATLAB's imfilter 'replicate').
void sobel_m2(const ImageView& plane, std::vector<std::int32_t>& m2);

// MATLAB's 1-based index int32(n * p) into the sorted values (rounded half away
// from zero), kept inside 1..n.
std::size_t percentile_index(std::size_t n, double p);

// E(G)/s(G) of eq. 1-3 as Metric_Our.m computes it (without K_g): Sobel
// magnitude with replicate padding at every pixel, divided by 4*255*sqrt(2),
// mapped by eq. 1, averaged per grid cell and scored as mean / std of the cell
// means with MATLAB's default std (N-1).  Cell (i, j) holds the rows
// ceil(i*H/R) .. ceil((i+1)*H/R)-1 (0-based) and the same for columns: MATLAB's
// 1+h*(i-1) : h*i when R divides H; otherwise MATLAB cannot index (non-integer
// subscripts) and this partition, which uses every row once, stands in.  Fills
// cell_means (row-major, R x C).  `informative` is false when no pixel reaches
// gamma; `uniform` when the std is 0 (ratio undefined, returned as 0).
struct GradientTerm {
  double ratio = 0.0;
  bool informative = false;
  bool uniform = false;
};
GradientTerm gradient(const ImageView& gray, const MetricParams& params,
                      std::vector<double>& cell_means);
GradientTerm gradient(const ImageView& gray, const std::vector<std::int32_t>& m2,
                      const MetricParams& params, std::vector<double>& cell_means);

// MATLAB's rgb2gray of three 8-bit planes: 0.298936021293775 R +
// 0.587043074451121 G + 0.114020904255103 B rounded to the nearest code (the
// first row of the inverse NTSC YIQ matrix, as rgb2gray documents).  Writes a
// packed plane into `out` and returns its view.
ImageView rgb2gray(const ImageView& r, const ImageView& g, const ImageView& b,
                   std::vector<std::uint8_t>& out);

}  // namespace matlab_reference
}  // namespace nae
