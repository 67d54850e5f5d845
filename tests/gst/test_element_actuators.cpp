// noiseawareae actuators in real pipelines: source discovery (upstream walk
// through queues/converters/capsfilters/bins, or `camera` by name),
// classification (Debian's real libcamerasrc 0.0.3, sources mimicking
// libcamerasrc >= 0.4 / 0.5, property sources like aravissrc, camsimsrc),
// analysis mode leaving the source alone, and mode changes while playing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <set>
#include <string>
#include <vector>

#include "test_element_util.h"

namespace {

using nae_test::Collected;

class Actuators : public ::testing::Test {
 protected:
  void SetUp() override {
    nae_test::init_gstreamer();
    ASSERT_TRUE(nae_test::plugin_available()) << "noiseawareae not found: is GST_PLUGIN_PATH set?";
  }
  void TearDown() override {
    if (pipeline_) {
      gst_element_set_state(pipeline_, GST_STATE_NULL);
      gst_object_unref(pipeline_);
    }
  }
  GstElement* parse(const char* desc) {
    GError* err = nullptr;
    pipeline_ = gst_parse_launch(desc, &err);
    EXPECT_EQ(err, nullptr) << (err ? err->message : "");
    g_clear_error(&err);
    return pipeline_;
  }
  static bool have_camsimsrc() {
    GstElementFactory* f = gst_element_factory_find("camsimsrc");
    if (f != nullptr) gst_object_unref(f);
    return f != nullptr;
  }
  GstElement* by_name(const char* name) {
    return gst_bin_get_by_name(GST_BIN(pipeline_), name);
  }
  std::string string_prop(const char* element, const char* prop) {
    GstElement* e = by_name(element);
    gchar* v = nullptr;
    g_object_get(e, prop, &v, nullptr);
    std::string s = v ? v : "";
    g_free(v);
    gst_object_unref(e);
    return s;
  }
  guint uint_prop(const char* element, const char* prop) {
    GstElement* e = by_name(element);
    guint v = 0;
    g_object_get(e, prop, &v, nullptr);
    gst_object_unref(e);
    return v;
  }
  int enum_prop(const char* element, const char* prop) {
    GstElement* e = by_name(element);
    int v = 0;
    g_object_get(e, prop, &v, nullptr);
    gst_object_unref(e);
    return v;
  }
  GstElement* pipeline_ = nullptr;
};

bool has_warning(const Collected& c, const std::string& text) {
  for (const auto& w : c.warnings)
    if (w.find(text) != std::string::npos) return true;
  return false;
}

// Debian 12 ships libcamerasrc 0.0.3 (no controls); it cannot start without a
// camera, so only classification is checked: at NULL->READY, before the
// source itself tries (and fails) to open a camera.
TEST_F(Actuators, RealOldLibcamerasrcIsDetectedAndWarnedAbout) {
  GstElementFactory* f = gst_element_factory_find("libcamerasrc");
  if (f == nullptr) GTEST_SKIP() << "libcamerasrc not installed (gstreamer1.0-libcamera)";
  GstElement* probe = gst_element_factory_create(f, nullptr);
  const bool has_controls =
      g_object_class_find_property(G_OBJECT_GET_CLASS(probe), "exposure-time") != nullptr;
  gst_object_unref(probe);
  gst_object_unref(f);
  if (has_controls) GTEST_SKIP() << "this libcamerasrc has controls (>= 0.4): nothing to warn about";

  parse("libcamerasrc name=cam ! noiseawareae name=ae ! fakesink");
  gst_element_set_state(pipeline_, GST_STATE_READY);  // libcamerasrc may fail here: no camera
  GstBus* bus = gst_element_get_bus(pipeline_);
  Collected c;
  nae_test::drain_bus(bus, &c);
  gst_object_unref(bus);
  int ours = 0;
  for (const auto& w : c.warnings)
    if (w.rfind("ae: ", 0) == 0) ++ours;
  EXPECT_EQ(ours, 1);
  EXPECT_TRUE(has_warning(c, "this libcamerasrc has no exposure controls; libcamera >= 0.4 needed"));
  EXPECT_EQ(string_prop("ae", "actuator"), "none");
}

TEST_F(Actuators, Libcamera04StyleSourceIsDrivenThroughItsProperties) {
  // A dark start (1 ms, a tenth of the scene's level): only more gain can help.
  parse("naetestlibcam04src name=cam num-buffers=150 camera-name=fake exposure-time=1000 ! "
        "noiseawareae name=ae interval=0 ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  EXPECT_EQ(string_prop("ae", "actuator"), "libcamera");
  EXPECT_GT(uint_prop("cam", "control-writes"), 2u);
  GstElement* cam = by_name("cam");
  gboolean ae = TRUE;
  gint exposure = 0;
  gfloat gain = 0.0f;
  g_object_get(cam, "ae-enable", &ae, "exposure-time", &exposure, "analogue-gain", &gain, nullptr);
  gst_object_unref(cam);
  // libcamerasrc 0.4.0 aborts on the next read once ae-enable was set: never touched.
  EXPECT_TRUE(ae) << "ae-enable must not be set on libcamera < 0.5";
  // With a UVC camera's AE on, a request with an exposure fails and libcamerasrc
  // 0.4.0 can abort (tests/vm/run-libcamera.sh): only the gain is driven.
  EXPECT_EQ(exposure, 1000) << "exposure-time must not be set on libcamera < 0.5";
  EXPECT_GT(gain, 1.05f) << "analogue-gain never moved";
  // One warning saying that the AE cannot be switched off, and the stream goes on.
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].find("libcamera < 0.5"), std::string::npos) << c.warnings[0];
  EXPECT_NE(c.warnings[0].find("ae-enable"), std::string::npos) << c.warnings[0];
  EXPECT_NE(c.warnings[0].find("driving analogue-gain only"), std::string::npos) << c.warnings[0];
  // The messages report the values set, in us and dB.
  auto m = c.named("noiseawareae");
  ASSERT_FALSE(m.empty());
  bool moved = false;
  int settling = 0, settled = 0;
  for (auto* s : m) {
    double g = 0;
    nae_test::has_double(s, "gain", &g);
    if (g > 0.5) moved = true;
    EXPECT_TRUE(gst_structure_has_field(s, "controls-known"));
    gboolean flag = FALSE;
    ASSERT_TRUE(gst_structure_get_boolean(s, "settling", &flag));
    (flag ? settling : settled)++;
  }
  EXPECT_TRUE(moved);
  // No per-frame reports: frames inside settle-frames after a command are flagged.
  EXPECT_GT(settling, 0);
  EXPECT_GT(settled, 0);
}

