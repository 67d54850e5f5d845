// Patch-PCA noise estimator (src/metric/pca_noise_estimator.hpp): accuracy on
// flat and strongly textured planes, strided views, degenerate inputs,
// parameters, and the two eigenvalue solvers it relies on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "metric/pca_noise_estimator.hpp"

namespace {

using nae::ImageView;
using nae::PcaNoiseParams;
using nae::PcaNoiseResult;

constexpr double kPi = 3.14159265358979323846;

struct Img {
  int w = 0, h = 0;
  std::vector<std::uint8_t> px;
  Img(int w_, int h_) : w(w_), h(h_), px(static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_)) {}
  ImageView view() const { return ImageView(px.data(), w, h, w, 1); }
};

std::uint8_t clip8(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0l, 255l)); }

// Plane of f(x, y) plus i.i.d. Gaussian noise, rounded and clipped like the eval tool.
template <class F>
Img make(int w, int h, double sigma, unsigned seed, F f) {
  Img img(w, h);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, sigma);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.px[static_cast<std::size_t>(y * w + x)] = clip8(f(x, y) + n(rng));
  return img;
}

// Plain whole-image Immerkaer (1996), written out here so this test does not
// depend on src/metric/noise_estimator: sqrt(pi/2)/6 * mean |I * M|.
double whole_image_immerkaer(const Img& img) {
  static const int M[3][3] = {{1, -2, 1}, {-2, 4, -2}, {1, -2, 1}};
  double sum = 0;
  for (int y = 1; y + 1 < img.h; ++y)
    for (int x = 1; x + 1 < img.w; ++x) {
      int r = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          r += M[dy + 1][dx + 1] * img.px[static_cast<std::size_t>((y + dy) * img.w + x + dx)];
      sum += std::abs(r);
    }
  return std::sqrt(kPi / 2.0) / 6.0 * sum / (static_cast<double>(img.w - 2) * (img.h - 2));
}

TEST(PcaNoise, FlatPlusGaussianWithinFivePercent) {
  for (double sigma : {2.0, 5.0, 10.0}) {
    const Img img = make(320, 240, sigma, 11u + static_cast<unsigned>(sigma), [](int, int) { return 128.0; });
    const PcaNoiseResult r = nae::estimate_noise_pca(img.view());
    ASSERT_TRUE(r.valid) << sigma;
    EXPECT_NEAR(r.sigma, sigma, 0.05 * sigma) << sigma;
    EXPECT_GT(r.patches, 1000u);
  }
}

// A smooth high-contrast 2-D sinusoid is the worst case for a Laplacian
// estimator (its response is pure signal) but has rank 4 in patch space, so
// the PCA estimate stays within 5 % while whole-image Immerkaer is off > 3x.
TEST(PcaNoise, SinusoidTextureWhereImmerkaerFails) {
  for (double sigma : {2.0, 5.0}) {
    const Img img = make(320, 240, sigma, 5u, [](int x, int y) {
      return 128.0 + 90.0 * std::sin(2 * kPi * x / 5.3) * std::cos(2 * kPi * y / 4.1);
    });
    const PcaNoiseResult r = nae::estimate_noise_pca(img.view());
    ASSERT_TRUE(r.valid);
    EXPECT_NEAR(r.sigma, sigma, 0.05 * sigma);
    EXPECT_GT(whole_image_immerkaer(img), 3.0 * sigma);
  }
}

// Photo-like: a smooth shaded left part, and on the right gratings, a
// checkerboard with sharp edges and thin dark lines (rank far above 4).  The
// weak-texture refinement must bring the estimate within 5 % where Chen's
// test alone reads ~47 % and whole-image Immerkaer ~2.1x too high.
TEST(PcaNoise, EdgesAndGratingsRefinementHelps) {
  const double sigma = 3.0;
  const Img img = make(384, 288, sigma, 9u, [](int x, int y) {
    double v = 90.0 + 0.15 * x + 0.1 * y;
    if (x < 150) return v;
    v += 25.0 * std::sin(0.9 * x + 0.4 * y) + 20.0 * std::cos(0.3 * x - 1.1 * y);
    if (((x / 12) + (y / 12)) % 2 == 0) v += 50.0;
    if ((x * 7 + y * 3) % 97 < 6) v -= 60.0;
    return v;
  });
  const PcaNoiseResult r = nae::estimate_noise_pca(img.view());
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.sigma, sigma, 0.05 * sigma);
  EXPECT_GT(r.iterations, 0);
  EXPECT_GT(r.chen_sigma, 1.3 * sigma);
  EXPECT_GT(whole_image_immerkaer(img), 1.8 * sigma);
}

