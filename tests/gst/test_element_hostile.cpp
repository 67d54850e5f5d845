// noiseawareae in hostile pipelines (issue 7, item 3): caps renegotiation,
// buffers smaller than their caps or video meta say, missing timestamps,
// flushing seeks, EOS at any point, repeated PLAYING -> NULL cycles, the
// source replaced while running.  Real pipelines with the real plugin.
#include <gst/video/video.h>

#include <set>
#include <string>
#include <utility>
#include <vector>

#include "test_element_hostile_util.h"

namespace {

using nae_test::Collected;
using nae_test::PipelineTest;

int ramp(int x, int y) { return 20 + (x * 3 + y * 2) % 200; }

// limited: as the element reads a YUV frame without colorimetry (limited range).
double ramp_mean(int w, int h, bool limited = false) {
  double sum = 0.0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) sum += limited ? nae_test::stretched_luma(ramp(x, y)) : ramp(x, y);
  return sum / (w * h);
}

std::size_t count(const Collected& c, const char* name) { return c.named(name).size(); }

class Hostile : public PipelineTest {
 protected:
  // appsrc ! noiseawareae ! fakesink, analysis only.
  GstElement* appsrc_pipeline(const char* ae_props = "mode=analyze interval=0") {
    parse(std::string("appsrc name=src format=time ! noiseawareae name=ae ") + ae_props +
          " ! fakesink sync=false");
    return by_name("src");
  }
  // appsrc cannot preroll before the test pushes: do not wait for PLAYING.
  void play_without_preroll() {
    ASSERT_NE(gst_element_set_state(pipeline_, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  }
  static void end_of_stream(GstElement* appsrc) {
    GstFlowReturn ret;
    g_signal_emit_by_name(appsrc, "end-of-stream", &ret);
  }
  static GstBuffer* timed(GstBuffer* b, int i) {
    GST_BUFFER_PTS(b) = static_cast<GstClockTime>(i) * GST_SECOND / 30;
    GST_BUFFER_DURATION(b) = GST_SECOND / 30;
    return b;
  }
};

// Size and format change a dozen times; every frame is analysed in the layout
// it came with and the messages say which size that was.
TEST_F(Hostile, RenegotiatesSizeAndFormatRepeatedly) {
  GstElement* src = appsrc_pipeline();
  play_without_preroll();
  struct Step {
    const char* format;
    int w, h;
  } steps[] = {{"GRAY8", 64, 48}, {"I420", 160, 120}, {"RGB", 32, 24},  {"NV12", 80, 60},
               {"YUY2", 63, 47},  {"BGRx", 17, 5},    {"GRAY16_LE", 40, 30}, {"GRAY8", 64, 48}};
  int n = 0;
  for (int round = 0; round < 2; ++round)
    for (const Step& s : steps) {
      nae_test::appsrc_caps(src, s.format, s.w, s.h);
      for (int i = 0; i < 4; ++i)
        ASSERT_EQ(nae_test::appsrc_push(src, timed(nae_test::make_frame(
                                                       gst_video_format_from_string(s.format),
                                                       s.w, s.h, ramp),
                                                   n++)),
                  GST_FLOW_OK);
    }
  end_of_stream(src);
  gst_object_unref(src);
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.eos; }));
  EXPECT_TRUE(c.errors.empty()) << c.errors[0];
  EXPECT_TRUE(c.warnings.empty()) << nae_test::all_warnings(c);
  auto m = c.named("noiseawareae");
  ASSERT_EQ(m.size(), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const Step& s = steps[(i / 4) % 8];
    SCOPED_TRACE(std::string(s.format) + " frame " + std::to_string(i));
    guint w = 0, h = 0;
    ASSERT_TRUE(gst_structure_get_uint(m[i], "width", &w));
    ASSERT_TRUE(gst_structure_get_uint(m[i], "height", &h));
    EXPECT_EQ(w, static_cast<guint>(s.w));
    EXPECT_EQ(h, static_cast<guint>(s.h));
    double mean = 0.0;
    ASSERT_TRUE(nae_test::has_double(m[i], "mean", &mean));
    EXPECT_NEAR(mean, ramp_mean(s.w, s.h, nae_test::is_yuv_format(s.format)), 0.01);
    EXPECT_TRUE(nae_test::finite_message(m[i]));
  }
}