// The fake, like libcamerasrc 0.7.1 on a UVC camera, ignores a mode set after it
// started: the element must set the modes before (READY -> PAUSED).
TEST_F(Actuators, Libcamera05StyleSourceGetsManualModes) {
  parse("naetestlibcam05src name=cam num-buffers=60 ! noiseawareae name=ae ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  EXPECT_EQ(string_prop("ae", "actuator"), "libcamera");
  EXPECT_EQ(enum_prop("cam", "exposure-time-mode"), 1);
  EXPECT_EQ(enum_prop("cam", "analogue-gain-mode"), 1);
  GstElement* cam = by_name("cam");
  gboolean ae = FALSE;
  g_object_get(cam, "ae-enable", &ae, nullptr);
  gst_object_unref(cam);
  EXPECT_TRUE(ae) << ">= 0.5: the per-control modes are used, ae-enable is left alone";
  EXPECT_GT(uint_prop("cam", "control-writes"), 0u);
}

TEST_F(Actuators, PropertySourceFoundThroughQueueConverterCapsfilterAndBin) {
  parse("bin. ( naetestpropsrc name=cam num-buffers=90 ! queue ) ! videoconvert ! "
        "video/x-raw,format=GRAY8 ! identity ! noiseawareae name=ae ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  EXPECT_EQ(string_prop("ae", "actuator"), "properties");
  EXPECT_GT(uint_prop("cam", "control-writes"), 0u);
  EXPECT_EQ(enum_prop("cam", "exposure-auto"), 0) << "exposure-auto must be switched off";
  EXPECT_EQ(enum_prop("cam", "gain-auto"), 0);
}

TEST_F(Actuators, SourceFoundFromInsideABin) {
  parse("naetestpropsrc name=cam num-buffers=60 ! ( queue ! noiseawareae name=ae ) ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  // The queue holds frames of this non-live source (counted attribution), so the
  // element may say it lets more frames pass per command; nothing else.
  for (const std::string& w : c.warnings)
    EXPECT_NE(w.find("showed in the image only"), std::string::npos) << w;
  EXPECT_EQ(string_prop("ae", "actuator"), "properties");
  EXPECT_GT(uint_prop("cam", "control-writes"), 0u);
}

// The v4l2 path on a descriptor that is not a V4L2 device: every
// VIDIOC_QUERYCTRL fails.  One warning, no crash, analysis goes on.
TEST_F(Actuators, V4l2PathOnAFailingDeviceWarnsOnceAndAnalyses) {
  parse("naetestfdsrc num-buffers=40 ! noiseawareae name=ae interval=0 ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  ASSERT_EQ(c.warnings.size(), 1u) << c.warnings[0];
  EXPECT_TRUE(has_warning(c, "neither an exposure nor a gain control")) << c.warnings[0];
  EXPECT_EQ(c.named("noiseawareae").size(), 40u);
  EXPECT_EQ(string_prop("ae", "actuator"), "none");
  EXPECT_EQ(string_prop("ae", "state"), "analyzing");
}

TEST_F(Actuators, V4l2OverrideOfAMissingControlIsNamedInTheWarning) {
  parse("naetestfdsrc num-buffers=20 ! noiseawareae name=ae interval=0 gain-control-id=0x980913 ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  ASSERT_EQ(c.warnings.size(), 1u) << c.warnings[0];
  EXPECT_TRUE(has_warning(c, "gain-control-id 0x00980913: the device has no such control"))
      << c.warnings[0];
  EXPECT_EQ(c.named("noiseawareae").size(), 20u);
}

TEST_F(Actuators, CameraPropertyPicksTheNamedElement) {
  parse("naetestpropsrc name=a num-buffers=60 ! noiseawareae name=ae camera=b ! fakesink "
        "naetestpropsrc name=b num-buffers=60 ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  EXPECT_EQ(uint_prop("a", "control-writes"), 0u);
  EXPECT_GT(uint_prop("b", "control-writes"), 0u);
}

TEST_F(Actuators, MissingNamedCameraWarnsOnce) {
  parse("naetestpropsrc name=a num-buffers=30 ! noiseawareae name=ae camera=nosuch ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_TRUE(has_warning(c, "'nosuch' not found"));
  EXPECT_EQ(uint_prop("a", "control-writes"), 0u);
  EXPECT_EQ(c.named("noiseawareae").size() > 0, true);
}

TEST_F(Actuators, AnalyzeModeLeavesTheSourceUntouched) {
  parse("naetestpropsrc name=cam num-buffers=60 ! noiseawareae name=ae mode=analyze interval=0 ! "
        "fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  EXPECT_EQ(uint_prop("cam", "control-writes"), 0u);
  EXPECT_EQ(enum_prop("cam", "exposure-auto"), 2);
  EXPECT_EQ(enum_prop("cam", "gain-auto"), 2);
  EXPECT_EQ(c.named("noiseawareae").size(), 60u);
  EXPECT_TRUE(c.warnings.empty());
}

TEST_F(Actuators, AnalyzeModeOnCamsimsrcReportsItsAppliedValues) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  parse("camsimsrc name=cam num-buffers=20 exposure-time=5000 gain=3 ! "
        "video/x-raw,format=GRAY8,width=64,height=48,framerate=30/1 ! noiseawareae name=ae "
        "mode=analyze interval=0 ! fakesink sync=false");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  GstElement* cam = by_name("cam");
  double e = 0, g = 0;
  g_object_get(cam, "exposure-time", &e, "gain", &g, nullptr);
  gst_object_unref(cam);
  EXPECT_DOUBLE_EQ(e, 5000.0);
  EXPECT_DOUBLE_EQ(g, 3.0);
  auto m = c.named("noiseawareae");
  ASSERT_EQ(m.size(), 20u);
  gboolean known = FALSE;
  ASSERT_TRUE(gst_structure_get_boolean(m.back(), "controls-known", &known));
  EXPECT_TRUE(known) << "camsimsrc's NaeAppliedControlsMeta was not read";
  nae_test::has_double(m.back(), "exposure-time", &e);
  nae_test::has_double(m.back(), "gain", &g);
  EXPECT_DOUBLE_EQ(e, 5000.0);
  EXPECT_DOUBLE_EQ(g, 3.0);
}

GstPadProbeReturn switch_controller_at_100(GstPad* pad, GstPadProbeInfo*, gpointer user) {
  auto* count = static_cast<int*>(user);
  if (++*count == 100) {
    GstElement* ae = gst_pad_get_parent_element(pad);
    gst_util_set_object_arg(G_OBJECT(ae), "controller", "mean-brightness");
    gst_object_unref(ae);
  }
  return GST_PAD_PROBE_OK;
}

// Switching the controller while playing: the new one takes over the source,
// and its command ids continue above the old ones (a frame of an old command
// must never pass for a new one).
TEST_F(Actuators, ControllerSwitchWhilePlayingKeepsCommandIdsIncreasing) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  parse("camsimsrc is-live=false num-buffers=260 ! "
        "video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1 ! noiseawareae name=ae "
        "interval=0 ! fakesink");
  GstElement* ae = by_name("ae");
  GstPad* src = gst_element_get_static_pad(ae, "src");
  int count = 0;
  gst_pad_add_probe(src, GST_PAD_PROBE_TYPE_BUFFER, switch_controller_at_100, &count, nullptr);
  gst_object_unref(src);
  gst_object_unref(ae);
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c, 120.0));
  EXPECT_TRUE(c.warnings.empty()) << c.warnings[0];
  guint64 last = 0, at_switch = 0, frame = 0;
  for (auto* s : c.named("noiseawareae")) {
    guint64 id = 0;
    ASSERT_TRUE(nae_test::has_uint64(s, "command-id", &id));
    ASSERT_TRUE(nae_test::has_uint64(s, "frame", &frame));
    EXPECT_GE(id, last) << "command ids went backwards at frame " << frame;
    gboolean settling = TRUE;
    ASSERT_TRUE(gst_structure_get_boolean(s, "settling", &settling));
    EXPECT_FALSE(settling) << "camsimsrc reports every frame; frame " << frame;
    last = id;
    if (frame == 100) at_switch = id;
  }
  EXPECT_GT(at_switch, 0u) << "the noise-aware search never commanded anything";
  EXPECT_GT(last, at_switch) << "the mean-brightness controller never drove the source";
}

TEST_F(Actuators, SourceWithoutControlsDegradesWithOneWarning) {
  parse("videotestsrc num-buffers=30 ! video/x-raw,format=I420,width=64,height=48 ! "
        "noiseawareae name=ae interval=0 ! fakesink");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c));
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_TRUE(has_warning(c, "analysing only"));
  auto m = c.named("noiseawareae");
  EXPECT_EQ(m.size(), 30u);
  EXPECT_EQ(string_prop("ae", "state"), "analyzing");
}

TEST_F(Actuators, SwitchingToControlWhilePlayingStartsDriving) {
  parse("naetestpropsrc name=cam num-buffers=400 ! noiseawareae name=ae mode=analyze ! "
        "fakesink sync=true");
  // Live-paced by the sink clock: 400 frames at 30 fps is ~13 s, stopped early below.
  GstBus* bus = gst_element_get_bus(pipeline_);
  gst_element_set_state(pipeline_, GST_STATE_PLAYING);
  ASSERT_EQ(gst_element_get_state(pipeline_, nullptr, nullptr, 10 * GST_SECOND),
            GST_STATE_CHANGE_SUCCESS);
  g_usleep(300 * 1000);
  EXPECT_EQ(uint_prop("cam", "control-writes"), 0u);
  GstElement* ae = by_name("ae");
  gst_util_set_object_arg(G_OBJECT(ae), "mode", "control");
  gst_object_unref(ae);
  guint writes = 0;
  for (int i = 0; i < 50 && writes == 0; ++i) {
    g_usleep(100 * 1000);
    writes = uint_prop("cam", "control-writes");
  }
  EXPECT_GT(writes, 0u);
  EXPECT_EQ(string_prop("ae", "actuator"), "properties");
  gst_object_unref(bus);
}

}  // namespace

namespace queue_attribution {

// Frames of a camera that reports nothing per frame (camsimsrc applied-meta=false)
// pass a queue that holds 5 of them before the element.  Linear response: a frame's
// mean is proportional to exposure x gain (away from clipping), so the setting the
// element attributes a scored frame to can be checked against its brightness.
struct Tally {
  int frames = 0;  // settled, measured frames away from black and clipping
  int wrong = 0;   // of those, brightness off by > 25 % from the attributed setting
};

// max_mean: frames brighter than this are not judged (clipping bends the response).
Tally run(GstElement* pipeline, Collected* collected = nullptr, double max_mean = 150.0) {
  Collected own;
  Collected& c = collected != nullptr ? *collected : own;
  Tally t;
  if (!nae_test::run_to_eos(pipeline, &c, 60.0)) return t;
  std::vector<double> ratio;
  for (const GstStructure* s : c.named("noiseawareae")) {
    gboolean settling = TRUE, known = FALSE;
    double e = 0, g = 0, mean = 0;
    const char* measured = gst_structure_get_string(s, "measured");
    if (!gst_structure_get_boolean(s, "settling", &settling) || settling ||
        !gst_structure_get_boolean(s, "controls-known", &known) || !known ||
        measured == nullptr || std::string(measured) != "full" ||
        !nae_test::has_double(s, "exposure-time", &e) || !nae_test::has_double(s, "gain", &g) ||
        !nae_test::has_double(s, "mean", &mean) || mean < 10.0 || mean > max_mean || e <= 0.0)
      continue;
    ratio.push_back(mean / (e * std::pow(10.0, g / 20.0)));
  }
  if (ratio.empty()) return t;
  std::vector<double> sorted = ratio;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  t.frames = static_cast<int>(ratio.size());
  for (double r : ratio) t.wrong += std::fabs(r / median - 1.0) > 0.25;
  return t;
}

// A live camera (frames attributed by capture time) behind the 5-frame queue.
std::string live_pipeline() {
  return "camsimsrc is-live=true applied-meta=false response=linear control-delay=1 "
         "num-buffers=150 exposure-time=1500 gain=0 ! video/x-raw,format=GRAY8,width=160,"
         "height=120,framerate=30/1 ! queue min-threshold-buffers=5 max-size-buffers=6 "
         "max-size-bytes=0 max-size-time=0 ! noiseawareae name=ae interval=0 settle-frames=1 "
         "hold-interval=1 measure-delay=false ! fakesink sync=false";
}

}  // namespace queue_attribution

// Issue 16: frames waiting in a queue were captured before a command.  A live
// source's timestamps say so and the element does not count them as settled.
// With that check disabled (count-only attribution, as for non-live sources) this
// test fails: stale queued frames are then scored as the new setting.  The delay
// measurement, which would also catch the queue's delay, is off here
// (measure-delay=false) so that the timestamps alone are tested.
TEST_F(Actuators, LiveTimestampsKeepQueuedFramesFromBeingAttributedToANewCommand) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  parse(queue_attribution::live_pipeline().c_str());
  const queue_attribution::Tally live = queue_attribution::run(pipeline_);
  RecordProperty("live_wrong", std::to_string(live.wrong) + "/" + std::to_string(live.frames));
  ASSERT_GE(live.frames, 40) << "too few settled frames to judge";
  EXPECT_LE(live.wrong, live.frames / 50)
      << live.wrong << " of " << live.frames << " frames scored as a setting they were not taken with";
}