// Patches with clipped pixels are skipped: half the plane sits near white and
// clips, yet the estimate from the other half is unbiased; without the band the
// clipped half drags it down.
TEST(PcaNoise, ClippedRegionExcluded) {
  const double sigma = 8.0;
  const Img img = make(320, 240, sigma, 3u, [](int x, int) { return x < 160 ? 120.0 : 252.0; });
  const PcaNoiseResult r = nae::estimate_noise_pca(img.view());
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.sigma, sigma, 0.05 * sigma);
  PcaNoiseParams no_band;
  no_band.tau_low = 0;
  no_band.tau_high = 255;
  const PcaNoiseResult biased = nae::estimate_noise_pca(img.view(), no_band);
  EXPECT_LT(biased.sigma, 0.9 * sigma);
}

TEST(PcaNoise, StridedViewEqualsPackedCopy) {
  const Img img = make(203, 151, 4.0, 21u, [](int x, int y) { return 100.0 + 0.3 * x + 40.0 * std::sin(y * 0.2); });
  // Same samples as channel 1 of a 3-channel interleaved buffer with padded rows.
  const int pstride = 3;
  const std::ptrdiff_t stride = 203 * pstride + 17;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(stride) * 151, 255);
  for (int y = 0; y < 151; ++y)
    for (int x = 0; x < 203; ++x)
      buf[static_cast<std::size_t>(y * stride + x * pstride + 1)] = img.px[static_cast<std::size_t>(y * 203 + x)];
  const ImageView strided(buf.data() + 1, 203, 151, stride, pstride);
  for (int k : {4, 7, 9}) {
    PcaNoiseParams p;
    p.patch_size = k;
    p.stride = 2;
    const PcaNoiseResult a = nae::estimate_noise_pca(img.view(), p);
    const PcaNoiseResult b = nae::estimate_noise_pca(strided, p);
    EXPECT_TRUE(a.valid);
    EXPECT_EQ(a.sigma, b.sigma) << k;
    EXPECT_EQ(a.patches, b.patches) << k;
    EXPECT_EQ(a.chen_sigma, b.chen_sigma) << k;
  }
}

TEST(PcaNoise, DeterministicAndScratchReuse) {
  const Img a = make(200, 160, 6.0, 1u, [](int x, int) { return 60.0 + x * 0.5; });
  const Img b = make(90, 70, 2.0, 2u, [](int, int y) { return 200.0 - y; });
  nae::PcaNoiseScratch scratch;
  const PcaNoiseResult a1 = nae::estimate_noise_pca(a.view(), {}, scratch);
  const PcaNoiseResult b1 = nae::estimate_noise_pca(b.view(), {}, scratch);
  const PcaNoiseResult a2 = nae::estimate_noise_pca(a.view(), {}, scratch);
  EXPECT_EQ(a1.sigma, a2.sigma);
  EXPECT_EQ(a1.patches, a2.patches);
  EXPECT_EQ(b1.sigma, nae::estimate_noise_pca(b.view()).sigma);
}

