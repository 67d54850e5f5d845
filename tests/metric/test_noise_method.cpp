// NoiseMethod::Pca end to end: NoiseEstimator::estimate() against
// estimate_noise_pca(), its whole-image fallback, and QualityMetric with
// MetricParams::noise_method (GRAY8, RGB, the robust kind, validate()).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "metric/noise_estimator.hpp"
#include "metric/pca_noise_estimator.hpp"
#include "metric/quality_metric.hpp"
#include "metric_reference.hpp"

namespace nae {
namespace {

using test::Plane;

PcaNoiseResult direct_pca(const Plane& p, int tau_low = 15, int tau_high = 235) {
  PcaNoiseParams pp;
  pp.tau_low = tau_low;
  pp.tau_high = tau_high;
  return estimate_noise_pca(p.view(), pp);
}

MetricParams with_method(NoiseMethod method, MetricKind kind = MetricKind::NoiseAware) {
  MetricParams mp;
  mp.kind = kind;
  mp.noise_method = method;
  return mp;
}

TEST(NoiseMethodPca, EstimateEqualsPcaEstimatorOnStructuredPlane) {
  const Plane p = test::structured(320, 240, 4.0, 21u);
  const PcaNoiseResult want = direct_pca(p);
  ASSERT_TRUE(want.valid);
  NoiseEstimator ne;
  for (int call = 0; call < 2; ++call) {  // the second call reuses the scratch
    const NoiseEstimate e = ne.estimate(p.view(), NoiseMethod::Pca);
    EXPECT_EQ(e.sigma, want.sigma);
    EXPECT_EQ(e.samples, want.patches);
    EXPECT_TRUE(e.valid);
    EXPECT_FALSE(e.fallback);
    EXPECT_EQ(e.threshold_m2, 0u);
    EXPECT_EQ(e.passes, 1);
  }
  // Structure leaks into whole-image Immerkaer: the PCA estimate is a different one.
  const NoiseEstimate whole = ne.estimate(p.view(), NoiseMethod::WholeImage);
  EXPECT_GT(whole.sigma, want.sigma);
  // 4 plus 1/12 of rounding: the PCA estimate is near it (the masked one too).
  EXPECT_NEAR(want.sigma, std::sqrt(16.0 + 1.0 / 12.0), 0.1 * 4.0);
}

TEST(NoiseMethodPca, UsesTheUnsaturatedBandOfNoiseParams) {
  const Plane p = test::structured(320, 240, 3.0, 22u);
  NoiseParams np;
  np.tau_low = 90;
  np.tau_high = 200;
  NoiseEstimator ne(np);
  const NoiseEstimate e = ne.estimate(p.view(), NoiseMethod::Pca);
  const PcaNoiseResult narrow = direct_pca(p, 90, 200);
  ASSERT_TRUE(narrow.valid);
  EXPECT_EQ(e.sigma, narrow.sigma);
  EXPECT_EQ(e.samples, narrow.patches);
  // The band matters on this plane: the default band keeps more patches.
  EXPECT_LT(narrow.patches, direct_pca(p).patches);
}

TEST(NoiseMethodPca, StridedChannelEqualsPackedPlane) {
  const Plane p = test::structured(161, 123, 5.0, 23u);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(p.w) * p.h * 3, 7);
  for (std::size_t i = 0; i < p.px.size(); ++i) rgb[i * 3 + 1] = p.px[i];
  const ImageView green(rgb.data() + 1, p.w, p.h, p.w * 3, 3);
  NoiseEstimator ne;
  const NoiseEstimate strided = ne.estimate(green, NoiseMethod::Pca);
  const NoiseEstimate packed = ne.estimate(p.view(), NoiseMethod::Pca);
  EXPECT_FALSE(packed.fallback);
  EXPECT_EQ(strided.sigma, packed.sigma);
  EXPECT_EQ(strided.samples, packed.samples);
}

TEST(NoiseMethodPca, TinyPlaneFallsBackToWholeImage) {
  const Plane p = test::flat_plus_noise(5, 5, 128.0, 6.0, 24u);
  ASSERT_FALSE(direct_pca(p).valid);  // under 7x7
  NoiseEstimator ne;
  const NoiseEstimate e = ne.estimate(p.view(), NoiseMethod::Pca);
  const NoiseEstimate whole = ne.estimate(p.view(), NoiseMethod::WholeImage);
  EXPECT_TRUE(e.fallback);
  EXPECT_TRUE(e.valid);
  EXPECT_TRUE(std::isfinite(e.sigma));
  EXPECT_GT(e.sigma, 0.0);
  EXPECT_EQ(e.sigma, whole.sigma);
  EXPECT_EQ(e.samples, 9u);  // the 3x3 interior
  EXPECT_EQ(e.passes, 2);
}

TEST(NoiseMethodPca, SaturatedPlaneFallsBackToWholeImage) {
  // Noise around 250: every 7x7 patch has a pixel above tau_high, no usable patch.
  const Plane p = test::flat_plus_noise(120, 90, 250.0, 3.0, 25u);
  const PcaNoiseResult direct = direct_pca(p);
  ASSERT_FALSE(direct.valid);
  EXPECT_EQ(direct.patches, 0u);
  NoiseEstimator ne;
  const NoiseEstimate e = ne.estimate(p.view(), NoiseMethod::Pca);
  EXPECT_TRUE(e.fallback);
  EXPECT_TRUE(std::isfinite(e.sigma));
  EXPECT_GT(e.sigma, 0.0);
  EXPECT_EQ(e.sigma, ne.estimate(p.view(), NoiseMethod::WholeImage).sigma);
}

TEST(NoiseMethodPca, MetricNoiseIsThePcaSigmaAndOtherTermsUnchanged) {
  const Plane p = test::structured(320, 240, 6.0, 26u);
  const PcaNoiseResult want = direct_pca(p);
  ASSERT_TRUE(want.valid);
  QualityMetric masked_metric(with_method(NoiseMethod::Masked));
  QualityMetric pca_metric(with_method(NoiseMethod::Pca));
  const MetricResult masked = masked_metric.evaluate(p.view());
  const MetricResult pca = pca_metric.evaluate(p.view());
  EXPECT_EQ(pca.noise, want.sigma);
  EXPECT_EQ(pca.noise_samples, want.patches);
  EXPECT_FALSE(pca.noise_fallback);
  EXPECT_NE(pca.noise, masked.noise);
  EXPECT_EQ(pca.gradient, masked.gradient);
  EXPECT_EQ(pca.entropy, masked.entropy);
  EXPECT_EQ(pca.mean, masked.mean);
  EXPECT_EQ(pca.low_clip_fraction, masked.low_clip_fraction);
  EXPECT_EQ(pca.high_clip_fraction, masked.high_clip_fraction);
  EXPECT_EQ(pca.valid, masked.valid);
  EXPECT_TRUE(pca.valid);
  EXPECT_DOUBLE_EQ(pca.score, 0.4 * pca.gradient + 0.6 * pca.entropy - 0.4 * pca.noise);
  EXPECT_EQ(pca_metric.cell_means(), masked_metric.cell_means());
}

TEST(NoiseMethodPca, SwitchingMethodsOnOneMetricLeavesNoState) {
  const Plane p = test::structured(256, 200, 3.0, 27u);
  QualityMetric fresh;
  const MetricResult masked = fresh.evaluate(p.view());
  QualityMetric m(with_method(NoiseMethod::Pca));
  const MetricResult pca = m.evaluate(p.view());
  m.set_params(with_method(NoiseMethod::Masked));
  const MetricResult back = m.evaluate(p.view());
  EXPECT_EQ(back.noise, masked.noise);
  EXPECT_EQ(back.noise_samples, masked.noise_samples);
  EXPECT_EQ(back.score, masked.score);
  m.set_params(with_method(NoiseMethod::Pca));
  EXPECT_EQ(m.evaluate(p.view()).noise, pca.noise);
}

TEST(NoiseMethodPca, MetricFallsBackOnATinyFrame) {
  const Plane p = test::flat_plus_noise(5, 5, 100.0, 8.0, 28u);
  QualityMetric m(with_method(NoiseMethod::Pca));
  const MetricResult r = m.evaluate(p.view());
  NoiseEstimator ne;
  EXPECT_TRUE(r.noise_fallback);
  EXPECT_TRUE(std::isfinite(r.noise));
  EXPECT_TRUE(std::isfinite(r.score));
  EXPECT_EQ(r.noise, ne.estimate(p.view(), NoiseMethod::WholeImage).sigma);
}

TEST(NoiseMethodPca, RgbAveragesThreeChannelEstimates) {
  const int w = 240, h = 180;
  const Plane planes[3] = {test::structured(w, h, 2.0, 31u), test::structured(w, h, 5.0, 32u),
                           test::structured(w, h, 9.0, 33u)};
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  for (int c = 0; c < 3; ++c)
    for (std::size_t i = 0; i < planes[c].px.size(); ++i) rgb[i * 3 + static_cast<std::size_t>(c)] = planes[c].px[i];
  const ImageView r(rgb.data(), w, h, w * 3, 3), g(rgb.data() + 1, w, h, w * 3, 3),
      b(rgb.data() + 2, w, h, w * 3, 3);
  double sum = 0.0;
  std::uint64_t patches = 0;
  for (const Plane& pl : planes) {
    const PcaNoiseResult e = direct_pca(pl);
    ASSERT_TRUE(e.valid);
    sum += e.sigma;
    patches += e.patches;
  }
  QualityMetric pca_metric(with_method(NoiseMethod::Pca));
  QualityMetric masked_metric(with_method(NoiseMethod::Masked));
  const MetricResult pca = pca_metric.evaluate_rgb(r, g, b);
  const MetricResult masked = masked_metric.evaluate_rgb(r, g, b);
  EXPECT_NEAR(pca.noise, sum / 3.0, 1e-12);
  EXPECT_EQ(pca.noise_samples, patches);
  EXPECT_FALSE(pca.noise_fallback);
  EXPECT_NE(pca.noise, masked.noise);
  EXPECT_EQ(pca.gradient, masked.gradient);
  EXPECT_EQ(pca.entropy, masked.entropy);
  EXPECT_EQ(pca.mean, masked.mean);
}

TEST(NoiseMethodPca, RobustKindRaisesGammaFromThePcaSigma) {
  // sigma 10: z sqrt(12) sigma / 1442.5 = 0.126 > gamma = 0.06, so the robust
  // kind rescans with gamma_eff = noise_gamma(sigma_pca).
  const Plane p = test::structured(320, 240, 10.0, 34u);
  const PcaNoiseResult want = direct_pca(p);
  ASSERT_TRUE(want.valid);
  QualityMetric robust(with_method(NoiseMethod::Pca, MetricKind::NoiseAwareRobust));
  const MetricResult r = robust.evaluate(p.view());
  EXPECT_EQ(r.noise, want.sigma);
  const double gamma_eff = noise_gamma(robust.params(), want.sigma);
  ASSERT_GT(gamma_eff, robust.params().gamma);
  // Eq. 1-3 with gamma = gamma_eff give the same gradient term.
  MetricParams raised = with_method(NoiseMethod::Pca);
  raised.gamma = gamma_eff;
  QualityMetric plain(raised);
  const MetricResult expect = plain.evaluate(p.view());
  ASSERT_TRUE(expect.valid);
  EXPECT_EQ(r.gradient, expect.gradient);
  EXPECT_EQ(r.entropy, expect.entropy);
  EXPECT_DOUBLE_EQ(r.score, 0.4 * r.gradient + 0.6 * r.entropy - 0.4 * r.noise);
  // ... and differ from the paper's gamma.
  QualityMetric paper(with_method(NoiseMethod::Pca));
  EXPECT_NE(paper.evaluate(p.view()).gradient, r.gradient);
}

TEST(NoiseMethodPca, ValidateAcceptsMaskedAndPcaOnly) {
  EXPECT_EQ(with_method(NoiseMethod::Masked).validate(), "");
  EXPECT_EQ(with_method(NoiseMethod::Pca).validate(), "");
  EXPECT_NE(with_method(NoiseMethod::WholeImage).validate().find("noise_method"), std::string::npos);
  const MetricParams bad = with_method(static_cast<NoiseMethod>(42));
  EXPECT_NE(bad.validate().find("noise_method"), std::string::npos);
  // set_params keeps the previous (valid) set.
  QualityMetric m(with_method(NoiseMethod::Pca));
  m.set_params(bad);
  EXPECT_EQ(m.params().noise_method, NoiseMethod::Pca);
}

TEST(NoiseMethodPca, NamesRoundTrip) {
  for (NoiseMethod method : {NoiseMethod::Masked, NoiseMethod::Pca}) {
    const auto parsed = noise_method_from_string(to_string(method));
    ASSERT_TRUE(parsed.has_value());
    EXPECT_EQ(*parsed, method);
  }
  EXPECT_STREQ(to_string(NoiseMethod::Masked), "masked");
  EXPECT_STREQ(to_string(NoiseMethod::Pca), "pca");
  EXPECT_FALSE(noise_method_from_string("PCA").has_value());
  EXPECT_FALSE(noise_method_from_string("whole-image").has_value());
  EXPECT_FALSE(noise_method_from_string("").has_value());
}

}  // namespace
}  // namespace nae