// Issue 16: a camera slower than settle-frames (6 frames to apply a command, the
// element's default settle is 3) that reports nothing per frame.  The element times
// its big steps in the image, says so once, and lets enough frames pass from then
// on: the scored frames show the settings they are attributed to.  Without the
// measurement the search, fed frames of earlier settings, wanders into clipping
// (3 frames left to judge here) and the test fails.
// The element takes over a camera whose exposure someone else has just changed (its
// own AE, `v4l2-ctl`): frames still show the old setting for the camera's delay while
// the read-back already says the new one.  Here camsimsrc streams at 20 ms for 10
// frames that never reach the element; the 10th sets 2 ms, and the element's first
// frame is the next, still at 20 ms (control-delay 2).  No frame of the old setting may
// be scored as the start (the uvcvideo VM test's second run measured a wrong gain step
// from one): every frame attributed to the start values and not marked settling shows
// what 2 ms shows (a camera started at 2 ms, analysed only).
struct TakeOver {
  GstElement* cam;
  int dropped = 0;
};

GstPadProbeReturn drop_until_changed(GstPad*, GstPadProbeInfo*, gpointer data) {
  auto* t = static_cast<TakeOver*>(data);
  if (t->dropped >= 10) return GST_PAD_PROBE_OK;
  if (++t->dropped == 10) g_object_set(t->cam, "exposure-time", 2000.0, nullptr);
  return GST_PAD_PROBE_DROP;
}

