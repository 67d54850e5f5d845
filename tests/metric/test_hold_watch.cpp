// Hold-state scene watch (issue 17): the subsampled summary and the decision
// when the full metric must run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "metric/hold_watch.hpp"

namespace nae {
namespace {

TEST(FrameSummary, UnrolledLanesCountEverySampleOnce) {
  // 11 origins per row (not a multiple of the 4 lanes), values cycling through all bins.
  std::vector<std::uint8_t> px(12 * 3);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>((i * 37) % 256);
  const FrameSummary s = summarize(ImageView(px.data(), 12, 3, 12), 1);
  ASSERT_EQ(s.samples, 33u);
  double sum = 0.0, total = 0.0;
  std::array<double, kSummaryBins> want{};
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 11; ++x) {
      const int v = px[static_cast<std::size_t>(y) * 12 + x];
      sum += v;
      want[v >> 4] += 1.0 / 33.0;
    }
  EXPECT_DOUBLE_EQ(s.mean, sum / 33.0);
  for (int b = 0; b < kSummaryBins; ++b) {
    EXPECT_NEAR(s.histogram[b], want[b], 1e-12) << b;
    total += s.histogram[b];
  }
  EXPECT_NEAR(total, 1.0, 1e-12);
}

// A textured frame (ramp + seeded noise), brightness scaled by `gain`.
std::vector<std::uint8_t> frame(int w, int h, double gain, unsigned seed, double noise = 2.0) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double v = gain * (40.0 + 60.0 * ((x / 8 + y / 8) % 2) + 0.05 * x) + n(rng);
      px[static_cast<std::size_t>(y) * w + x] =
          static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v + 0.5));
    }
  return px;
}

FrameSummary summary_of(const std::vector<std::uint8_t>& px, int w, int h) {
  return summarize(ImageView(px.data(), w, h, w), summary_step(w, h));
}

TEST(FrameSummary, StepSamplesAboutTheTargetCount) {
  EXPECT_EQ(summary_step(1920, 1080), 11);
  EXPECT_EQ(summary_step(3840, 2160), 22);
  EXPECT_EQ(summary_step(640, 480), 4);
  EXPECT_EQ(summary_step(160, 120), 1);
  EXPECT_EQ(summary_step(0, 0), 1);
}

TEST(FrameSummary, MeanHistogramAndDetailOfTheSampledPixels) {
  // 4x2 view, step 2: origins (0,0), (2,0); the last column is only a neighbour.
  const std::uint8_t px[] = {10, 30, 50, 20, 99, 99, 99, 99};
  const FrameSummary s = summarize(ImageView(px, 4, 2, 4), 2);
  EXPECT_EQ(s.samples, 2u);
  EXPECT_EQ(s.step, 2);
  EXPECT_DOUBLE_EQ(s.mean, 30.0);            // (10 + 50) / 2
  EXPECT_DOUBLE_EQ(s.detail, 25.0);          // (|30-10| + |20-50|) / 2
  EXPECT_DOUBLE_EQ(s.histogram[0], 0.5);     // 10
  EXPECT_DOUBLE_EQ(s.histogram[3], 0.5);     // 50 >> 4 = 3
}

TEST(FrameSummary, StridedViewReadsOnlyItsComponent) {
  // Pixel stride 2 (YUY2-like): the odd bytes must never be read as samples.
  const std::uint8_t px[] = {100, 7, 100, 7, 100, 7, 100, 7};
  const FrameSummary s = summarize(ImageView(px, 4, 1, 8, 2), 1);
  EXPECT_EQ(s.samples, 3u);
  EXPECT_DOUBLE_EQ(s.mean, 100.0);
  EXPECT_DOUBLE_EQ(s.detail, 0.0);
}

TEST(FrameSummary, InvalidViewGivesStepZero) {
  EXPECT_EQ(summarize(ImageView(), 4).step, 0);
  const std::uint8_t one = 5;
  const FrameSummary s = summarize(ImageView(&one, 1, 1, 1), 3);
  EXPECT_EQ(s.samples, 1u);
  EXPECT_DOUBLE_EQ(s.mean, 5.0);
}

HoldWatchParams params(unsigned interval) {
  HoldWatchParams p;
  p.full_interval = interval;
  p.warmup_frames = 10;
  p.reference_frames = 8;
  p.calm_frames = 3;
  return p;
}