struct CapsSwitcher {
  GstElement* capsfilter;
  std::vector<std::string> caps;
  int buffers = 0;
};

GstPadProbeReturn switch_caps_every_25(GstPad*, GstPadProbeInfo*, gpointer user) {
  auto* sw = static_cast<CapsSwitcher*>(user);
  const int i = ++sw->buffers;
  if (i % 25 == 0 && static_cast<std::size_t>(i / 25) < sw->caps.size()) {
    GstCaps* caps = gst_caps_from_string(sw->caps[static_cast<std::size_t>(i / 25)].c_str());
    g_object_set(sw->capsfilter, "caps", caps, nullptr);
    gst_caps_unref(caps);
  }
  return GST_PAD_PROBE_OK;
}

// A real upstream renegotiation: the capsfilter changes while videotestsrc
// streams, the source reconfigures, and the element follows.
TEST_F(Hostile, FollowsUpstreamReconfiguration) {
  parse("videotestsrc name=src num-buffers=200 pattern=ball ! capsfilter name=cf "
        "caps=video/x-raw,format=GRAY8,width=64,height=48 ! noiseawareae name=ae mode=analyze "
        "interval=0 ! fakesink sync=false");
  CapsSwitcher sw;
  sw.capsfilter = by_name("cf");
  sw.caps = {"video/x-raw,format=GRAY8,width=64,height=48", "video/x-raw,format=I420,width=320,height=240",
             "video/x-raw,format=RGB,width=33,height=17", "video/x-raw,format=NV12,width=160,height=90",
             "video/x-raw,format=GRAY8,width=8,height=8", "video/x-raw,format=YUY2,width=64,height=48",
             "video/x-raw,format=BGRx,width=100,height=50", "video/x-raw,format=GRAY8,width=64,height=48"};
  GstElement* ae = by_name("ae");
  GstPad* sink = gst_element_get_static_pad(ae, "sink");
  gst_pad_add_probe(sink, GST_PAD_PROBE_TYPE_BUFFER, switch_caps_every_25, &sw, nullptr);
  gst_object_unref(sink);
  gst_object_unref(ae);
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c, 60.0)) << (c.errors.empty() ? "" : c.errors[0]);
  gst_object_unref(sw.capsfilter);
  EXPECT_TRUE(c.warnings.empty()) << nae_test::all_warnings(c);
  auto m = c.named("noiseawareae");
  ASSERT_EQ(m.size(), 200u);
  // Sizes appear in the order they were set, each of them at some point.
  std::vector<std::pair<guint, guint>> seen;
  for (auto* s : m) {
    guint w = 0, h = 0;
    ASSERT_TRUE(gst_structure_get_uint(s, "width", &w));
    ASSERT_TRUE(gst_structure_get_uint(s, "height", &h));
    if (seen.empty() || seen.back() != std::make_pair(w, h)) seen.emplace_back(w, h);
    EXPECT_TRUE(nae_test::finite_message(s));
  }
  const std::vector<std::pair<guint, guint>> want = {{64, 48}, {320, 240}, {33, 17}, {160, 90},
                                                     {8, 8},   {64, 48},   {100, 50}, {64, 48}};
  // 64x48 GRAY8 -> 64x48 GRAY8 is no size change: collapse it in the expectation.
  std::vector<std::pair<guint, guint>> expect;
  for (const auto& p : want)
    if (expect.empty() || expect.back() != p) expect.push_back(p);
  EXPECT_EQ(seen, expect);
}