TEST_F(Actuators, FramesOfTheSettingBeforeTheTakeOverAreNotScoredAsTheStart) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  const char* caps = " ! video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1 ! ";
  Collected ref;
  ASSERT_TRUE(nae_test::run_description(
      std::string("camsimsrc is-live=true num-buffers=3 exposure-time=2000 gain=0") + caps +
          "noiseawareae mode=analyze interval=0 ! fakesink sync=false",
      &ref));
  double at_2ms = 0.0;
  ASSERT_FALSE(ref.named("noiseawareae").empty());
  ASSERT_TRUE(nae_test::has_double(ref.named("noiseawareae").front(), "mean", &at_2ms));

  parse((std::string("camsimsrc name=cam is-live=true applied-meta=false control-delay=2 "
                     "num-buffers=50 exposure-time=20000 gain=0") + caps +
         "noiseawareae name=ae interval=0 ! fakesink sync=false").c_str());
  TakeOver take{by_name("cam")};
  GstPad* pad = gst_element_get_static_pad(take.cam, "src");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, drop_until_changed, &take, nullptr);
  gst_object_unref(pad);
  Collected c;
  const bool eos = nae_test::run_to_eos(pipeline_, &c, 30.0);
  gst_object_unref(take.cam);
  ASSERT_TRUE(eos);
  int scored = 0;
  for (const GstStructure* s : c.named("noiseawareae")) {
    guint64 id = 1, frame = 0;
    gboolean settling = TRUE;
    double mean = 0.0;
    if (!nae_test::has_uint64(s, "command-id", &id) || id != 0) continue;
    gst_structure_get_boolean(s, "settling", &settling);
    if (settling || !nae_test::has_double(s, "mean", &mean)) continue;
    ++scored;
    nae_test::has_uint64(s, "frame", &frame);
    EXPECT_NEAR(mean, at_2ms, 0.03 * at_2ms) << "frame " << frame << " was scored as the 2 ms start";
  }
  EXPECT_GT(scored, 0) << "no frame was scored as the start";
}

