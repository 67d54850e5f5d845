// MetricKind's baseline kinds (issue 8): QualityMetric dispatches to the baseline
// code, so its score/valid equal evaluate_baseline() and the other fields equal the
// noise-aware kind's; names round-trip; bad baseline params are rejected.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "image/image_ops.hpp"
#include "metric/baseline_metrics.hpp"
#include "metric/quality_metric.hpp"
#include "metric_reference.hpp"

namespace nae {
namespace {

using test::Plane;

const MetricKind kBaselineKinds[] = {MetricKind::Mean, MetricKind::Shim2014, MetricKind::Zhang2017,
                                     MetricKind::Kim2018};

std::vector<Plane> planes() {
  std::vector<Plane> v;
  v.push_back(test::structured(97, 71, 3.0, 1));
  v.push_back(test::structured(160, 120, 12.0, 2));
  v.push_back(test::flat_plus_noise(64, 48, 128.0, 5.0, 3));
  v.push_back(Plane(40, 30, 77));   // flat: no gradient information
  v.push_back(Plane(40, 30, 255));  // saturated
  v.push_back(Plane(2, 2, 100));    // no interior
  return v;
}

TEST(MetricDispatch, NamesRoundTripAndMapToTheBaselines) {
  for (MetricKind k : all_metric_kinds()) {
    const auto back = metric_kind_from_string(to_string(k));
    ASSERT_TRUE(back.has_value()) << to_string(k);
    EXPECT_EQ(*back, k);
  }
  EXPECT_EQ(all_metric_kinds().size(), 9u);
  for (MetricKind k : kBaselineKinds) {
    const auto b = baseline_kind_of(k);
    ASSERT_TRUE(b.has_value());
    EXPECT_STREQ(to_string(*b), to_string(k));  // one name set for both enums
  }
  EXPECT_FALSE(baseline_kind_of(MetricKind::NoiseAware).has_value());
  EXPECT_FALSE(baseline_kind_of(MetricKind::NoiseAwareRobust).has_value());
  EXPECT_EQ(metric_kind_from_string("zhang"), MetricKind::Zhang2017);
  EXPECT_FALSE(metric_kind_from_string("zhang2018").has_value());
}

TEST(MetricDispatch, ScoreAndValidAreTheBaselineOnesOtherFieldsTheNoiseAwareOnes) {
  QualityMetric na;
  for (MetricKind k : kBaselineKinds) {
    SCOPED_TRACE(to_string(k));
    MetricParams mp;
    mp.kind = k;
    QualityMetric m(mp);
    BaselineScratch scratch;
    for (const Plane& p : planes()) {
      SCOPED_TRACE(p.w);
      const MetricResult r = m.evaluate(p.view());
      const BaselineResult b = evaluate_baseline(*baseline_kind_of(k), p.view(), {}, scratch);
      EXPECT_EQ(r.score, b.score);
      EXPECT_EQ(r.valid, b.valid);
      const MetricResult ref = na.evaluate(p.view());
      EXPECT_EQ(r.gradient, ref.gradient);
      EXPECT_EQ(r.entropy, ref.entropy);
      EXPECT_EQ(r.noise, ref.noise);
      EXPECT_EQ(r.mean, ref.mean);
      EXPECT_EQ(r.high_clip_fraction, ref.high_clip_fraction);
      for (double v : {r.score, r.gradient, r.entropy, r.noise, r.mean, r.low_clip_fraction})
        EXPECT_TRUE(std::isfinite(v));
      if (!r.valid) {
        EXPECT_EQ(r.score, m.invalid_score());
      }
    }
    EXPECT_EQ(m.invalid_score(), baseline_invalid_score(*baseline_kind_of(k), {}));
    // An invalid view: the baseline's invalid score, not the noise-aware one.
    const MetricResult none = m.evaluate(ImageView());
    EXPECT_FALSE(none.valid);
    EXPECT_EQ(none.score, baseline_invalid_score(*baseline_kind_of(k), {}));
  }
}

TEST(MetricDispatch, ColourFramesScoreTheirLuma) {
  const Plane r = test::structured(80, 60, 4.0, 7), g = test::structured(80, 60, 4.0, 8),
              b = test::structured(80, 60, 4.0, 9);
  std::vector<std::uint8_t> buf;
  const ImageView luma = luma_bt601(r.view(), g.view(), b.view(), buf);
  for (MetricKind k : kBaselineKinds) {
    SCOPED_TRACE(to_string(k));
    MetricParams mp;
    mp.kind = k;
    QualityMetric m(mp);
    BaselineScratch scratch;
    const MetricResult res = m.evaluate_rgb(r.view(), g.view(), b.view());
    EXPECT_EQ(res.score, evaluate_baseline(*baseline_kind_of(k), luma, {}, scratch).score);
  }
}

TEST(MetricDispatch, BaselineParamsAreUsedAndValidated) {
  MetricParams mp;
  mp.kind = MetricKind::Zhang2017;
  mp.baseline.zhang_pivot = 0.3;
  QualityMetric m(mp);
  const Plane p = test::structured(97, 71, 3.0, 1);
  BaselineScratch scratch;
  BaselineParams bp;
  bp.zhang_pivot = 0.3;
  const double with = evaluate_baseline(BaselineKind::Zhang2017, p.view(), bp, scratch).score;
  const double without = evaluate_baseline(BaselineKind::Zhang2017, p.view(), {}, scratch).score;
  ASSERT_NE(with, without);  // the parameter matters on this plane
  EXPECT_EQ(m.evaluate(p.view()).score, with);

  MetricParams bad;
  bad.baseline.zhang_order = 0;
  EXPECT_NE(bad.validate().find("baseline"), std::string::npos);
}

TEST(MetricDispatch, CopiesGetTheirOwnScratch) {
  MetricParams mp;
  mp.kind = MetricKind::Kim2018;
  QualityMetric a(mp);
  const Plane p = test::structured(97, 71, 3.0, 4);
  const double first = a.evaluate(p.view()).score;
  QualityMetric b = a;
  EXPECT_EQ(b.evaluate(p.view()).score, first);
  EXPECT_EQ(a.evaluate(p.view()).score, first);
}

}  // namespace
}  // namespace nae