// Buffers shorter than the caps say: refused (no message, no read past the
// end; the ASan build checks that), with a bounded number of warnings over
// hundreds of them, and good frames around them are still analysed.
TEST_F(Hostile, ShortBuffersAreRefusedWithoutReadingPastTheEnd) {
  GstElement* src = appsrc_pipeline();
  nae_test::appsrc_caps(src, "GRAY8", 64, 48);
  play_without_preroll();
  int i = 0;
  ASSERT_EQ(nae_test::appsrc_push(src, timed(nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, 64, 48, ramp), i++)),
            GST_FLOW_OK);
  const gsize sizes[] = {0, 1, 64, 64 * 47, 64 * 48 - 1};
  constexpr int kShort = 300;
  for (int k = 0; k < kShort; ++k) {
    const gsize size = sizes[k % 5];
    GstBuffer* b = size == 0 ? gst_buffer_new() : gst_buffer_new_allocate(nullptr, size, nullptr);
    if (size > 0) gst_buffer_memset(b, 0, 77, size);
    ASSERT_EQ(nae_test::appsrc_push(src, timed(b, i++)), GST_FLOW_OK);
  }
  for (int k = 0; k < 3; ++k)
    ASSERT_EQ(nae_test::appsrc_push(src, timed(nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, 64, 48, ramp), i++)),
              GST_FLOW_OK);
  end_of_stream(src);
  gst_object_unref(src);
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.eos; }))
      << (c.errors.empty() ? "no EOS" : c.errors[0]);
  auto m = c.named("noiseawareae");
  ASSERT_EQ(m.size(), 4u) << "only the four well-formed frames are scored";
  for (auto* s : m) {
    double mean = 0.0;
    ASSERT_TRUE(nae_test::has_double(s, "mean", &mean));
    EXPECT_NEAR(mean, ramp_mean(64, 48), 0.01);
  }
  EXPECT_GE(nae_test::warnings_from(c, "ae"), 1) << "a refused buffer must be reported";
  EXPECT_LE(nae_test::warnings_from(c, "ae"), 2) << nae_test::all_warnings(c);
}

// A GstVideoMeta can describe planes that do not fit the buffer (a stride of
// 4096 on a 64x48 GRAY8 buffer of 3072 bytes): gst_video_frame_map accepts
// it, the element must not.
TEST_F(Hostile, VideoMetaLargerThanTheBufferIsRefused) {
  GstElement* src = appsrc_pipeline();
  nae_test::appsrc_caps(src, "GRAY8", 64, 48);
  play_without_preroll();
  int i = 0;
  auto with_meta = [](gint stride, gsize offset) {
    GstBuffer* b = nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, 64, 48, ramp);
    gsize offsets[GST_VIDEO_MAX_PLANES] = {offset};
    gint strides[GST_VIDEO_MAX_PLANES] = {stride};
    gst_buffer_add_video_meta_full(b, GST_VIDEO_FRAME_FLAG_NONE, GST_VIDEO_FORMAT_GRAY8, 64, 48, 1,
                                   offsets, strides);
    return b;
  };
  for (int k = 0; k < 50; ++k) {
    ASSERT_EQ(nae_test::appsrc_push(src, timed(with_meta(4096, 0), i++)), GST_FLOW_OK);
    ASSERT_EQ(nae_test::appsrc_push(src, timed(with_meta(64, 64), i++)), GST_FLOW_OK);  // last row out
    ASSERT_EQ(nae_test::appsrc_push(src, timed(with_meta(-64, 0), i++)), GST_FLOW_OK);
  }
  ASSERT_EQ(nae_test::appsrc_push(src, timed(with_meta(64, 0), i++)), GST_FLOW_OK);  // honest meta
  end_of_stream(src);
  gst_object_unref(src);
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.eos; }))
      << (c.errors.empty() ? "no EOS" : c.errors[0]);
  auto m = c.named("noiseawareae");
  ASSERT_EQ(m.size(), 1u) << "only the frame whose meta fits is scored";
  double mean = 0.0;
  ASSERT_TRUE(nae_test::has_double(m[0], "mean", &mean));
  EXPECT_NEAR(mean, ramp_mean(64, 48), 0.01);
  EXPECT_GE(nae_test::warnings_from(c, "ae"), 1);
  EXPECT_LE(nae_test::warnings_from(c, "ae"), 2) << nae_test::all_warnings(c);
}