TEST_F(Actuators, ACameraSlowerThanSettleFramesIsMeasuredFromTheImage) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  parse("camsimsrc is-live=true applied-meta=false response=linear control-delay=6 "
        "num-buffers=180 exposure-time=1500 gain=0 ! video/x-raw,format=GRAY8,width=160,"
        "height=120,framerate=30/1 ! noiseawareae name=ae interval=0 hold-interval=1 ! "
        "fakesink sync=false");
  Collected c;
  // This scene's search holds 10 or 12 ms (equal scores within noise), frame means
  // 135 or 155: judge up to 175, where its response bends by under 10 % (the
  // tally's tolerance is 25 %).
  const queue_attribution::Tally slow = queue_attribution::run(pipeline_, &c, 175.0);
  RecordProperty("slow_wrong", std::to_string(slow.wrong) + "/" + std::to_string(slow.frames));
  ASSERT_GE(slow.frames, 40) << "too few settled frames to judge";
  EXPECT_LE(slow.wrong, slow.frames / 50)
      << slow.wrong << " of " << slow.frames << " frames scored as a setting they were not taken with";
  int delay_warnings = 0;
  for (const std::string& w : c.warnings) delay_warnings += w.find("showed in the image only") != std::string::npos;
  EXPECT_GE(delay_warnings, 1) << "the slow camera went unnoticed";
}

