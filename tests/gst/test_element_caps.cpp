// noiseawareae: negotiation, zero-copy passthrough, the plane each format is
// read from, ROI/downscale, tiny frames and caps changes (GstHarness, real plugin).
#include <gst/check/gstharness.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <cmath>
#include <cstring>
#include <string>

#include "test_element_util.h"

namespace {

using nae_test::Collected;

class Element : public ::testing::Test {
 protected:
  void SetUp() override {
    nae_test::init_gstreamer();
    ASSERT_TRUE(nae_test::plugin_available()) << "noiseawareae not found: is GST_PLUGIN_PATH set?";
  }
};

// A harness on noiseawareae mode=analyze with a bus attached.
struct Harness {
  GstHarness* h;
  GstBus* bus;
  explicit Harness(const char* props = "mode=analyze interval=0") {
    h = gst_harness_new("noiseawareae");
    nae_test::set_props(h->element, props);
    bus = gst_bus_new();
    gst_element_set_bus(h->element, bus);
  }
  ~Harness() {
    gst_harness_teardown(h);
    gst_object_unref(bus);
  }
  GstElement* element() const { return GST_ELEMENT(gst_object_ref(h->element)); }
  void caps(const char* format, int w, int h_, int fps = 30, const char* extra = "") {
    gchar* c = g_strdup_printf("video/x-raw,format=%s,width=%d,height=%d,framerate=%d/1%s", format, w,
                               h_, fps, extra);
    gst_harness_set_src_caps_str(h, c);
    g_free(c);
  }
  Collected collect() {
    Collected c;
    nae_test::drain_bus(bus, &c);
    return c;
  }
};

int ramp(int x, int y) { return 20 + (x * 3 + y * 2) % 200; }

double expected_mean(int w, int h, int x0 = 0, int y0 = 0, int step = 1, bool limited = false) {
  double sum = 0.0;
  int n = 0;
  for (int y = y0; y < h; y += step)
    for (int x = x0; x < w; x += step) {
      sum += limited ? nae_test::stretched_luma(ramp(x, y)) : ramp(x, y);
      ++n;
    }
  return sum / n;
}

const char* kFormats[] = {"GRAY8", "GRAY16_LE", "NV12", "NV21", "I420", "YV12", "Y42B", "Y444",
                          "YUY2",  "UYVY",      "RGB",  "BGR",  "RGBx", "BGRx", "xRGB", "xBGR"};

TEST_F(Element, NegotiatesEveryListedFormatAndReadsTheRightPlane) {
  for (const char* format : kFormats) {
    SCOPED_TRACE(format);
    Harness hx;
    hx.caps(format, 64, 48);
    GstBuffer* in = nae_test::make_frame(gst_video_format_from_string(format), 64, 48, ramp);
    GST_BUFFER_PTS(in) = 0;
    GST_BUFFER_DURATION(in) = GST_SECOND / 30;
    ASSERT_EQ(gst_harness_push(hx.h, in), GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(hx.h);
    ASSERT_NE(out, nullptr);
    gst_buffer_unref(out);
    Collected c = hx.collect();
    auto msgs = c.named("noiseawareae");
    ASSERT_EQ(msgs.size(), 1u);
    double mean = -1.0;
    ASSERT_TRUE(nae_test::has_double(msgs[0], "mean", &mean));
    // Chroma and padding hold 233, the low byte of GRAY16 0xAB: only the
    // right samples give the ramp's mean.  RGB: R = G = B, so luma = value.
    // YUV caps without colorimetry are limited range (GStreamer's default).
    const bool yuv = nae_test::is_yuv_format(format);
    EXPECT_NEAR(mean, expected_mean(64, 48, 0, 0, 1, yuv), 0.01);
    EXPECT_TRUE(c.warnings.empty()) << c.warnings[0];
  }
}

// The same Y samples mean other light in limited and full range: 16 is black in
// one and dark grey in the other.  The caps decide (the clip fractions, thresholds
// and noise unit follow the stretched codes: tests/metric/test_limited_range.cpp).
TEST_F(Element, LimitedRangeLumaIsScoredAsFullRangeCodes) {
  for (const char* format : {"I420", "NV12", "YUY2"}) {
    for (bool limited : {true, false}) {
      SCOPED_TRACE(std::string(format) + (limited ? " limited" : " full"));
      Harness hx;
      hx.caps(format, 64, 48, 30, limited ? ",colorimetry=bt601" : ",colorimetry=1:4:0:0");
      // A ramp with a band at code 16 (limited-range black) in the top 12 rows.
      auto band = [](int x, int y) { return y < 12 ? 16 : ramp(x, y); };
      GstBuffer* in = nae_test::make_frame(gst_video_format_from_string(format), 64, 48, band);
      GST_BUFFER_PTS(in) = 0;
      GST_BUFFER_DURATION(in) = GST_SECOND / 30;
      ASSERT_EQ(gst_harness_push(hx.h, in), GST_FLOW_OK);
      gst_buffer_unref(gst_harness_pull(hx.h));
      Collected c = hx.collect();
      auto msgs = c.named("noiseawareae");
      ASSERT_EQ(msgs.size(), 1u);
      double mean = -1.0;
      ASSERT_TRUE(nae_test::has_double(msgs[0], "mean", &mean));
      double want = 0.0;
      for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 64; ++x) want += limited ? nae_test::stretched_luma(band(x, y)) : band(x, y);
      want /= 64.0 * 48.0;
      // Limited: the band reads 0 (black, below tau_low); full: 16 (dark grey).
      EXPECT_NEAR(mean, want, 0.01);
      EXPECT_TRUE(c.warnings.empty()) << c.warnings[0];
    }
  }
}

TEST_F(Element, RefusesUnlistedFormats) {
  for (const char* format : {"RGBA", "ARGB", "I420_10LE", "GRAY16_BE", "NV16"}) {
    SCOPED_TRACE(format);
    Harness hx;
    GstElement* e = hx.element();
    GstPad* sink = gst_element_get_static_pad(e, "sink");
    gchar* s = g_strdup_printf("video/x-raw,format=%s,width=64,height=48,framerate=30/1", format);
    GstCaps* caps = gst_caps_from_string(s);
    g_free(s);
    EXPECT_FALSE(gst_pad_query_accept_caps(sink, caps));
    gst_caps_unref(caps);
    gst_object_unref(sink);
    gst_object_unref(e);
  }
  // Not raw video at all.
  Harness hx;
  GstElement* e = hx.element();
  GstPad* sink = gst_element_get_static_pad(e, "sink");
  GstCaps* bayer = gst_caps_from_string("video/x-bayer,format=rggb,width=64,height=48");
  EXPECT_FALSE(gst_pad_query_accept_caps(sink, bayer));
  gst_caps_unref(bayer);
  gst_object_unref(sink);
  gst_object_unref(e);
}

TEST_F(Element, PassthroughIsZeroCopy) {
  for (const char* format : {"GRAY8", "NV12", "BGRx"}) {
    SCOPED_TRACE(format);
    Harness hx;
    hx.caps(format, 64, 48);
    GstBuffer* in = nae_test::make_frame(gst_video_format_from_string(format), 64, 48, ramp);
    // An extra reference makes the buffer non-writable: an element that
    // wanted to write (or copy) would have to make a new one.
    gst_buffer_ref(in);
    GstMapInfo before;
    ASSERT_TRUE(gst_buffer_map(in, &before, GST_MAP_READ));
    const guint8* data = before.data;
    std::string bytes(reinterpret_cast<const char*>(before.data), before.size);
    gst_buffer_unmap(in, &before);

    ASSERT_EQ(gst_harness_push(hx.h, in), GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(hx.h);
    ASSERT_NE(out, nullptr);
    EXPECT_EQ(out, in) << "a different buffer came out";
    GstMapInfo after;
    ASSERT_TRUE(gst_buffer_map(out, &after, GST_MAP_READ));
    EXPECT_EQ(after.data, data) << "the memory was copied";
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(after.data), after.size), bytes);
    gst_buffer_unmap(out, &after);
    gst_buffer_unref(out);
    gst_buffer_unref(in);
  }
}