// No PTS at all: every frame scored, times reported as NONE, and the
// closed loop on camsimsrc still converges (attribution is by command id).
TEST_F(Hostile, BuffersWithoutTimestamps) {
  GstElement* src = appsrc_pipeline();
  nae_test::appsrc_caps(src, "GRAY8", 64, 48);
  play_without_preroll();
  for (int k = 0; k < 40; ++k)
    ASSERT_EQ(nae_test::appsrc_push(src, nae_test::make_frame(GST_VIDEO_FORMAT_GRAY8, 64, 48, ramp)),
              GST_FLOW_OK);
  end_of_stream(src);
  gst_object_unref(src);
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.eos; }));
  auto m = c.named("noiseawareae");
  ASSERT_EQ(m.size(), 40u);
  for (auto* s : m) {
    guint64 t = 0;
    ASSERT_TRUE(nae_test::has_uint64(s, "timestamp", &t));
    EXPECT_EQ(t, GST_CLOCK_TIME_NONE);
    ASSERT_TRUE(nae_test::has_uint64(s, "running-time", &t));
    EXPECT_EQ(t, GST_CLOCK_TIME_NONE);
    EXPECT_TRUE(nae_test::finite_message(s));
  }
  EXPECT_TRUE(c.warnings.empty()) << nae_test::all_warnings(c);
}

GstPadProbeReturn strip_timestamps(GstPad*, GstPadProbeInfo* info, gpointer) {
  GstBuffer* b = gst_buffer_make_writable(GST_PAD_PROBE_INFO_BUFFER(info));
  GST_BUFFER_PTS(b) = GST_BUFFER_DTS(b) = GST_BUFFER_DURATION(b) = GST_CLOCK_TIME_NONE;
  GST_PAD_PROBE_INFO_DATA(info) = b;
  return GST_PAD_PROBE_OK;
}

TEST_F(Hostile, ClosedLoopConvergesOnUntimestampedFrames) {
  if (!have("camsimsrc")) GTEST_SKIP() << "camsimsrc not built";
  parse("camsimsrc name=cam is-live=false num-buffers=400 exposure-time=200 gain=20 ! "
        "video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1 ! identity name=strip ! "
        "noiseawareae name=ae interval=0 ! fakesink sync=false");
  GstElement* strip = by_name("strip");
  GstPad* pad = gst_element_get_static_pad(strip, "src");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, strip_timestamps, nullptr, nullptr);
  gst_object_unref(pad);
  gst_object_unref(strip);
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c, 120.0));
  EXPECT_TRUE(c.warnings.empty()) << nae_test::all_warnings(c);
  auto m = c.named("noiseawareae");
  ASSERT_EQ(m.size(), 400u);
  guint64 t = 0;
  ASSERT_TRUE(nae_test::has_uint64(m.back(), "timestamp", &t));
  EXPECT_EQ(t, GST_CLOCK_TIME_NONE);
  EXPECT_GE(count(c, "noiseawareae-converged"), 1u) << "the search never converged";
}

