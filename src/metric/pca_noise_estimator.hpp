// Patch-PCA noise level estimator (issue 3 stretch goal), an alternative to
// the paper's masked Immerkaer estimator (Shin et al. 2019, eq. 6-8).
//
// After Chen, Zhu & Heng, "An Efficient Statistical Method for Image Noise
// Level Estimation", ICCV 2015: the covariance of k x k patches of an image
// with i.i.d. noise of variance sigma^2 is C_image + sigma^2 I.  Image
// structure is spatially correlated, so it concentrates in a few large
// eigenvalues, while the noise lifts every eigenvalue by sigma^2.  Chen et al.
// take sigma^2 as the mean of the smallest eigenvalues, for the largest set
// whose mean equals its median (their Sec. 3, Algorithm 1).
//
// Fine texture still leaks into the smallest eigenvalues (on the photos in
// tests/data Chen's estimate alone is worse than whole-image Immerkaer), so
// the estimate is refined after the weak-texture selection of Liu, Tanaka &
// Okutomi ("Single-Image Noise Level Estimation for Blind Denoising", IEEE TIP
// 2013): keep the patches whose energy y^T L y (L the patch grid's Laplacian,
// i.e. squared neighbour differences) is below the keep_quantile of what pure
// noise of the current sigma gives (Gamma law matched to its mean and variance,
// as Liu et al.), redo the PCA on them, repeat until the set stops changing.
// Our deviations: Chen's mean/median test instead of Liu's minimum eigenvalue,
// the Laplacian energy instead of Liu's gradient covariance, and no pass that
// would keep fewer than min_patches patches.  See docs/algorithm.md,
// "Alternative noise estimator (stretch goal)".
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "image/image_view.hpp"

namespace nae {

struct PcaNoiseParams {
  int patch_size = 7;        // k: patches are k x k, 2..12
  int stride = 3;            // patch grid step in pixels (Chen et al. use 3), 1..64
  // The grid step grows beyond `stride` until at most this many patch
  // positions remain (speed; 1..4,000,000).
  std::uint32_t max_patches = 20000;
  // Patches with any pixel outside [tau_low, tau_high] are skipped so that
  // clipping does not shrink the noise (the paper's unsaturated band, eq. 7,
  // tau_l = 15, tau_h = 235 in Sec. IV).
  int tau_low = 15;
  int tau_high = 235;
  // At most this many weak-texture refinement passes after the plain Chen
  // estimate (0 = Chen et al. as published); they stop early once the
  // selection no longer changes.  0..10.
  int refine_iterations = 10;
  // A patch is kept in a refinement pass when its high-pass energy is below
  // this quantile of the energy pure noise of the current sigma would give, in (0, 1).
  double keep_quantile = 0.99;
  // Divide Chen's eigenvalue mean by its expected shrinkage for pure noise
  // (Marchenko-Pastur law, ratio k^2/patches): makes flat noise with few
  // patches unbiased (~200 disjoint patches read 16-19 % low without it), but
  // on the texture swatches that shrinkage offsets leaked texture, and turning
  // it on raises the tests/data MSE 1.7-6x (docs/benchmarks.md); off by default.
  bool mp_correction = false;
  // Result is valid only when at least this many patches were used (>= 1;
  // at least 2 k^2 in any case); no refinement pass keeps fewer.
  std::uint32_t min_patches = 200;

  // Empty string when valid, else what is wrong.
  std::string validate() const;
};

struct PcaNoiseResult {
  double sigma = 0.0;           // 8-bit code values; finite, >= 0; when not valid a best effort (or 0)
  std::uint64_t patches = 0;    // patches in the final covariance (unclipped ones when too few)
  bool valid = false;           // false: bad params or view, or too few usable patches
  int iterations = 0;           // refinement passes actually run
  double chen_sigma = 0.0;      // the unrefined Chen et al. estimate
};

// Reusable buffers so repeated calls do not allocate.
struct PcaNoiseScratch {
  std::vector<std::int16_t> block;      // patches of one batch, transposed (pixel-major)
  std::vector<std::int64_t> sums;       // per patch pixel
  std::vector<std::int64_t> products;   // upper triangle of the sums of products
  std::vector<double> cov;              // k^2 x k^2 covariance (overwritten by the solver)
  std::vector<double> eigen;            // eigenvalues, ascending
  std::vector<double> tridiag;          // eigen solver workspace
  std::vector<std::uint64_t> keys;      // energy << 32 | grid index of unclipped patches, sorted
};

PcaNoiseResult estimate_noise_pca(const ImageView& plane, const PcaNoiseParams& params,
                                  PcaNoiseScratch& scratch);

inline PcaNoiseResult estimate_noise_pca(const ImageView& plane, const PcaNoiseParams& params = {}) {
  PcaNoiseScratch scratch;
  return estimate_noise_pca(plane, params, scratch);
}

namespace detail {
// Eigenvalues of the symmetric n x n matrix `a` (row-major, overwritten),
// ascending into `out`: Householder tridiagonalisation then implicit QL,
// O(n^3) with a small constant (used by the estimator).
void symmetric_eigenvalues(double* a, int n, std::vector<double>& out, std::vector<double>& work);
// The same by cyclic Jacobi rotations: simpler and independent, about 10x
// slower at n = 49; kept as the cross-check of the fast solver in the tests.
void jacobi_eigenvalues(double* a, int n, std::vector<double>& out);
// Chen et al. (2015) Algorithm 1 on ascending eigenvalues: the mean of the
// largest prefix whose mean has as many values above as below it.
// `kept` (optional) receives the size of that prefix.
double chen_noise_variance(const std::vector<double>& ascending, std::size_t* kept = nullptr);
// Expected mean of the lowest c of the d eigenvalues of the sample covariance
// of n unit-variance white-noise vectors, from the Marchenko-Pastur law with
// ratio d/n (its quantiles at (i - 1/2)/d, i = 1..c); 1 as n -> infinity.
double marchenko_pastur_lower_mean(int d, double n, std::size_t c);
}  // namespace detail

}  // namespace nae
