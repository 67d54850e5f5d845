// Limited-range luma (Y 16..235) scored through expand_limited_range() gives
// the decisions and, within quantisation, the scores of the same scene
// delivered in full range (issue 16).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "image/image_ops.hpp"
#include "metric/quality_metric.hpp"
#include "metric_reference.hpp"

namespace nae {
namespace {

using test::Plane;

// What a camera with a studio-swing output writes for a full-range value.
Plane to_limited(const Plane& full) {
  Plane out(full.w, full.h);
  for (std::size_t i = 0; i < full.px.size(); ++i)
    out.px[i] = test::clip8(16.0 + full.px[i] * 219.0 / 255.0);
  return out;
}

// A photo-like plane with crushed blacks and blown whites in two bands.
Plane scene_with_clipping(unsigned seed) {
  Plane p = test::structured(320, 240, 2.5, seed);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      if (y < 8) p.at(x, y) = 0;
      if (y >= 232) p.at(x, y) = 255;
    }
  return p;
}

TEST(LimitedRange, EndpointsAndMonotone) {
  std::vector<std::uint8_t> in(256), out;
  for (int v = 0; v < 256; ++v) in[static_cast<std::size_t>(v)] = static_cast<std::uint8_t>(v);
  const ImageView e = expand_limited_range(ImageView(in.data(), 256, 1, 256), out);
  ASSERT_TRUE(e.valid());
  EXPECT_EQ(e.at(16, 0), 0);
  EXPECT_EQ(e.at(235, 0), 255);
  EXPECT_EQ(e.at(0, 0), 0);     // sub-black clips
  EXPECT_EQ(e.at(255, 0), 255); // super-white clips
  EXPECT_EQ(e.at(126, 0), 128); // (126 - 16) * 255 / 219 = 128.08
  for (int v = 0; v < 256; ++v)  // exactly the rounded value
    EXPECT_EQ(e.at(v, 0), std::clamp(std::lround((v - 16) * 255.0 / 219.0), 0L, 255L)) << v;
  EXPECT_FALSE(expand_limited_range(ImageView(), out).valid());
}

// The unrounded one-value form (means) rounds to what the plane stretch writes.
TEST(LimitedRange, OneValueStretchMatchesThePlaneStretch) {
  std::vector<std::uint8_t> in(256), out;
  for (int v = 0; v < 256; ++v) in[static_cast<std::size_t>(v)] = static_cast<std::uint8_t>(v);
  const ImageView e = expand_limited_range(ImageView(in.data(), 256, 1, 256), out);
  for (int v = 0; v < 256; ++v) EXPECT_EQ(std::lround(limited_to_full_range(v)), e.at(v, 0)) << v;
  EXPECT_DOUBLE_EQ(limited_to_full_range(125.5), (125.5 - 16.0) * 255.0 / 219.0);
}

TEST(LimitedRange, StridedInputEqualsPacked) {
  const Plane p = test::structured(37, 11, 4.0, 3u);
  std::vector<std::uint8_t> wide(static_cast<std::size_t>(80) * 11, 99), a, b;
  for (int y = 0; y < 11; ++y)
    for (int x = 0; x < 37; ++x) wide[static_cast<std::size_t>(y) * 80 + 2 * x] = p.at(x, y);
  const ImageView pa = expand_limited_range(p.view(), a);
  const ImageView pb = expand_limited_range(ImageView(wide.data(), 37, 11, 80, 2), b);
  ASSERT_TRUE(pa.valid() && pb.valid());
  EXPECT_EQ(a, b);
}

// Tolerances: the limited range has 220 levels for 256, so each value moves by
// at most one code there and back.  A 220-level signal carries less entropy:
// about log2(256/220) = 0.22 bits for a smooth histogram, 0.027 in L_entropy
// (K_e = 1/8); 0.04 is allowed for histograms with spikes (the clipped bands).
// That is information the camera did not deliver, so it is not corrected.
TEST(LimitedRange, SameSceneSameDecisionsAndCloseScores) {
  QualityMetric metric;
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    SCOPED_TRACE(seed);
    const Plane full = scene_with_clipping(seed);
    const Plane limited = to_limited(full);
    std::vector<std::uint8_t> buf;
    const MetricResult f = metric.evaluate(full.view());
    const MetricResult l = metric.evaluate(expand_limited_range(limited.view(), buf));
    EXPECT_EQ(f.valid, l.valid);
    EXPECT_EQ(f.noise_fallback, l.noise_fallback);
    EXPECT_FALSE(f.noise_fallback);
    EXPECT_NEAR(l.low_clip_fraction, f.low_clip_fraction, 1e-3);
    EXPECT_NEAR(l.high_clip_fraction, f.high_clip_fraction, 1e-3);
    EXPECT_NEAR(l.mean, f.mean, 0.5);
    EXPECT_NEAR(l.entropy, f.entropy, 0.04);
    EXPECT_LT(l.entropy, f.entropy);
    EXPECT_NEAR(l.noise, f.noise, 0.1 * f.noise);
    EXPECT_NEAR(l.score, f.score, 0.05 * std::max(1.0, std::abs(f.score)));

    // Scored raw, the same frame calls its clipped black and white unsaturated.
    const MetricResult raw = metric.evaluate(limited.view());
    EXPECT_LT(raw.low_clip_fraction + raw.high_clip_fraction,
              0.5 * (f.low_clip_fraction + f.high_clip_fraction));
  }
}

}  // namespace
}  // namespace nae