// Flushing seeks while playing: analysis resumes at the new position each time.
TEST_F(Hostile, FlushingSeeksWhilePlaying) {
  parse("videotestsrc name=src pattern=ball ! video/x-raw,format=I420,width=96,height=64,"
        "framerate=30/1 ! noiseawareae name=ae mode=analyze interval=0 ! fakesink sync=false");
  ASSERT_TRUE(set_state(GST_STATE_PLAYING));
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.named("noiseawareae").size() >= 10; }));
  for (GstClockTime target : {10 * GST_SECOND, 2 * GST_SECOND, 30 * GST_SECOND, 0 * GST_SECOND,
                              5 * GST_SECOND}) {
    SCOPED_TRACE(target);
    ASSERT_TRUE(gst_element_seek_simple(pipeline_, GST_FORMAT_TIME,
                                        static_cast<GstSeekFlags>(GST_SEEK_FLAG_FLUSH |
                                                                  GST_SEEK_FLAG_ACCURATE),
                                        static_cast<gint64>(target)));
    const std::size_t before = c.named("noiseawareae").size();
    // Frames at or after the target arrive, and the last of them is past it.
    ASSERT_TRUE(wait_for(&c, [&](const Collected& x) {
      auto m = x.named("noiseawareae");
      if (m.size() < before + 10) return false;
      guint64 ts = 0;
      nae_test::has_uint64(m.back(), "timestamp", &ts);
      return ts >= target && ts < target + 5 * GST_SECOND;
    }));
  }
  for (auto* s : c.named("noiseawareae")) EXPECT_TRUE(nae_test::finite_message(s));
  EXPECT_TRUE(c.warnings.empty()) << nae_test::all_warnings(c);
  EXPECT_TRUE(c.errors.empty());
}

// A flushing seek in control mode in the middle of a search on camsimsrc
// (which may refuse to seek): the loop keeps running and converges.
TEST_F(Hostile, FlushingSeekDuringASearch) {
  if (!have("camsimsrc")) GTEST_SKIP() << "camsimsrc not built";
  parse("camsimsrc name=cam is-live=false exposure-time=200 gain=20 ! "
        "video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1 ! noiseawareae name=ae "
        "interval=0 ! fakesink sync=false");
  ASSERT_TRUE(set_state(GST_STATE_PLAYING));
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.named("noiseawareae").size() >= 8; }));
  gst_element_seek_simple(pipeline_, GST_FORMAT_TIME,
                          static_cast<GstSeekFlags>(GST_SEEK_FLAG_FLUSH), 0);
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) {
    return !x.named("noiseawareae-converged").empty();
  }, 120.0)) << "no convergence after the seek";
  EXPECT_TRUE(c.errors.empty()) << c.errors[0];
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 0) << nae_test::all_warnings(c);
}

// EOS before the first buffer, in both modes: EOS reaches the bus, nothing is scored.
TEST_F(Hostile, EosBeforeTheFirstBuffer) {
  for (const char* mode : {"analyze", "control"}) {
    SCOPED_TRACE(mode);
    GstElement* src = appsrc_pipeline((std::string("interval=0 mode=") + mode).c_str());
    nae_test::appsrc_caps(src, "GRAY8", 64, 48);
    play_without_preroll();
    end_of_stream(src);
    gst_object_unref(src);
    Collected c;
    ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.eos; }));
    EXPECT_EQ(count(c, "noiseawareae"), 0u);
    // Control mode: appsrc has no controls, which is said once.
    EXPECT_LE(nae_test::warnings_from(c, "ae"), std::string(mode) == "control" ? 1 : 0)
        << nae_test::all_warnings(c);
    EXPECT_EQ(string_prop("ae", "state"), std::string(mode) == "control" ? "idle" : "analyzing");
    gst_element_set_state(pipeline_, GST_STATE_NULL);
    gst_object_unref(pipeline_);
    pipeline_ = nullptr;
  }
}