TEST(PcaNoise, DegenerateInputsFiniteAndFlagged) {
  // Flat: zero noise is a valid answer.
  Img flat(64, 48);
  std::fill(flat.px.begin(), flat.px.end(), 128);
  PcaNoiseResult r = nae::estimate_noise_pca(flat.view());
  EXPECT_TRUE(r.valid);
  EXPECT_EQ(r.sigma, 0.0);
  // Saturated (and a plane entirely outside the band): no usable patch.
  for (std::uint8_t level : {0, 5, 250, 255}) {
    std::fill(flat.px.begin(), flat.px.end(), level);
    r = nae::estimate_noise_pca(flat.view());
    EXPECT_FALSE(r.valid) << int(level);
    EXPECT_EQ(r.sigma, 0.0);
    EXPECT_EQ(r.patches, 0u);
  }
  // Smaller than one patch, 1xN, Nx1, null data.
  const Img noisy = make(64, 64, 5.0, 4u, [](int, int) { return 128.0; });
  for (auto [w, h] : {std::pair{6, 64}, std::pair{64, 6}, std::pair{1, 64}, std::pair{64, 1}, std::pair{2, 2}}) {
    r = nae::estimate_noise_pca(ImageView(noisy.px.data(), w, h, 64, 1));
    EXPECT_FALSE(r.valid) << w << "x" << h;
    EXPECT_EQ(r.sigma, 0.0);
  }
  EXPECT_FALSE(nae::estimate_noise_pca(ImageView(nullptr, 64, 64, 64, 1)).valid);
  EXPECT_FALSE(nae::estimate_noise_pca(ImageView(noisy.px.data(), 64, 64, 10, 1)).valid);
  // Exactly one patch, and too few patches for the covariance: finite, flagged.
  PcaNoiseParams p;
  p.patch_size = 8;
  r = nae::estimate_noise_pca(ImageView(noisy.px.data(), 8, 8, 64, 1), p);
  EXPECT_FALSE(r.valid);
  EXPECT_TRUE(std::isfinite(r.sigma));
  r = nae::estimate_noise_pca(ImageView(noisy.px.data(), 20, 20, 64, 1), p);
  EXPECT_FALSE(r.valid);
  EXPECT_TRUE(std::isfinite(r.sigma));
  EXPECT_GE(r.sigma, 0.0);
  // Extreme noise that clips a lot, and random binary pixels: finite.
  const Img wild = make(128, 96, 200.0, 8u, [](int, int) { return 128.0; });
  r = nae::estimate_noise_pca(wild.view());
  EXPECT_TRUE(std::isfinite(r.sigma));
  EXPECT_TRUE(std::isfinite(r.chen_sigma));
}

TEST(PcaNoise, ParametersValidatedAndEffective) {
  EXPECT_EQ(PcaNoiseParams{}.validate(), "");
  const auto bad = [](auto mutate) {
    PcaNoiseParams p;
    mutate(p);
    return p;
  };
  const PcaNoiseParams bads[] = {
      bad([](PcaNoiseParams& p) { p.patch_size = 1; }),     bad([](PcaNoiseParams& p) { p.patch_size = 13; }),
      bad([](PcaNoiseParams& p) { p.stride = 0; }),         bad([](PcaNoiseParams& p) { p.max_patches = 0; }),
      bad([](PcaNoiseParams& p) { p.max_patches = 4000001; }),
      bad([](PcaNoiseParams& p) { p.tau_low = 200; p.tau_high = 100; }),
      bad([](PcaNoiseParams& p) { p.tau_high = 256; }),     bad([](PcaNoiseParams& p) { p.tau_low = -1; }),
      bad([](PcaNoiseParams& p) { p.refine_iterations = -1; }),
      bad([](PcaNoiseParams& p) { p.keep_quantile = 1.0; }),
      bad([](PcaNoiseParams& p) { p.keep_quantile = std::nan(""); }),
      bad([](PcaNoiseParams& p) { p.min_patches = 0; }),
  };
  const Img img = make(128, 96, 5.0, 6u, [](int, int) { return 128.0; });
  for (const PcaNoiseParams& p : bads) {
    EXPECT_NE(p.validate(), "");
    const PcaNoiseResult r = nae::estimate_noise_pca(img.view(), p);
    EXPECT_FALSE(r.valid);
    EXPECT_EQ(r.sigma, 0.0);
  }
  // No refinement: the result is Chen et al.'s estimate itself.
  const Img tex = make(256, 192, 2.0, 7u, [](int x, int y) { return 128.0 + 40.0 * std::sin(0.7 * x * y / 50.0); });
  PcaNoiseParams chen;
  chen.refine_iterations = 0;
  const PcaNoiseResult rc = nae::estimate_noise_pca(tex.view(), chen);
  EXPECT_EQ(rc.sigma, rc.chen_sigma);
  EXPECT_EQ(rc.iterations, 0);
  const PcaNoiseResult rr = nae::estimate_noise_pca(tex.view());
  EXPECT_EQ(rr.chen_sigma, rc.chen_sigma);
  EXPECT_LT(rr.patches, rc.patches);  // refinement dropped textured patches
  // The patch grid thins out to honour max_patches; with ~500 disjoint
  // patches of 49 pixels the Marchenko-Pastur spread pulls Chen's mean ~8 %
  // low, which the mp_correction option undoes (no refinement, to isolate it).
  const Img big = make(256, 192, 5.0, 12u, [](int, int) { return 128.0; });
  PcaNoiseParams few;
  few.max_patches = 500;
  few.refine_iterations = 0;
  const PcaNoiseResult rf = nae::estimate_noise_pca(big.view(), few);
  EXPECT_LE(rf.patches, 500u);
  EXPECT_GT(rf.patches, 400u);
  EXPECT_TRUE(rf.valid);
  EXPECT_LT(rf.sigma, 0.96 * 5.0);
  few.mp_correction = true;
  const PcaNoiseResult rm = nae::estimate_noise_pca(big.view(), few);
  EXPECT_NEAR(rm.sigma, 5.0, 0.15);
  // min_patches above what the plane offers: same estimate, flagged.
  PcaNoiseParams strict;
  strict.min_patches = 4000000;
  strict.refine_iterations = 0;
  const PcaNoiseResult rs = nae::estimate_noise_pca(img.view(), strict);
  EXPECT_FALSE(rs.valid);
  EXPECT_TRUE(std::isfinite(rs.sigma));
}

