#include <gtest/gtest.h>

#include <cmath>

#include "image/image_ops.hpp"
#include "metric/noise_estimator.hpp"
#include "metric/quality_metric.hpp"
#include "metric_reference.hpp"

namespace nae {
namespace {

using test::Plane;

void expect_finite(const MetricResult& r) {
  EXPECT_TRUE(std::isfinite(r.gradient));
  EXPECT_TRUE(std::isfinite(r.entropy));
  EXPECT_TRUE(std::isfinite(r.noise));
  EXPECT_TRUE(std::isfinite(r.score));
  EXPECT_TRUE(std::isfinite(r.mean));
  EXPECT_TRUE(std::isfinite(r.low_clip_fraction));
  EXPECT_TRUE(std::isfinite(r.high_clip_fraction));
}

const double kSqrt2Inv = 1.0 / std::sqrt(2.0);

TEST(QualityMetric, FlatFramesGiveZeroTermsAndInvalid) {
  QualityMetric m;
  for (int level : {0, 1, 15, 128, 235, 255}) {
    Plane p(64, 48, static_cast<std::uint8_t>(level));
    const MetricResult r = m.evaluate(p.view());
    expect_finite(r);
    EXPECT_EQ(r.gradient, 0.0) << level;
    EXPECT_EQ(r.entropy, 0.0) << level;
    EXPECT_EQ(r.noise, 0.0) << level;
    EXPECT_DOUBLE_EQ(r.mean, level);
    EXPECT_FALSE(r.valid);
    EXPECT_EQ(r.score, m.invalid_score());
    EXPECT_EQ(r.low_clip_fraction, level < 15 ? 1.0 : 0.0);
    EXPECT_EQ(r.high_clip_fraction, level > 235 ? 1.0 : 0.0);
  }
}

TEST(QualityMetric, FlatPlusGaussianNoiseWithinFivePercent) {
  QualityMetric m;
  for (double sigma : {2.0, 5.0, 10.0}) {
    const Plane p = test::flat_plus_noise(640, 480, 128.0, sigma, 1234u);
    const MetricResult r = m.evaluate(p.view());
    EXPECT_NEAR(r.noise, sigma, 0.05 * sigma) << sigma;
    EXPECT_FALSE(r.noise_fallback);
    // Homogeneous mask keeps ~p of the interior.
    EXPECT_GT(r.noise_samples, 638u * 478u / 20u);
    EXPECT_LT(r.noise_samples, 638u * 478u / 5u);
  }
}

TEST(QualityMetric, StepEdgeMatchesHandComputedValues) {
  // 102x102, 0 for x <= 50 and 255 for x >= 51: interior x = 50 and 51 (interior
  // columns 49 and 50) have gx = 4*255 = 1020, gy = 0, so g = 1/sqrt(2).  Default
  // 10x10 grid of 10x10 interior cells: cell columns 4 and 5 hold one edge pixel
  // per row, G = g~/10; 80 cells are 0.  E = g~/50, s = 0.04 g~, E/s = 0.5.
  Plane p(102, 102, 0);
  for (int y = 0; y < 102; ++y)
    for (int x = 51; x < 102; ++x) p.at(x, y) = 255;
  QualityMetric m;
  const MetricResult r = m.evaluate(p.view());
  expect_finite(r);
  const double gt = map_gradient_exact(kSqrt2Inv, 0.06, 1e3);
  ASSERT_EQ(m.cell_means().size(), 100u);
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      const double want = (j == 4 || j == 5) ? gt / 10.0 : 0.0;
      EXPECT_NEAR(m.cell_means()[static_cast<std::size_t>(i * 10 + j)], want, 2e-5) << i << "," << j;
    }
  EXPECT_NEAR(r.gradient, 2.0 * 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(r.entropy, 0.125);  // 51 + 51 columns: equal halves
  EXPECT_TRUE(r.valid);
  // Both levels are saturated (U empty), so the noise falls back to whole-image.
  EXPECT_TRUE(r.noise_fallback);
}

TEST(QualityMetric, CheckerboardAlignedCellsHandComputed) {
  // 8-px squares of 0/255 on 82x82: every 8x8 interior cell holds 24 edge pixels
  // with |g| = 1/sqrt(2) and 4 corner pixels with gx = gy = 510, g = 0.5.  All
  // cells are equal, so s(G) = 0: the ratio is capped and the frame is invalid.
  Plane p(82, 82);
  for (int y = 0; y < 82; ++y)
    for (int x = 0; x < 82; ++x) p.at(x, y) = ((x / 8 + y / 8) % 2) ? 255 : 0;
  QualityMetric m;
  const MetricResult r = m.evaluate(p.view());
  expect_finite(r);
  const double want =
      (24.0 * map_gradient_exact(kSqrt2Inv, 0.06, 1e3) + 4.0 * map_gradient_exact(0.5, 0.06, 1e3)) /
      64.0;
  for (double c : m.cell_means()) EXPECT_NEAR(c, want, 2e-5);
  EXPECT_FALSE(r.valid);
  EXPECT_DOUBLE_EQ(r.gradient, 2.0 * m.params().gradient_ratio_cap);
}

TEST(QualityMetric, CheckerboardUnalignedGridMatchesReference) {
  Plane p(82, 82);
  for (int y = 0; y < 82; ++y)
    for (int x = 0; x < 82; ++x) p.at(x, y) = ((x / 8 + y / 8) % 2) ? 200 : 40;
  MetricParams params;
  params.grid_rows = 3;
  params.grid_cols = 7;
  QualityMetric m(params);
  const MetricResult r = m.evaluate(p.view());
  const std::vector<double> ref = test::ref_cells(p.view(), 3, 7);
  ASSERT_EQ(m.cell_means().size(), ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) EXPECT_NEAR(m.cell_means()[i], ref[i], 2e-5);
  EXPECT_NEAR(r.gradient, test::ref_gradient(ref), 1e-3 * r.gradient);
  EXPECT_TRUE(r.valid);
}

TEST(QualityMetric, TwoLevelEqualHalvesEntropyIsExactlyKe) {
  Plane p(40, 30, 50);
  for (int y = 15; y < 30; ++y)
    for (int x = 0; x < 40; ++x) p.at(x, y) = 200;
  QualityMetric m;
  EXPECT_DOUBLE_EQ(m.evaluate(p.view()).entropy, 0.125);
  MetricParams params;
  params.k_entropy = 0.5;
  m.set_params(params);
  EXPECT_DOUBLE_EQ(m.evaluate(p.view()).entropy, 0.5);
  // Four equal quarters: 2 bits.
  for (int y = 0; y < 30; ++y)
    for (int x = 20; x < 40; ++x) p.at(x, y) = static_cast<std::uint8_t>(p.at(x, y) + 1);
  EXPECT_DOUBLE_EQ(m.evaluate(p.view()).entropy, 1.0);
}

TEST(QualityMetric, MatchesReferenceOnStructuredImages) {
  QualityMetric m;
  for (unsigned seed : {1u, 2u, 3u}) {
    const Plane p = test::structured(203, 157, 1.0 + seed * 3.0, seed);
    const MetricResult r = m.evaluate(p.view());
    const test::RefNoise rn = test::ref_noise(p.view());
    EXPECT_NEAR(r.noise, rn.sigma, 1e-12);
    EXPECT_EQ(r.noise_samples, rn.samples);
    EXPECT_EQ(r.noise_fallback, rn.fallback);
    const std::vector<double> cells = test::ref_cells(p.view(), 10, 10);
    for (std::size_t i = 0; i < cells.size(); ++i) EXPECT_NEAR(m.cell_means()[i], cells[i], 2e-5);
    EXPECT_NEAR(r.gradient, test::ref_gradient(cells), 1e-3 * r.gradient);
    EXPECT_NEAR(r.entropy, test::ref_entropy(p.view()), 1e-12);
    const double score = 0.4 * r.gradient + 0.6 * r.entropy - 0.4 * r.noise;
    EXPECT_NEAR(r.score, score, 1e-12);
    EXPECT_TRUE(r.valid);
  }
}

// Large flat areas take the kernels' uniform-block shortcut (16 equal gradient keys or
// intensities counted at once); blocks that are only partly flat, odd widths and a noisy
// half must still give exactly the reference's counts.
TEST(QualityMetric, MatchesReferenceOnImagesWithFlatAreas) {
  QualityMetric m;
  // Several flat widths: flat runs end at every offset within a 16-pixel block.
  for (int flat_w : {150, 30, 32, 33, 34, 35, 36, 38}) {
    const unsigned seed = static_cast<unsigned>(flat_w);
    Plane p = test::structured(333, 97, 4.0, seed);
    for (int y = 0; y < p.h; ++y)
      for (int x = 0; x < p.w; ++x) {
        if (x < flat_w) p.at(x, y) = static_cast<std::uint8_t>(40 + 60 * (x / 50));  // flat bands
        if (y < 20 && x >= 150) p.at(x, y) = 255;                                    // clipped
        if (x % 61 == 7 && y % 5 == 0) p.at(x, y) = static_cast<std::uint8_t>(x + y);  // spikes
      }
    const MetricResult r = m.evaluate(p.view());
    const test::RefNoise rn = test::ref_noise(p.view());
    EXPECT_NEAR(r.noise, rn.sigma, 1e-12);
    EXPECT_EQ(r.noise_samples, rn.samples);
    EXPECT_EQ(r.noise_fallback, rn.fallback);
    const std::vector<double> cells = test::ref_cells(p.view(), 10, 10);
    for (std::size_t i = 0; i < cells.size(); ++i) EXPECT_NEAR(m.cell_means()[i], cells[i], 2e-5);
    EXPECT_NEAR(r.entropy, test::ref_entropy(p.view()), 1e-12);
  }
}

// Embeds `p` into a larger buffer with the given pixel stride and row padding,
// filling the gaps with other data, as YUY2 luma or one channel of RGB would.
struct Strided {
  std::vector<std::uint8_t> buf;
  ImageView view;
  Strided(const Plane& p, int pixel_stride, int row_pad, int offset) {
    const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(p.w) * pixel_stride + row_pad;
    buf.assign(static_cast<std::size_t>(stride * p.h + offset + pixel_stride), 0);
    for (std::size_t i = 0; i < buf.size(); ++i) buf[i] = static_cast<std::uint8_t>(i * 37 + 11);
    for (int y = 0; y < p.h; ++y)
      for (int x = 0; x < p.w; ++x)
        buf[static_cast<std::size_t>(offset + y * stride + x * pixel_stride)] = p.at(x, y);
    view = ImageView(buf.data() + offset, p.w, p.h, stride, pixel_stride);
  }
};

void expect_same(const MetricResult& a, const MetricResult& b) {
  EXPECT_EQ(a.gradient, b.gradient);
  EXPECT_EQ(a.entropy, b.entropy);
  EXPECT_EQ(a.noise, b.noise);
  EXPECT_EQ(a.score, b.score);
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.low_clip_fraction, b.low_clip_fraction);
  EXPECT_EQ(a.high_clip_fraction, b.high_clip_fraction);
  EXPECT_EQ(a.noise_samples, b.noise_samples);
  EXPECT_EQ(a.noise_fallback, b.noise_fallback);
  EXPECT_EQ(a.valid, b.valid);
}

TEST(QualityMetric, StridedViewsEqualPackedCopy) {
  QualityMetric m;
  const int sizes[][2] = {{640, 480}, {33, 17}, {1, 50}, {50, 1}, {2, 2}, {3, 3}, {4, 5}, {7, 3}};
  for (const auto& s : sizes) {
    const Plane p = test::structured(s[0], s[1], 4.0, 7u);
    const MetricResult packed = m.evaluate(p.view());
    expect_finite(packed);
    for (int ps : {1, 2, 3, 4})
      for (int pad : {0, 5}) {
        SCOPED_TRACE(testing::Message() << s[0] << "x" << s[1] << " ps=" << ps << " pad=" << pad);
        Strided st(p, ps, pad, ps - 1);
        ASSERT_TRUE(st.view.valid());
        expect_same(m.evaluate(st.view), packed);
      }
  }
}

TEST(QualityMetric, CropOfLargerFrameEqualsPackedCopy) {
  const Plane big = test::structured(300, 200, 3.0, 9u);
  const ImageView crop = big.view().crop(17, 23, 151, 99);
  std::vector<std::uint8_t> buf;
  const ImageView packed = pack_copy(crop, buf);
  QualityMetric m;
  expect_same(m.evaluate(crop), m.evaluate(packed));
}

TEST(QualityMetric, RgbUsesLumaForGradientEntropyAndMeanChannelNoise) {
  const Plane r = test::structured(160, 120, 2.0, 11u);
  const Plane g = test::structured(160, 120, 6.0, 12u);
  const Plane b = test::flat_plus_noise(160, 120, 90.0, 9.0, 13u);
  // Interleave into packed RGB and view the channels in place.
  std::vector<std::uint8_t> rgb(160u * 120u * 3u);
  for (std::size_t i = 0; i < r.px.size(); ++i) {
    rgb[3 * i] = r.px[i];
    rgb[3 * i + 1] = g.px[i];
    rgb[3 * i + 2] = b.px[i];
  }
  const ImageView vr(rgb.data(), 160, 120, 480, 3), vg(rgb.data() + 1, 160, 120, 480, 3),
      vb(rgb.data() + 2, 160, 120, 480, 3);
  QualityMetric m;
  const MetricResult res = m.evaluate_rgb(vr, vg, vb);
  expect_finite(res);
  NoiseEstimator ne;
  const double mean_noise =
      (ne.estimate(r.view()).sigma + ne.estimate(g.view()).sigma + ne.estimate(b.view()).sigma) / 3.0;
  EXPECT_DOUBLE_EQ(res.noise, mean_noise);
  const double ref_mean =
      (test::ref_noise(r.view()).sigma + test::ref_noise(g.view()).sigma + test::ref_noise(b.view()).sigma) / 3.0;
  EXPECT_NEAR(res.noise, ref_mean, 1e-12);
  std::vector<std::uint8_t> lbuf;
  const ImageView luma = luma_bt601(r.view(), g.view(), b.view(), lbuf);
  QualityMetric m2;
  const MetricResult lr = m2.evaluate(luma);
  EXPECT_EQ(res.gradient, lr.gradient);
  EXPECT_EQ(res.entropy, lr.entropy);
  EXPECT_EQ(res.mean, lr.mean);
  EXPECT_EQ(res.high_clip_fraction, lr.high_clip_fraction);
  EXPECT_DOUBLE_EQ(res.score, 0.4 * res.gradient + 0.6 * res.entropy - 0.4 * res.noise);
}

TEST(QualityMetric, RgbOfGrayEqualsGray) {
  const Plane p = test::structured(97, 65, 5.0, 21u);
  QualityMetric m;
  const MetricResult gray = m.evaluate(p.view());
  expect_same(m.evaluate_rgb(p.view(), p.view(), p.view()),
              [&] {
                MetricResult r = gray;
                r.noise_samples *= 3;  // three channels' samples are summed
                return r;
              }());
}

TEST(QualityMetric, Bt601LumaWeights) {
  Plane r(1, 1, 255), g(1, 1, 0), b(1, 1, 0);
  std::vector<std::uint8_t> out;
  EXPECT_EQ(luma_bt601(r.view(), g.view(), b.view(), out).at(0, 0), 76);  // 0.299*255 = 76.2
  EXPECT_EQ(luma_bt601(g.view(), r.view(), b.view(), out).at(0, 0), 150);  // 0.587*255 = 149.7
  EXPECT_EQ(luma_bt601(g.view(), b.view(), r.view(), out).at(0, 0), 29);   // 0.114*255 = 29.1
  EXPECT_EQ(luma_bt601(r.view(), r.view(), r.view(), out).at(0, 0), 255);
  Plane small(2, 1);
  EXPECT_FALSE(luma_bt601(r.view(), small.view(), r.view(), out).valid());
}

TEST(QualityMetric, ParametersMoveResultAsFormulaSays) {
  const Plane p = test::structured(200, 150, 6.0, 31u);
  QualityMetric m;
  const MetricResult base = m.evaluate(p.view());
  MetricParams params;

  params = {};
  params.alpha = 0.7;
  params.beta = 0.1;
  m.set_params(params);
  MetricResult r = m.evaluate(p.view());
  EXPECT_NEAR(r.score, 0.7 * base.gradient + 0.3 * base.entropy - 0.1 * base.noise, 1e-12);

  params = {};
  params.k_gradient = 4.0;
  m.set_params(params);
  EXPECT_NEAR(m.evaluate(p.view()).gradient, 2.0 * base.gradient, 1e-12);

  // K_g = 0 (allowed) removes the gradient term, not the frame's validity:
  // found by fuzzing, the frame used to get invalid_score() with valid = true.
  params = {};
  params.k_gradient = 0.0;
  m.set_params(params);
  r = m.evaluate(p.view());
  EXPECT_TRUE(r.valid);
  EXPECT_EQ(r.gradient, 0.0);
  EXPECT_NEAR(r.score, 0.6 * base.entropy - 0.4 * base.noise, 1e-12);

  params = {};
  params.k_entropy = 0.25;
  m.set_params(params);
  EXPECT_NEAR(m.evaluate(p.view()).entropy, 2.0 * base.entropy, 1e-12);

  // Higher gamma removes weak gradients: every cell mean drops or stays 0.
  m.set_params({});
  m.evaluate(p.view());
  const std::vector<double> cells = m.cell_means();
  params = {};
  params.gamma = 0.1;  // cut m2 = 20808: inside the exact-key range
  m.set_params(params);
  m.evaluate(p.view());
  for (std::size_t i = 0; i < cells.size(); ++i) EXPECT_LE(m.cell_means()[i], cells[i]);
  const std::vector<double> ref = test::ref_cells(p.view(), 10, 10, 0.1, 1e3);
  for (std::size_t i = 0; i < cells.size(); ++i) EXPECT_NEAR(m.cell_means()[i], ref[i], 2e-4);

  // Larger percentile keeps more pixels.
  params = {};
  params.percentile = 0.3;
  m.set_params(params);
  r = m.evaluate(p.view());
  EXPECT_GT(r.noise_samples, base.noise_samples);
  EXPECT_NEAR(r.noise, test::ref_noise(p.view(), 0.3).sigma, 1e-12);

  // Narrower unsaturated band: more pixels count as clipped.
  params = {};
  params.tau_low = 100;
  params.tau_high = 150;
  m.set_params(params);
  r = m.evaluate(p.view());
  EXPECT_GT(r.low_clip_fraction, base.low_clip_fraction);
  EXPECT_GT(r.high_clip_fraction, base.high_clip_fraction);
  EXPECT_NEAR(r.noise, test::ref_noise(p.view(), 0.1, 100, 150).sigma, 1e-12);

  // Kinds only change the score.
  for (MetricKind k : {MetricKind::GradientOnly, MetricKind::EntropyOnly, MetricKind::GradientEntropy}) {
    params = {};
    params.kind = k;
    m.set_params(params);
    r = m.evaluate(p.view());
    EXPECT_EQ(r.gradient, base.gradient);
    const double want = k == MetricKind::GradientOnly  ? base.gradient
                        : k == MetricKind::EntropyOnly ? base.entropy
                                                       : 0.4 * base.gradient + 0.6 * base.entropy;
    EXPECT_NEAR(r.score, want, 1e-12);
  }
}

TEST(QualityMetric, InvalidParamsRejected) {
  MetricParams p;
  EXPECT_EQ(p.validate(), "");
  p.gamma = 1.5;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.tau_low = 200;
  p.tau_high = 100;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.grid_rows = 0;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.lambda = std::nan("");
  EXPECT_NE(p.validate(), "");
  QualityMetric m(p);  // invalid set is ignored: defaults stay
  EXPECT_EQ(m.params().lambda, 1e3);
}

TEST(QualityMetric, LutErrorWithinDocumentedBound) {
  QualityMetric m;
  double worst = 0.0;
  for (std::uint32_t m2 = 0; m2 <= detail::kMaxM2; ++m2) {
    const double g = std::sqrt(static_cast<double>(m2)) / kMaxSobelMagnitude;
    worst = std::max(worst, std::abs(m.mapped_gradient_lut(m2) - map_gradient_exact(g, 0.06, 1e3)));
  }
  EXPECT_LT(worst, 1.5e-4);  // bound derived in docs/algorithm.md
  EXPECT_GT(worst, 0.0);     // it is an approximation: the bound is not vacuous
  EXPECT_EQ(m.mapped_gradient_lut(detail::kMaxM2), 1.0);
  EXPECT_EQ(m.mapped_gradient_lut(7490), 0.0);  // sqrt(7490) < 0.06 * 1442.5
  EXPECT_GT(m.mapped_gradient_lut(7491), 0.0);
}

TEST(QualityMetric, MetricKindNames) {
  for (MetricKind k : {MetricKind::NoiseAware, MetricKind::GradientOnly, MetricKind::EntropyOnly,
                       MetricKind::GradientEntropy})
    EXPECT_EQ(metric_kind_from_string(to_string(k)), k);
  EXPECT_FALSE(metric_kind_from_string("nope").has_value());
}

}  // namespace
}  // namespace nae