// EOS after 1, 2, 3, ... frames: in the middle of the initial simplex, of a
// reflection, of the settle wait.  Every frame scored, finite, EOS delivered.
TEST_F(Hostile, EosAtAnyPointOfTheSearch) {
  if (!have("camsimsrc")) GTEST_SKIP() << "camsimsrc not built";
  for (int n : {1, 2, 3, 4, 5, 7, 9, 13, 21, 34}) {
    SCOPED_TRACE(n);
    parse("camsimsrc name=cam is-live=false num-buffers=" + std::to_string(n) +
          " exposure-time=300 gain=12 ! video/x-raw,format=GRAY8,width=80,height=60,framerate=30/1"
          " ! noiseawareae name=ae interval=0 ! fakesink sync=false");
    Collected c;
    ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c, 60.0));
    auto m = c.named("noiseawareae");
    ASSERT_EQ(m.size(), static_cast<std::size_t>(n));
    for (auto* s : m) EXPECT_TRUE(nae_test::finite_message(s));
    EXPECT_TRUE(c.warnings.empty()) << nae_test::all_warnings(c);
    EXPECT_NE(string_prop("ae", "state"), "idle");
    gst_element_set_state(pipeline_, GST_STATE_NULL);
    gst_object_unref(pipeline_);
    pipeline_ = nullptr;
  }
}

// EOS sent by the application to a live camera mid-search.
TEST_F(Hostile, ApplicationEosOnALiveSourceMidSearch) {
  if (!have("camsimsrc")) GTEST_SKIP() << "camsimsrc not built";
  parse("camsimsrc name=cam is-live=true exposure-time=300 gain=12 ! "
        "video/x-raw,format=GRAY8,width=80,height=60,framerate=120/1 ! noiseawareae name=ae "
        "interval=0 ! fakesink sync=true");
  ASSERT_TRUE(set_state(GST_STATE_PLAYING));
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.named("noiseawareae").size() >= 6; }));
  EXPECT_TRUE(gst_element_send_event(pipeline_, gst_event_new_eos()));
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.eos; }, 30.0));
  for (auto* s : c.named("noiseawareae")) EXPECT_TRUE(nae_test::finite_message(s));
  EXPECT_TRUE(c.errors.empty());
}

guint refcount(gpointer object) { return g_atomic_int_get(&G_OBJECT(object)->ref_count); }

// Drops every queued message: they hold references to their sources.
void drain(GstElement* pipeline, Collected* c) {
  GstBus* bus = gst_element_get_bus(pipeline);
  nae_test::drain_bus(bus, c);
  gst_object_unref(bus);
}

// PLAYING -> NULL -> PLAYING 20 times: each run starts a fresh search
// (frame counter and evaluations restart), the actuator lets go of the
// source at NULL (its reference count returns to the baseline), and the
// last run still converges.
TEST_F(Hostile, TwentyPlayingNullCycles) {
  if (!have("camsimsrc")) GTEST_SKIP() << "camsimsrc not built";
  parse("camsimsrc name=cam is-live=false exposure-time=300 gain=12 ! "
        "video/x-raw,format=GRAY8,width=80,height=60,framerate=30/1 ! noiseawareae name=ae "
        "interval=0 ! fakesink sync=false");
  GstElement* cam = by_name("cam");
  Collected scratch;
  drain(pipeline_, &scratch);
  const guint baseline = refcount(cam);
  guint64 last_id = 0;
  for (int cycle = 0; cycle < 20; ++cycle) {
    SCOPED_TRACE(cycle);
    ASSERT_TRUE(set_state(GST_STATE_PLAYING));
    Collected c;
    ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.named("noiseawareae").size() >= 15; }));
    EXPECT_EQ(string_prop("ae", "actuator"), "properties");
    ASSERT_TRUE(set_state(GST_STATE_NULL));
    drain(pipeline_, &c);
    auto m = c.named("noiseawareae");
    guint64 frame = 0, id = 0;
    ASSERT_TRUE(nae_test::has_uint64(m.front(), "frame", &frame));
    EXPECT_EQ(frame, 1u) << "the frame counter restarts with each run";
    guint evaluations = 99;
    ASSERT_TRUE(gst_structure_get_uint(m.front(), "evaluations", &evaluations));
    EXPECT_LE(evaluations, 1u) << "a new run starts a new search";
    for (auto* s : m) {
      ASSERT_TRUE(nae_test::finite_message(s));
      ASSERT_TRUE(nae_test::has_uint64(s, "command-id", &id));
    }
    // Command ids never repeat across runs (they are unique per element).
    EXPECT_GE(id, last_id);
    last_id = id;
    EXPECT_EQ(nae_test::warnings_from(c, "ae"), 0) << nae_test::all_warnings(c);
    EXPECT_EQ(refcount(cam), baseline) << "a reference to the source was kept after NULL";
  }
  ASSERT_TRUE(set_state(GST_STATE_PLAYING));
  Collected c;
  EXPECT_TRUE(wait_for(&c, [](const Collected& x) {
    return !x.named("noiseawareae-converged").empty();
  }, 120.0)) << "no convergence after 20 cycles";
  ASSERT_TRUE(set_state(GST_STATE_NULL));
  drain(pipeline_, &c);
  EXPECT_EQ(refcount(cam), baseline);
  gst_object_unref(cam);
}