TEST(HoldWatch, FullMetricOnEveryFrameOfTheWarmupThenEveryNth) {
  const int w = 320, h = 240;
  HoldWatch watch(params(8));
  std::vector<bool> full;
  for (unsigned k = 0; k < 10 + 32; ++k) full.push_back(watch.observe(summary_of(frame(w, h, 1.0, k), w, h)));
  for (unsigned k = 0; k < 10; ++k) EXPECT_TRUE(full[k]) << k;
  unsigned fulls = 0;
  for (unsigned k = 10; k < full.size(); ++k) fulls += full[k] ? 1 : 0;
  EXPECT_EQ(fulls, 4u);  // 32 steady frames, one in 8
  EXPECT_TRUE(full.back());
  EXPECT_FALSE(watch.moved());
}

TEST(HoldWatch, ALongerIntervalSetDuringTheHoldKeepsItsState) {
  const int w = 320, h = 240;
  HoldWatch watch(params(8));
  for (unsigned k = 0; k < 10; ++k) watch.observe(summary_of(frame(w, h, 1.0, k), w, h));  // warm-up
  ASSERT_TRUE(watch.has_reference());
  watch.set_full_interval(16);
  watch.set_full_interval(0);  // ignored
  EXPECT_EQ(watch.params().full_interval, 16u);
  EXPECT_TRUE(watch.has_reference()) << "the reference of the hold is kept";
  unsigned fulls = 0;
  for (unsigned k = 10; k < 10 + 64; ++k) fulls += watch.observe(summary_of(frame(w, h, 1.0, k), w, h)) ? 1 : 0;
  EXPECT_EQ(fulls, 4u);  // 64 steady frames, one in 16
}

TEST(AutoHoldInterval, SpreadsTheMetricsCostOverTheBudgetWithinItsBounds) {
  EXPECT_EQ(auto_hold_interval(50.0), kAutoHoldIntervalMin);  // fast: as the old fixed default
  EXPECT_EQ(auto_hold_interval(kAutoHoldBudgetUs * kAutoHoldIntervalMin), kAutoHoldIntervalMin);
  EXPECT_EQ(auto_hold_interval(kAutoHoldBudgetUs * kAutoHoldIntervalMin + 1.0), kAutoHoldIntervalMin + 1);
  EXPECT_EQ(auto_hold_interval(2800.0, 200.0), 14u);    // the AVX2 proxy's 1080p metric
  EXPECT_EQ(auto_hold_interval(2801.0, 200.0), 15u);    // ceil: never over the budget
  EXPECT_EQ(auto_hold_interval(1e6), kAutoHoldIntervalMax);
  EXPECT_EQ(auto_hold_interval(1e300), kAutoHoldIntervalMax);
  for (double bad : {0.0, -5.0, std::nan(""), std::numeric_limits<double>::infinity()})
    EXPECT_EQ(auto_hold_interval(bad), kAutoHoldIntervalMin) << bad;
  EXPECT_EQ(auto_hold_interval(5000.0, 0.0), kAutoHoldIntervalMin);
  // Monotonic in the cost.
  unsigned prev = 0;
  for (double us = 0.0; us < 20000.0; us += 37.0) {
    const unsigned n = auto_hold_interval(us);
    EXPECT_GE(n, prev);
    prev = n;
  }
}

TEST(MetricCost, MedianOfTheRecentFramesOfOneSize) {
  MetricCost c;
  EXPECT_TRUE(std::isnan(c.median_us()));
  c.add(100.0, 64, 48);
  EXPECT_EQ(c.median_us(), 100.0);
  c.add(300.0, 64, 48);
  EXPECT_EQ(c.median_us(), 200.0);  // even count: mean of the middle two
  c.add(5000.0, 64, 48);            // one preempted frame does not move it far
  EXPECT_EQ(c.median_us(), 300.0);
  c.add(std::nan(""), 64, 48);
  c.add(-1.0, 64, 48);
  EXPECT_EQ(c.samples(), 3u);
  // Only the last kMetricCostSamples count.
  for (unsigned k = 0; k < MetricCost::kMetricCostSamples; ++k) c.add(40.0 + k, 64, 48);
  EXPECT_EQ(c.samples(), MetricCost::kMetricCostSamples);
  EXPECT_EQ(c.median_us(), 47.0);
  // A new frame size starts over.
  c.add(900.0, 1920, 1080);
  EXPECT_EQ(c.samples(), 1u);
  EXPECT_EQ(c.median_us(), 900.0);
}