TEST_F(Element, RoiAndDownscaleSelectThePixelsAnalysed) {
  Harness hx("mode=analyze interval=0 roi-x=32 roi-y=8 roi-width=16 roi-height=24");
  hx.caps("GRAY8", 64, 48);
  ASSERT_EQ(gst_harness_push(hx.h, nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, 64, 48, ramp)),
            GST_FLOW_OK);
  gst_buffer_unref(gst_harness_pull(hx.h));
  double sum = 0.0;
  for (int y = 8; y < 32; ++y)
    for (int x = 32; x < 48; ++x) sum += ramp(x, y);
  Collected c = hx.collect();
  auto msgs = c.named("noiseawareae");
  ASSERT_EQ(msgs.size(), 1u) << (c.warnings.empty() ? "" : c.warnings[0]);
  double mean = 0.0;
  ASSERT_TRUE(nae_test::has_double(msgs[0], "mean", &mean));
  EXPECT_NEAR(mean, sum / (16 * 24), 0.01);

  // Downscale 3 on the whole frame keeps every third pixel of every third row.
  GstElement* e = hx.element();
  g_object_set(e, "roi-x", 0u, "roi-y", 0u, "roi-width", 0u, "roi-height", 0u, "downscale", 3u,
               nullptr);
  ASSERT_EQ(gst_harness_push(hx.h, nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, 64, 48, ramp)),
            GST_FLOW_OK);
  gst_buffer_unref(gst_harness_pull(hx.h));
  c = hx.collect();
  msgs = c.named("noiseawareae");
  ASSERT_EQ(msgs.size(), 1u);
  ASSERT_TRUE(nae_test::has_double(msgs[0], "mean", &mean));
  EXPECT_NEAR(mean, expected_mean(64, 48, 0, 0, 3), 0.01);

  // A region outside the frame falls back to the whole frame instead of failing.
  g_object_set(e, "roi-x", 1000u, "roi-y", 1000u, "downscale", 1u, nullptr);
  ASSERT_EQ(gst_harness_push(hx.h, nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, 64, 48, ramp)),
            GST_FLOW_OK);
  gst_buffer_unref(gst_harness_pull(hx.h));
  c = hx.collect();
  msgs = c.named("noiseawareae");
  ASSERT_EQ(msgs.size(), 1u);
  ASSERT_TRUE(nae_test::has_double(msgs[0], "mean", &mean));
  EXPECT_NEAR(mean, expected_mean(64, 48), 0.01);
  gst_object_unref(e);
}