struct Blocked {
  GMutex lock;
  GCond cond;
  bool blocked = false;
};

GstPadProbeReturn note_blocked(GstPad*, GstPadProbeInfo*, gpointer user) {
  auto* b = static_cast<Blocked*>(user);
  g_mutex_lock(&b->lock);
  b->blocked = true;
  g_cond_signal(&b->cond);
  g_mutex_unlock(&b->lock);
  return GST_PAD_PROBE_OK;  // stays blocked until the source is shut down
}

// Replaces the element `old_name` (linked to `next_name`) by a new element
// made from `replacement` while the pipeline plays: block its src pad, shut
// it down, remove it, add and link the new one.  Returns the old element
// (new reference).
GstElement* replace_source(GstElement* pipeline, const char* old_name, const char* next_name,
                           const std::string& replacement) {
  GstElement* old = gst_bin_get_by_name(GST_BIN(pipeline), old_name);
  GstElement* next = gst_bin_get_by_name(GST_BIN(pipeline), next_name);
  GstPad* pad = gst_element_get_static_pad(old, "src");
  Blocked b;
  g_mutex_init(&b.lock);
  g_cond_init(&b.cond);
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BLOCK_DOWNSTREAM, note_blocked, &b, nullptr);
  g_mutex_lock(&b.lock);
  const gint64 end = g_get_monotonic_time() + 10 * G_TIME_SPAN_SECOND;
  while (!b.blocked && g_cond_wait_until(&b.cond, &b.lock, end)) {
  }
  const bool blocked = b.blocked;
  g_mutex_unlock(&b.lock);
  EXPECT_TRUE(blocked) << "the old source never blocked";
  gst_object_unref(pad);
  gst_element_set_state(old, GST_STATE_NULL);  // unblocks (flushing) and stops its thread
  gst_element_unlink(old, next);
  gst_bin_remove(GST_BIN(pipeline), old);
  GError* err = nullptr;
  GstElement* fresh = gst_parse_bin_from_description(replacement.c_str(), TRUE, &err);
  EXPECT_EQ(err, nullptr) << (err ? err->message : "");
  g_clear_error(&err);
  gst_bin_add(GST_BIN(pipeline), fresh);
  EXPECT_TRUE(gst_element_link(fresh, next));
  EXPECT_TRUE(gst_element_sync_state_with_parent(fresh));
  gst_object_unref(next);
  g_mutex_clear(&b.lock);
  g_cond_clear(&b.cond);
  return old;
}

