// The noise percentile without a full key histogram (sampled histogram ->
// bracket -> counts in the gradient pass): it must give exactly what the full
// 64,769-bin histogram gives, on every kind of frame, including frames built so
// that the sampled rows lie about the rest (the bracket misses).
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "metric/noise_estimator.hpp"
#include "metric/plane_scan.hpp"
#include "metric/quality_metric.hpp"
#include "metric_reference.hpp"

namespace nae {
namespace {

using test::Plane;

// The exact path: full key histogram, nearest-rank threshold, masked pass.
NoiseEstimate exact_estimate(const ImageView& v, const NoiseParams& params = {}) {
  std::vector<std::uint32_t> kh(detail::kKeyCount, 0);
  detail::GradientScan spec;
  spec.key_hist = kh.data();
  detail::Scratch scratch;
  detail::scan_gradient(v, spec, scratch);
  NoiseEstimator ne(params);
  return ne.estimate_with_key_histogram(v, kh.data());
}

void expect_same(const NoiseEstimate& a, const NoiseEstimate& b, const char* what) {
  EXPECT_EQ(a.sigma, b.sigma) << what;  // bit-identical, not close
  EXPECT_EQ(a.samples, b.samples) << what;
  EXPECT_EQ(a.threshold_m2, b.threshold_m2) << what;
  EXPECT_EQ(a.fallback, b.fallback) << what;
  EXPECT_EQ(a.valid, b.valid) << what;
}

// Rows iy % 8 == 0 (the sampled ones) hold `sampled`, the others `rest`.
Plane interleave_rows(const Plane& sampled, const Plane& rest) {
  Plane p(sampled.w, sampled.h);
  for (int y = 0; y < p.h; ++y)
    for (int x = 0; x < p.w; ++x) {
      const bool s = y >= 1 && (y - 1) % kKeySampleRowStep == 0;
      p.at(x, y) = s ? sampled.at(x, y) : rest.at(x, y);
    }
  return p;
}

TEST(PercentileBracket, SampleBinsAreMonotoneAndExactBelow512) {
  std::uint32_t prev = 0;
  for (std::uint32_t k = 0; k < 70000; ++k) {
    const std::uint32_t b = detail::sample_bin_of(k);
    ASSERT_GE(b, prev) << k;
    ASSERT_LT(b, detail::kSampleBins) << k;
    if (k < detail::kSampleExact) {
      ASSERT_EQ(b, k);
    }
    if (k <= detail::kNoise16MaxThreshold) {
      ASSERT_LE(detail::sample_bin_first_key(b), k) << k;
      ASSERT_GE(detail::sample_bin_last_key(b), k) << k;
      ASSERT_LT(b, detail::kSampleOverflowBin) << k;
    }
    if (k > 32767) {
      ASSERT_EQ(b, detail::kSampleOverflowBin) << k;
    }
    prev = b;
  }
}

TEST(PercentileBracket, EqualsFullHistogramOnPhotoLikeAndNoiseFrames) {
  int bracket_hits = 0;
  for (unsigned seed = 1; seed <= 6; ++seed)
    for (double sigma : {0.0, 1.0, 3.0, 8.0, 20.0}) {
      const Plane p = test::structured(320 + static_cast<int>(seed), 241, sigma, seed);
      NoiseEstimator ne;
      const NoiseEstimate e = ne.estimate(p.view());
      expect_same(e, exact_estimate(p.view()), "structured");
      bracket_hits += e.passes <= 1 ? 1 : 0;  // 0: summed in the gradient pass
    }
  for (double sigma : {0.5, 2.0, 10.0, 40.0, 90.0}) {
    const Plane p = test::flat_plus_noise(400, 300, 128.0, sigma, 7u);
    NoiseEstimator ne;
    expect_same(ne.estimate(p.view()), exact_estimate(p.view()), "flat+noise");
  }
  // The bracket is the normal path, not the exception.
  EXPECT_GE(bracket_hits, 28);
}

TEST(PercentileBracket, SampledRowsUnlikeTheRestStillExact) {
  // Sampled rows flat, the rest noisy: the sample puts the percentile at 0.
  const Plane flat(320, 257, 100);
  const Plane noisy = test::flat_plus_noise(320, 257, 100.0, 12.0, 3u);
  for (const Plane& p : std::vector<Plane>{interleave_rows(flat, noisy), interleave_rows(noisy, flat)}) {
    NoiseEstimator ne;
    const NoiseEstimate e = ne.estimate(p.view());
    expect_same(e, exact_estimate(p.view()), "interleaved");
    EXPECT_EQ(e.passes, 2) << "the bracket should have missed";
  }
}

TEST(PercentileBracket, TiesFlatAreasClippingAndTinyFrames) {
  // Half flat (m2 = 0 ties at the percentile), half noise; clipped; tiny.
  Plane half = test::flat_plus_noise(300, 260, 128.0, 6.0, 9u);
  for (int y = 0; y < 260; ++y)
    for (int x = 0; x < 150; ++x) half.at(x, y) = 90;
  Plane clipped = test::structured(300, 260, 4.0, 5u);
  for (auto& v : clipped.px) v = static_cast<std::uint8_t>(std::min(255, v * 3));
  const Plane black(300, 260, 0), white(300, 260, 255);
  for (const Plane* p : std::vector<const Plane*>{&half, &clipped, &black, &white}) {
    NoiseEstimator ne;
    expect_same(ne.estimate(p->view()), exact_estimate(p->view()), "ties/clipping");
  }
  for (int w : {3, 4, 17, 64}) {
    for (int h : {3, 5, 66, 70}) {
      const Plane p = test::structured(w, h, 5.0, static_cast<unsigned>(w * 100 + h));
      NoiseEstimator ne;
      expect_same(ne.estimate(p.view()), exact_estimate(p.view()), "small");
    }
  }
}

TEST(PercentileBracket, PercentileParameterAndStridedViews) {
  const Plane p = test::structured(333, 250, 6.0, 11u);
  for (double pct : {0.001, 0.05, 0.1, 0.3, 0.5, 0.9, 1.0}) {
    NoiseParams np;
    np.percentile = pct;
    NoiseEstimator ne(np);
    expect_same(ne.estimate(p.view()), exact_estimate(p.view(), np), "percentile");
  }
  // Every other byte of a 2-channel buffer.
  std::vector<std::uint8_t> inter(static_cast<std::size_t>(p.w) * p.h * 2, 7);
  for (int y = 0; y < p.h; ++y)
    for (int x = 0; x < p.w; ++x) inter[(static_cast<std::size_t>(y) * p.w + x) * 2] = p.at(x, y);
  const ImageView strided(inter.data(), p.w, p.h, p.w * 2, 2);
  NoiseEstimator ne;
  expect_same(ne.estimate(strided), exact_estimate(p.view()), "strided");
}

TEST(PercentileBracket, QualityMetricNoiseMatchesExactPath) {
  for (unsigned seed : {2u, 4u}) {
    const Plane p = test::structured(640, 480, 5.0, seed);
    QualityMetric m;
    const MetricResult r = m.evaluate(p.view());
    const NoiseEstimate e = exact_estimate(p.view());
    EXPECT_EQ(r.noise, e.sigma);
    EXPECT_EQ(r.noise_samples, e.samples);
  }
}

}  // namespace
}  // namespace nae