// Issue 16: a gain that has no unit.  With gain-property-unit=code the element takes
// camsimsrc's gain (really dB) for codes of the assumed 0.1 dB: each code is really
// 1 dB, ten times the assumption, as a webcam's unitless gain may be.  From a start at
// 18 codes the ladder at the lowest gain brackets the start's brightness, so the frames
// give the real step; the element must say so once, report gains in the measured unit
// ("gain-unit" measured), and never mislabel them afterwards.  Stated by the user, the
// step is taken as it is.
struct CodedGainRun {
  std::vector<std::string> scale_warnings;
  std::vector<std::string> units;  // "gain-unit" of each frame message, in order
};

CodedGainRun run_coded_gain(const char* element_props) {
  const std::string desc =
      "camsimsrc name=cam is-live=true applied-meta=false num-buffers=120 exposure-time=1000 "
      "gain=18 ! video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1 ! noiseawareae "
      "name=ae interval=0 gain-property-unit=code " + std::string(element_props) +
      " ! fakesink sync=false";
  CodedGainRun out;
  Collected c;
  EXPECT_TRUE(nae_test::run_description(desc, &c));
  for (const std::string& w : c.warnings)
    if (w.find("gain codes measured from the frames") != std::string::npos) out.scale_warnings.push_back(w);
  for (const GstStructure* s : c.named("noiseawareae")) {
    const gchar* unit = gst_structure_get_string(s, "gain-unit");
    out.units.push_back(unit ? unit : "");
  }
  return out;
}