// The source is replaced by another controllable one while running: the
// element lets go of the old one and drives the new one.
TEST_F(Hostile, SourceReplacedByAnotherCameraIsDriven) {
  if (!have("camsimsrc")) GTEST_SKIP() << "camsimsrc not built";
  parse("camsimsrc name=a is-live=false exposure-time=300 gain=12 ! capsfilter name=cf "
        "caps=video/x-raw,format=GRAY8,width=80,height=60,framerate=30/1 ! noiseawareae name=ae "
        "interval=0 ! fakesink sync=false");
  ASSERT_TRUE(set_state(GST_STATE_PLAYING));
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.named("noiseawareae").size() >= 20; }));
  GstElement* a = replace_source(pipeline_, "a", "cf",
                                 "camsimsrc name=b is-live=false exposure-time=20000 gain=0");
  const std::size_t at_switch = c.named("noiseawareae").size();
  ASSERT_TRUE(wait_for(&c, [&](const Collected& x) {
    return x.named("noiseawareae").size() >= at_switch + 60;
  })) << (c.errors.empty() ? "" : c.errors[0]);
  drain(pipeline_, &c);
  EXPECT_EQ(refcount(a), 1u) << "the element still holds the removed source";
  double a_exposure_after = 0.0, a_exposure_now = 0.0;
  g_object_get(a, "exposure-time", &a_exposure_after, nullptr);
  GstElement* b = by_name("b");
  double b_exposure = 0.0;
  g_object_get(b, "exposure-time", &b_exposure, nullptr);
  EXPECT_NE(b_exposure, 20000.0) << "the new camera was never driven";
  gst_object_unref(b);
  ASSERT_TRUE(wait_for(&c, [&](const Collected& x) {
    return x.named("noiseawareae").size() >= at_switch + 90;
  }));
  g_object_get(a, "exposure-time", &a_exposure_now, nullptr);
  EXPECT_EQ(a_exposure_now, a_exposure_after) << "the removed camera is still being driven";
  EXPECT_EQ(string_prop("ae", "actuator"), "properties");
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 0) << nae_test::all_warnings(c);
  for (auto* s : c.named("noiseawareae")) EXPECT_TRUE(nae_test::finite_message(s));
  gst_object_unref(a);
}

// Replaced by a source without controls: one warning, analysis goes on.
TEST_F(Hostile, SourceReplacedByAnUncontrollableOneDetachesWithAWarning) {
  if (!have("camsimsrc")) GTEST_SKIP() << "camsimsrc not built";
  parse("camsimsrc name=a is-live=false ! capsfilter name=cf "
        "caps=video/x-raw,format=GRAY8,width=80,height=60,framerate=30/1 ! noiseawareae name=ae "
        "interval=0 ! fakesink sync=false");
  ASSERT_TRUE(set_state(GST_STATE_PLAYING));
  Collected c;
  ASSERT_TRUE(wait_for(&c, [](const Collected& x) { return x.named("noiseawareae").size() >= 20; }));
  EXPECT_EQ(string_prop("ae", "actuator"), "properties");
  GstElement* a = replace_source(pipeline_, "a", "cf", "videotestsrc name=v pattern=ball");
  const std::size_t at_switch = c.named("noiseawareae").size();
  ASSERT_TRUE(wait_for(&c, [&](const Collected& x) {
    return x.named("noiseawareae").size() >= at_switch + 40;
  })) << (c.errors.empty() ? "" : c.errors[0]);
  drain(pipeline_, &c);
  EXPECT_EQ(refcount(a), 1u) << "the element still holds the removed source";
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 1) << nae_test::all_warnings(c);
  EXPECT_NE(nae_test::all_warnings(c).find("analysing only"), std::string::npos)
      << nae_test::all_warnings(c);
  EXPECT_EQ(string_prop("ae", "actuator"), "none");
  EXPECT_EQ(string_prop("ae", "state"), "analyzing");
  auto m = c.named("noiseawareae");
  EXPECT_STREQ(gst_structure_get_string(m.back(), "state"), "analyzing");
  for (auto* s : m) EXPECT_TRUE(nae_test::finite_message(s));
  gst_object_unref(a);
}

}  // namespace