TEST(PcaNoise, ChenEigenvalueTest) {
  using nae::detail::chen_noise_variance;
  EXPECT_DOUBLE_EQ(chen_noise_variance({1, 2, 3}), 2.0);           // mean is the median at once
  EXPECT_DOUBLE_EQ(chen_noise_variance({1, 1, 1, 1, 100}), 1.0);  // the outlier is dropped
  EXPECT_DOUBLE_EQ(chen_noise_variance({0.9, 1.0, 1.1, 50, 400}), 1.0);
  EXPECT_DOUBLE_EQ(chen_noise_variance({-1e-9, -1e-9}), 0.0);      // rounding never gives < 0
  EXPECT_DOUBLE_EQ(chen_noise_variance({}), 0.0);
}

// Both solvers against a matrix with known eigenvalues: Q diag(l) Q^T, Q a
// product of Householder reflections; the spread mimics patch covariances.
TEST(PcaNoise, EigenSolversRecoverKnownSpectrum) {
  for (int n : {1, 2, 3, 16, 49, 64}) {
    std::mt19937 rng(static_cast<unsigned>(n));
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<double> want(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) want[static_cast<std::size_t>(i)] = i < n / 2 ? 1.0 + 0.01 * i : std::pow(1.3, i);
    std::vector<double> a(static_cast<std::size_t>(n * n), 0.0);
    for (int i = 0; i < n; ++i) a[static_cast<std::size_t>(i * n + i)] = want[static_cast<std::size_t>(i)];
    for (int rep = 0; rep < 3; ++rep) {  // A <- H A H, H = I - 2 u u^T / u^T u
      std::vector<double> u(static_cast<std::size_t>(n));
      double uu = 0;
      for (double& v : u) { v = g(rng); uu += v * v; }
      std::vector<double> h(static_cast<std::size_t>(n * n));
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          h[static_cast<std::size_t>(i * n + j)] = (i == j) - 2.0 * u[static_cast<std::size_t>(i)] * u[static_cast<std::size_t>(j)] / uu;
      std::vector<double> t(static_cast<std::size_t>(n * n), 0.0), b(t);
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k)
          for (int j = 0; j < n; ++j) t[static_cast<std::size_t>(i * n + j)] += h[static_cast<std::size_t>(i * n + k)] * a[static_cast<std::size_t>(k * n + j)];
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k)
          for (int j = 0; j < n; ++j) b[static_cast<std::size_t>(i * n + j)] += t[static_cast<std::size_t>(i * n + k)] * h[static_cast<std::size_t>(k * n + j)];
      a = b;
    }
    std::sort(want.begin(), want.end());
    std::vector<double> fast, jac, work, a1 = a, a2 = a;
    nae::detail::symmetric_eigenvalues(a1.data(), n, fast, work);
    nae::detail::jacobi_eigenvalues(a2.data(), n, jac);
    ASSERT_EQ(fast.size(), want.size());
    ASSERT_EQ(jac.size(), want.size());
    for (int i = 0; i < n; ++i) {
      const double tol = 1e-9 * std::max(1.0, want[static_cast<std::size_t>(n - 1)]);
      EXPECT_NEAR(fast[static_cast<std::size_t>(i)], want[static_cast<std::size_t>(i)], tol) << n << " " << i;
      EXPECT_NEAR(jac[static_cast<std::size_t>(i)], want[static_cast<std::size_t>(i)], tol) << n << " " << i;
    }
  }
}

}  // namespace