TEST_F(Actuators, AUnitlessGainIsMeasuredFromTheFrames) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  const CodedGainRun run = run_coded_gain("");
  ASSERT_EQ(run.scale_warnings.size(), 1u) << "the ten-times step went unnoticed";
  // "... at 1 dB each, not the assumed 0.1 ...": the number, within 10 %.
  const std::string& w = run.scale_warnings[0];
  const std::size_t at = w.find("each, not");
  ASSERT_NE(at, std::string::npos) << w;
  const std::size_t num = w.rfind(" at ", at);
  const double measured = std::atof(w.c_str() + num + 4);
  EXPECT_NEAR(measured, 1.0, 0.1) << w;
  ASSERT_FALSE(run.units.empty());
  EXPECT_EQ(run.units.front(), "assumed");
  EXPECT_EQ(run.units.back(), "measured");
  // Once measured, never "assumed" again.
  const auto first = std::find(run.units.begin(), run.units.end(), "measured");
  EXPECT_EQ(std::count(first, run.units.end(), "assumed"), 0);
}

TEST_F(Actuators, AStatedGainStepIsTakenAsItIs) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  const CodedGainRun run = run_coded_gain("gain-db-per-unit=1");
  EXPECT_TRUE(run.scale_warnings.empty()) << run.scale_warnings.front();
  ASSERT_FALSE(run.units.empty());
  EXPECT_EQ(std::count(run.units.begin(), run.units.end(), "stated"),
            static_cast<long>(run.units.size()));
}