void expect_finite_message(const GstStructure* s) {
  for (const char* f : {"gradient", "entropy", "noise", "score", "mean", "exposure-time", "gain"})
    EXPECT_TRUE(nae_test::has_double(s, f)) << f << " missing or not finite";
}

TEST_F(Element, TinyAndOddFramesDoNotCrash) {
  const int sizes[][2] = {{1, 1}, {2, 2}, {3, 3}, {1, 17}, {17, 1}, {5, 3}, {7, 7}, {33, 9}};
  for (const char* format : {"GRAY8", "GRAY16_LE", "I420", "NV12", "YUY2", "UYVY", "RGB", "xBGR"}) {
    for (const auto& wh : sizes) {
      SCOPED_TRACE(std::string(format) + " " + std::to_string(wh[0]) + "x" + std::to_string(wh[1]));
      Harness hx;
      hx.caps(format, wh[0], wh[1]);
      ASSERT_EQ(gst_harness_push(hx.h, nae_test::make_frame(gst_video_format_from_string(format),
                                                            wh[0], wh[1], ramp)),
                GST_FLOW_OK);
      gst_buffer_unref(gst_harness_pull(hx.h));
      Collected c = hx.collect();
      auto msgs = c.named("noiseawareae");
      ASSERT_EQ(msgs.size(), 1u);
      expect_finite_message(msgs[0]);
    }
  }
}

TEST_F(Element, CapsChangesMidStream) {
  Harness hx;
  struct Step {
    const char* format;
    int w, h;
  } steps[] = {{"GRAY8", 64, 48}, {"I420", 33, 17}, {"RGB", 16, 8}, {"YUY2", 2, 2}, {"GRAY8", 64, 48}};
  guint64 pts = 0;
  for (const Step& s : steps) {
    SCOPED_TRACE(s.format);
    hx.caps(s.format, s.w, s.h);
    for (int i = 0; i < 3; ++i) {
      GstBuffer* b = nae_test::make_frame(gst_video_format_from_string(s.format), s.w, s.h, ramp);
      GST_BUFFER_PTS(b) = pts;
      pts += GST_SECOND / 30;
      ASSERT_EQ(gst_harness_push(hx.h, b), GST_FLOW_OK);
      gst_buffer_unref(gst_harness_pull(hx.h));
    }
    Collected c = hx.collect();
    auto msgs = c.named("noiseawareae");
    ASSERT_EQ(msgs.size(), 3u);
    for (auto* m : msgs) expect_finite_message(m);
    double mean = 0.0;
    ASSERT_TRUE(nae_test::has_double(msgs.back(), "mean", &mean));
    const bool yuv = nae_test::is_yuv_format(s.format);
    EXPECT_NEAR(mean, expected_mean(s.w, s.h, 0, 0, 1, yuv), 0.01);
  }
}

}  // namespace
