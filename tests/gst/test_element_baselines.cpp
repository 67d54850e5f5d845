// noiseawareae with a baseline metric (issue 8): metric=zhang2017 etc. are accepted
// and the posted score is the baseline's score of the same frame.
#include <gst/check/gstharness.h>
#include <gtest/gtest.h>

#include <vector>

#include "metric/baseline_metrics.hpp"
#include "test_element_util.h"

namespace {

int texture(int x, int y) { return 30 + ((x / 4 + y / 4) % 2) * 120 + (x * 7 + y * 13) % 31; }

TEST(ElementBaselines, PostsTheBaselineScoreOfTheFrame) {
  nae_test::init_gstreamer();
  ASSERT_TRUE(nae_test::plugin_available()) << "noiseawareae not found: is GST_PLUGIN_PATH set?";
  std::vector<std::uint8_t> px(64 * 48);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) px[static_cast<std::size_t>(y * 64 + x)] = static_cast<std::uint8_t>(texture(x, y));
  const nae::ImageView view(px.data(), 64, 48, 64, 1);
  for (const char* nick : {"zhang2017", "shim2014", "kim2018", "mean"}) {
    SCOPED_TRACE(nick);
    const auto kind = nae::baseline_kind_from_string(nick);
    ASSERT_TRUE(kind.has_value());
    nae::BaselineScratch scratch;
    const double expected = nae::evaluate_baseline(*kind, view, {}, scratch).score;

    GstHarness* h = gst_harness_new("noiseawareae");
    GstBus* bus = gst_bus_new();
    gst_element_set_bus(h->element, bus);
    gst_harness_set_src_caps_str(h, "video/x-raw,format=GRAY8,width=64,height=48,framerate=30/1");
    nae_test::set_props(h->element, "mode=analyze interval=0");
    gst_util_set_object_arg(G_OBJECT(h->element), "metric", nick);
    EXPECT_EQ(nae_test::enum_nick(h->element, "metric"), nick);

    GstBuffer* b = nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, 64, 48, texture);
    GST_BUFFER_PTS(b) = 0;
    GST_BUFFER_DURATION(b) = 10 * GST_MSECOND;
    ASSERT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
    gst_buffer_unref(gst_harness_pull(h));
    nae_test::Collected c;
    nae_test::drain_bus(bus, &c);
    const auto msgs = c.named("noiseawareae");
    ASSERT_EQ(msgs.size(), 1u);
    double score = 0.0;
    ASSERT_TRUE(nae_test::has_double(msgs[0], "score", &score));
    EXPECT_DOUBLE_EQ(score, expected);
    gboolean valid = FALSE;
    ASSERT_TRUE(gst_structure_get_boolean(msgs[0], "valid", &valid));
    EXPECT_TRUE(valid);
    gst_harness_teardown(h);
    gst_object_unref(bus);
  }
}

}  // namespace