// Issue 16: a camera that takes any gain and silently applies at most 12 dB (as a
// webcam behind libcamera does), reporting nothing per frame.  On this dark scene
// the search probes high gains; the flat steps above 12 dB must be noticed, so the
// converged gain the element reports is one the camera really applied.  The same
// scene on an honest camera must not produce the warning.
struct CeilingRun {
  std::vector<std::string> ceiling_warnings;
  double converged_gain_db = -1.0;
};

CeilingRun run_dark_scene(Actuators* t, double max_applied_gain_db) {
  const std::string desc =
      "camsimsrc is-live=true applied-meta=false scene-brightness=0.004 read-noise=1 "
      "num-buffers=240 max-applied-gain=" + std::to_string(max_applied_gain_db) +
      " ! video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1 ! "
      "noiseawareae name=ae interval=0 ! fakesink sync=false";
  CeilingRun out;
  Collected c;
  EXPECT_TRUE(nae_test::run_description(desc, &c));
  for (const std::string& w : c.warnings)
    if (w.find("changed nothing in the image") != std::string::npos) out.ceiling_warnings.push_back(w);
  for (const GstStructure* s : c.named("noiseawareae-converged"))
    nae_test::has_double(s, "gain", &out.converged_gain_db);
  (void)t;
  return out;
}

TEST_F(Actuators, SilentGainClampIsLearnedFromTheFrames) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  const CeilingRun clamped = run_dark_scene(this, 12.0);
  ASSERT_FALSE(clamped.ceiling_warnings.empty()) << "the flat gain steps above 12 dB went unnoticed";
  EXPECT_NE(clamped.ceiling_warnings[0].find(": gain above"), std::string::npos)
      << clamped.ceiling_warnings[0];
  ASSERT_GE(clamped.converged_gain_db, 0.0) << "no convergence";
  EXPECT_LE(clamped.converged_gain_db, 12.5)
      << "reports a gain the camera never applied";
  const CeilingRun honest = run_dark_scene(this, 48.0);
  EXPECT_TRUE(honest.ceiling_warnings.empty()) << honest.ceiling_warnings[0];
  ASSERT_GE(honest.converged_gain_db, 0.0) << "no convergence";
}

// A queue deeper than the search's command timeout (the uvcvideo VM test met this
// with an element slower than the camera): the search resends a command whose
// frames have not arrived yet, and a resend must not restart the wait for frames
// captured after it, or no command ever settles.
TEST_F(Actuators, ResendsDoNotStarveAttributionBehindADeepQueue) {
  if (!have_camsimsrc()) GTEST_SKIP() << "camsimsrc not in this build of the plugin";
  parse("camsimsrc is-live=true applied-meta=false control-delay=1 num-buffers=360 "
        "exposure-time=1500 gain=0 ! video/x-raw,format=GRAY8,width=160,height=120,"
        "framerate=60/1 ! queue min-threshold-buffers=40 max-size-buffers=0 max-size-bytes=0 "
        "max-size-time=0 ! noiseawareae name=ae interval=0 ! fakesink sync=false");
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c, 60.0));
  // Each probe waits out the queue (about 43 frames), so a handful of them settle in
  // 360 frames (whether that is enough to converge depends on the search, not on this).
  std::set<guint64> settled_ids;
  for (const GstStructure* s : c.named("noiseawareae")) {
    gboolean settling = TRUE;
    guint64 id = 0;
    if (gst_structure_get_boolean(s, "settling", &settling) && !settling &&
        gst_structure_get_uint64(s, "command-id", &id) && id > 0)
      settled_ids.insert(id);
  }
  EXPECT_GE(settled_ids.size(), 5u) << "commands of the search that settled";
}
