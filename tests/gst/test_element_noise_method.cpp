// noiseawareae noise-method property: default, round trip, and the posted
// noise of a frame equals QualityMetric's with the same MetricParams::noise_method.
#include <gst/check/gstharness.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "metric/quality_metric.hpp"
#include "test_element_util.h"

namespace {

constexpr int kWidth = 160;
constexpr int kHeight = 120;

// Smooth shading, a bright block and deterministic pseudo-noise (+-12 codes):
// textured enough that the masked and PCA estimates differ.
int textured(int x, int y) {
  const std::uint32_t hsh = (static_cast<std::uint32_t>(x) * 73856093u) ^ (static_cast<std::uint32_t>(y) * 19349663u);
  const int noise = static_cast<int>((hsh * 2654435761u) >> 27) - 16;  // -16..15
  int v = 100 + static_cast<int>(50.0 * std::sin(x * 0.08) * std::cos(y * 0.06)) + (noise * 3) / 4;
  if (x > 50 && x < 90 && y > 30) v += 60;
  return std::max(20, std::min(230, v));
}

std::vector<std::uint8_t> plane_of(int (*pattern)(int, int)) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(kWidth) * kHeight);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) px[static_cast<std::size_t>(y * kWidth + x)] = static_cast<std::uint8_t>(pattern(x, y));
  return px;
}

std::string noise_method_nick(GstElement* e) { return nae_test::enum_nick(e, "noise-method"); }

// Pushes one frame through noiseawareae (analyze mode) and returns its message fields.
struct Posted {
  double noise = -1.0, gradient = -1.0, entropy = -1.0, score = 0.0;
};

Posted run_frame(const char* method, GstVideoFormat format, const char* caps) {
  Posted out;
  GstHarness* h = gst_harness_new("noiseawareae");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_set_src_caps_str(h, caps);
  nae_test::set_props(h->element, "mode=analyze interval=0");
  gst_util_set_object_arg(G_OBJECT(h->element), "noise-method", method);
  EXPECT_EQ(noise_method_nick(h->element), method);
  GstBuffer* b = nae_test::make_frame(format, kWidth, kHeight, textured);
  GST_BUFFER_PTS(b) = 0;
  GST_BUFFER_DURATION(b) = 10 * GST_MSECOND;
  EXPECT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
  gst_buffer_unref(gst_harness_pull(h));
  nae_test::Collected c;
  nae_test::drain_bus(bus, &c);
  const auto msgs = c.named("noiseawareae");
  EXPECT_EQ(msgs.size(), 1u);
  if (!msgs.empty()) {
    EXPECT_TRUE(nae_test::has_double(msgs[0], "noise", &out.noise));
    EXPECT_TRUE(nae_test::has_double(msgs[0], "gradient", &out.gradient));
    EXPECT_TRUE(nae_test::has_double(msgs[0], "entropy", &out.entropy));
    EXPECT_TRUE(nae_test::has_double(msgs[0], "score", &out.score));
  }
  EXPECT_TRUE(c.warnings.empty()) << (c.warnings.empty() ? "" : c.warnings[0]);
  gst_harness_teardown(h);
  gst_object_unref(bus);
  return out;
}

TEST(ElementNoiseMethod, DefaultIsMaskedAndPropertyRoundTrips) {
  nae_test::init_gstreamer();
  ASSERT_TRUE(nae_test::plugin_available()) << "noiseawareae not found: is GST_PLUGIN_PATH set?";
  GstElement* e = gst_element_factory_make("noiseawareae", nullptr);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(noise_method_nick(e), "masked");
  gst_util_set_object_arg(G_OBJECT(e), "noise-method", "pca");
  EXPECT_EQ(noise_method_nick(e), "pca");
  g_object_set(e, "noise-method", static_cast<gint>(nae::NoiseMethod::Masked), nullptr);
  EXPECT_EQ(noise_method_nick(e), "masked");
  gst_object_unref(e);
}