TEST(HoldWatch, IntervalOneIsEveryFrame) {
  const int w = 64, h = 48;
  HoldWatch watch(params(1));
  for (unsigned k = 0; k < 40; ++k) EXPECT_TRUE(watch.observe(summary_of(frame(w, h, 1.0, k), w, h)));
}

TEST(HoldWatch, BrightnessStepBringsTheFullMetricBackOnTheFirstChangedFrame) {
  const int w = 320, h = 240;
  for (double gain : {2.0, 0.25, 1.1}) {
    HoldWatch watch(params(8));
    for (unsigned k = 0; k < 30; ++k) watch.observe(summary_of(frame(w, h, 1.0, k), w, h));
    // Every changed frame is measured in full while the change lasts.
    for (unsigned k = 0; k < 10; ++k) {
      EXPECT_TRUE(watch.observe(summary_of(frame(w, h, gain, 100 + k), w, h))) << gain << " " << k;
      EXPECT_TRUE(watch.moved()) << gain;
    }
  }
}

TEST(HoldWatch, ChangeThatRevertsCalmsDownAgain) {
  const int w = 320, h = 240;
  HoldWatch watch(params(8));
  for (unsigned k = 0; k < 30; ++k) watch.observe(summary_of(frame(w, h, 1.0, k), w, h));
  EXPECT_TRUE(watch.observe(summary_of(frame(w, h, 3.0, 50), w, h)));
  // Back to the reference scene: calm_frames full frames, then summaries again.
  for (unsigned k = 0; k < 3; ++k) EXPECT_TRUE(watch.observe(summary_of(frame(w, h, 1.0, 60 + k), w, h)));
  EXPECT_FALSE(watch.observe(summary_of(frame(w, h, 1.0, 70), w, h)));
}

TEST(HoldWatch, LastingChangeWithoutRestartBecomesTheReference) {
  const int w = 320, h = 240;
  HoldWatchParams p = params(8);
  p.rebase_frames = 5;
  HoldWatch watch(p);
  for (unsigned k = 0; k < 30; ++k) watch.observe(summary_of(frame(w, h, 1.0, k), w, h));
  const double before = watch.reference().mean;
  unsigned summary_only = 0;
  for (unsigned k = 0; k < 60; ++k)
    summary_only += watch.observe(summary_of(frame(w, h, 1.3, 200 + k), w, h)) ? 0 : 1;
  EXPECT_TRUE(watch.has_reference());
  EXPECT_GT(watch.reference().mean, before + 10.0);
  EXPECT_GT(summary_only, 30u);  // cheap again after the rebase
}

TEST(HoldWatch, SensorNoiseAloneIsNoChangeEvenOnTinyFrames) {
  // 40x30 at step 1: 1170 samples, noisy histograms; the thresholds follow the
  // reference frames' own spread, so noise never counts as a change.
  const int w = 40, h = 30;
  HoldWatch watch(params(8));
  unsigned moved = 0;
  for (unsigned k = 0; k < 300; ++k) {
    watch.observe(summary_of(frame(w, h, 1.0, k, 6.0), w, h));
    moved += watch.moved() ? 1 : 0;
  }
  EXPECT_EQ(moved, 0u);
}

TEST(HoldWatch, ResetStartsANewHold) {
  const int w = 64, h = 48;
  HoldWatch watch(params(8));
  for (unsigned k = 0; k < 30; ++k) watch.observe(summary_of(frame(w, h, 1.0, k), w, h));
  watch.reset();
  EXPECT_FALSE(watch.has_reference());
  EXPECT_TRUE(watch.observe(summary_of(frame(w, h, 1.0, 99), w, h)));
}

TEST(HoldWatch, InvalidParamsAreIgnored) {
  HoldWatch watch(params(8));
  HoldWatchParams bad = params(0);
  EXPECT_FALSE(bad.validate().empty());
  watch.set_params(bad);
  EXPECT_EQ(watch.params().full_interval, 8u);
  bad = params(8);
  bad.mean_floor = -1.0;
  EXPECT_FALSE(bad.validate().empty());
}

}  // namespace
}  // namespace nae