TEST(ElementNoiseMethod, PostedNoiseEqualsTheMetricsWithThatMethod) {
  nae_test::init_gstreamer();
  ASSERT_TRUE(nae_test::plugin_available());
  const std::vector<std::uint8_t> px = plane_of(textured);
  const nae::ImageView view(px.data(), kWidth, kHeight, kWidth, 1);
  const char* caps = "video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1";
  nae::MetricResult want[2];
  Posted got[2];
  const char* nicks[2] = {"masked", "pca"};
  for (int i = 0; i < 2; ++i) {
    SCOPED_TRACE(nicks[i]);
    nae::MetricParams mp;
    mp.noise_method = *nae::noise_method_from_string(nicks[i]);
    want[i] = nae::QualityMetric(mp).evaluate(view);
    ASSERT_FALSE(want[i].noise_fallback);
    got[i] = run_frame(nicks[i], GST_VIDEO_FORMAT_GRAY8, caps);
    EXPECT_DOUBLE_EQ(got[i].noise, want[i].noise);
    EXPECT_DOUBLE_EQ(got[i].gradient, want[i].gradient);
    EXPECT_DOUBLE_EQ(got[i].score, want[i].score);
    EXPECT_TRUE(std::isfinite(got[i].noise));
  }
  // The two estimators read this texture differently; the other terms do not move.
  EXPECT_GT(std::fabs(got[1].noise - got[0].noise), 0.05);
  EXPECT_DOUBLE_EQ(got[1].gradient, got[0].gradient);
  EXPECT_DOUBLE_EQ(got[1].entropy, got[0].entropy);
}

TEST(ElementNoiseMethod, ChangingItWhilePlayingTakesEffectOnTheNextFrame) {
  nae_test::init_gstreamer();
  ASSERT_TRUE(nae_test::plugin_available());
  const std::vector<std::uint8_t> px = plane_of(textured);
  const nae::ImageView view(px.data(), kWidth, kHeight, kWidth, 1);
  nae::MetricParams mp;
  const double masked = nae::QualityMetric(mp).evaluate(view).noise;
  mp.noise_method = nae::NoiseMethod::Pca;
  const double pca = nae::QualityMetric(mp).evaluate(view).noise;
  ASSERT_NE(masked, pca);

  GstHarness* h = gst_harness_new("noiseawareae");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_set_src_caps_str(h, "video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1");
  nae_test::set_props(h->element, "mode=analyze interval=0");
  std::vector<double> noise;
  for (const char* method : {"masked", "pca", "masked"}) {
    gst_util_set_object_arg(G_OBJECT(h->element), "noise-method", method);
    GstBuffer* b = nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, kWidth, kHeight, textured);
    GST_BUFFER_PTS(b) = static_cast<GstClockTime>(noise.size()) * 10 * GST_MSECOND;
    GST_BUFFER_DURATION(b) = 10 * GST_MSECOND;
    ASSERT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
    gst_buffer_unref(gst_harness_pull(h));
    nae_test::Collected c;
    nae_test::drain_bus(bus, &c);
    const auto msgs = c.named("noiseawareae");
    ASSERT_EQ(msgs.size(), 1u) << method;
    double n = -1.0;
    ASSERT_TRUE(nae_test::has_double(msgs[0], "noise", &n));
    noise.push_back(n);
  }
  EXPECT_DOUBLE_EQ(noise[0], masked);
  EXPECT_DOUBLE_EQ(noise[1], pca);
  EXPECT_DOUBLE_EQ(noise[2], masked);
  gst_harness_teardown(h);
  gst_object_unref(bus);
}

TEST(ElementNoiseMethod, RgbFrameUsesThePerChannelPcaEstimate) {
  nae_test::init_gstreamer();
  ASSERT_TRUE(nae_test::plugin_available());
  // make_frame writes the pattern into each of R, G and B.
  const std::vector<std::uint8_t> px = plane_of(textured);
  const nae::ImageView view(px.data(), kWidth, kHeight, kWidth, 1);
  nae::MetricParams mp;
  mp.noise_method = nae::NoiseMethod::Pca;
  const nae::MetricResult want = nae::QualityMetric(mp).evaluate_rgb(view, view, view);
  const Posted got =
      run_frame("pca", GST_VIDEO_FORMAT_RGB, "video/x-raw,format=RGB,width=160,height=120,framerate=30/1");
  EXPECT_DOUBLE_EQ(got.noise, want.noise);
  EXPECT_DOUBLE_EQ(got.score, want.score);
}

}  // namespace
