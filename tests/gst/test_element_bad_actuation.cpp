// noiseawareae driving sources whose controls fail (issue 7, item 4): a
// property source that silently refuses values, one whose ranges shrink while
// streaming, one without an exposure property, limits beyond the source's
// range, and the V4L2 actuator on a user-space V4L2 device
// (test_fake_v4l2.cpp) whose ioctls start failing or whose controls vanish,
// and on a closed descriptor.  Expected every time: one warning per kind of
// problem over thousands of frames, analysis and messages go on, and all
// buffers pass within a generous watchdog (nothing blocks the streaming thread).
#include <gst/base/gstpushsrc.h>
#include <linux/videodev2.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <string>

#include "test_element_hostile_util.h"
#include "test_fake_v4l2.h"

namespace {

constexpr int kW = 64, kH = 48;
constexpr double kExposureMax = 200000.0, kGainMax = 30.0;
constexpr double kShrunkExposureMax = 2000.0, kShrunkGainMax = 6.0;

struct BadSrc {
  GstPushSrc parent;
  double exposure_us;
  double gain_db;
  guint refuse;       // 1: exposure writes ignored, 2: gain writes ignored
  guint64 shrink_at;  // frame at which the ranges shrink (0: never)
  guint64 frame;
  guint32 rng;
  gint fd;
  gboolean closed_fd;
  nae_test::FakeV4l2* fake;
};
struct BadSrcClass {
  GstPushSrcClass parent_class;
};

enum { PROP_0, PROP_EXPOSURE, PROP_GAIN, PROP_REFUSE, PROP_SHRINK_AT, PROP_DEVICE_FD, PROP_CLOSED_FD };

BadSrc* bad_of(gpointer p) { return reinterpret_cast<BadSrc*>(p); }

void bad_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  BadSrc* s = bad_of(object);
  GST_OBJECT_LOCK(s);
  switch (id) {
    case PROP_EXPOSURE:
      if ((s->refuse & 1) == 0) s->exposure_us = g_value_get_double(value);
      break;
    case PROP_GAIN:
      if ((s->refuse & 2) == 0) s->gain_db = g_value_get_double(value);
      break;
    case PROP_REFUSE: s->refuse = g_value_get_uint(value); break;
    case PROP_SHRINK_AT: s->shrink_at = g_value_get_uint64(value); break;
    case PROP_CLOSED_FD: s->closed_fd = g_value_get_boolean(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(s);
}

void bad_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  BadSrc* s = bad_of(object);
  GST_OBJECT_LOCK(s);
  switch (id) {
    case PROP_EXPOSURE: g_value_set_double(value, s->exposure_us); break;
    case PROP_GAIN: g_value_set_double(value, s->gain_db); break;
    case PROP_REFUSE: g_value_set_uint(value, s->refuse); break;
    case PROP_SHRINK_AT: g_value_set_uint64(value, s->shrink_at); break;
    case PROP_DEVICE_FD: g_value_set_int(value, s->fd); break;
    case PROP_CLOSED_FD: g_value_set_boolean(value, s->closed_fd); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(s);
}

// The exposure and gain pspecs of `object`'s class (NULL when it has none).
GParamSpecDouble* double_pspec(gpointer object, const char* name) {
  GParamSpec* p = g_object_class_find_property(G_OBJECT_GET_CLASS(object), name);
  return p != nullptr && G_IS_PARAM_SPEC_DOUBLE(p) ? G_PARAM_SPEC_DOUBLE(p) : nullptr;
}

GstFlowReturn bad_create(GstPushSrc* push, GstBuffer** out) {
  BadSrc* s = bad_of(push);
  GST_OBJECT_LOCK(s);
  const guint64 n = s->frame++;
  if (s->shrink_at != 0 && n == s->shrink_at) {
    // Like a driver whose exposure limit follows the frame rate: the ranges
    // change under the element, on the streaming thread.
    if (GParamSpecDouble* e = double_pspec(s, "exposure")) e->maximum = kShrunkExposureMax;
    if (GParamSpecDouble* g = double_pspec(s, "gain")) g->maximum = kShrunkGainMax;
    s->exposure_us = std::min(s->exposure_us, kShrunkExposureMax);
    s->gain_db = std::min(s->gain_db, kShrunkGainMax);
  }
  double exposure_us = s->exposure_us, gain_db = s->gain_db;
  if (s->fake != nullptr) {
    exposure_us = 100.0 * s->fake->value(V4L2_CID_EXPOSURE_ABSOLUTE);
    gain_db = 0.1 * s->fake->value(V4L2_CID_GAIN);
  }
  guint32 rng = s->rng;
  GST_OBJECT_UNLOCK(s);
  const double glin = std::pow(10.0, gain_db / 20.0);
  const double k = exposure_us / 10000.0 * glin;
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, kW * kH, nullptr);
  GstMapInfo map;
  gst_buffer_map(buf, &map, GST_MAP_WRITE);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      rng = rng * 1664525u + 1013904223u;
      const double scene = 20.0 + 40.0 * (((x / 8) + (y / 8)) % 2) + 0.5 * x;
      const double noise = (static_cast<int>(rng >> 28) - 8) * 0.5 * glin;
      map.data[y * kW + x] = static_cast<guint8>(std::clamp(scene * k + noise, 0.0, 255.0));
    }
  gst_buffer_unmap(buf, &map);
  GST_OBJECT_LOCK(s);
  s->rng = rng;
  GST_OBJECT_UNLOCK(s);
  GST_BUFFER_PTS(buf) = gst_util_uint64_scale(n, GST_SECOND, 30);
  GST_BUFFER_DURATION(buf) = GST_SECOND / 30;
  *out = buf;
  return GST_FLOW_OK;
}

void bad_finalize(GObject* object) {
  BadSrc* s = bad_of(object);
  delete s->fake;
  if (s->fd >= 0 && !s->closed_fd) close(s->fd);
  G_OBJECT_CLASS(g_type_class_peek(GST_TYPE_PUSH_SRC))->finalize(object);
}

// The fake device is opened at start (like v4l2src opens its device at READY).
gboolean bad_start(GstBaseSrc* base) {
  BadSrc* s = bad_of(base);
  if (g_object_class_find_property(G_OBJECT_GET_CLASS(s), "device-fd") == nullptr) return TRUE;
  GST_OBJECT_LOCK(s);
  if (s->fd < 0) {
    s->fd = open("/dev/null", O_RDWR | O_CLOEXEC);
    if (s->closed_fd) {
      close(s->fd);  // the number stays: ioctls on it give EBADF (or hit another file)
    } else {
      s->fake = new nae_test::FakeV4l2();
      s->fake->attach(s->fd);
    }
  }
  GST_OBJECT_UNLOCK(s);
  return TRUE;
}

void common_class_init(gpointer klass) {
  GObjectClass* oc = G_OBJECT_CLASS(klass);
  oc->set_property = bad_set_property;
  oc->get_property = bad_get_property;
  oc->finalize = bad_finalize;
  GstElementClass* ec = GST_ELEMENT_CLASS(klass);
  GstCaps* caps = gst_caps_from_string("video/x-raw,format=GRAY8,width=64,height=48,framerate=30/1");
  gst_element_class_add_pad_template(ec, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(ec, "bad camera", "Source/Video", "test", "tests");
  GST_PUSH_SRC_CLASS(klass)->create = bad_create;
  GST_BASE_SRC_CLASS(klass)->start = bad_start;
  const auto rw = static_cast<GParamFlags>(G_PARAM_READWRITE | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(oc, PROP_REFUSE,
      g_param_spec_uint("refuse", "refuse", "1: exposure, 2: gain writes ignored", 0, 3, 0, rw));
  g_object_class_install_property(oc, PROP_SHRINK_AT,
      g_param_spec_uint64("shrink-at", "shrink", "frame", 0, G_MAXUINT64, 0, rw));
}

void common_init(BadSrc* s) {
  s->exposure_us = 10000.0;
  s->gain_db = 0.0;
  s->rng = 4242u;
  s->fd = -1;
  gst_base_src_set_format(GST_BASE_SRC(s), GST_FORMAT_TIME);
  // Ranges are per class: undo what an earlier shrink-at did.
  if (GParamSpecDouble* e = double_pspec(s, "exposure")) e->maximum = kExposureMax;
  if (GParamSpecDouble* g = double_pspec(s, "gain")) g->maximum = kGainMax;
}

void install_exposure(GObjectClass* oc) {
  const auto rw = static_cast<GParamFlags>(G_PARAM_READWRITE | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(oc, PROP_EXPOSURE,
      g_param_spec_double("exposure", "exposure", "us", 10.0, kExposureMax, 10000.0, rw));
}
void install_gain(GObjectClass* oc) {
  const auto rw = static_cast<GParamFlags>(G_PARAM_READWRITE | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(oc, PROP_GAIN,
      g_param_spec_double("gain", "gain", "dB", 0.0, kGainMax, 0.0, rw));
}

}  // namespace

typedef BadSrc NaeBadPropSrc;
typedef BadSrcClass NaeBadPropSrcClass;
G_DEFINE_TYPE(NaeBadPropSrc, nae_bad_prop_src, GST_TYPE_PUSH_SRC)
typedef BadSrc NaeGainOnlySrc;
typedef BadSrcClass NaeGainOnlySrcClass;
G_DEFINE_TYPE(NaeGainOnlySrc, nae_gain_only_src, GST_TYPE_PUSH_SRC)
typedef BadSrc NaeFakeV4l2Src;
typedef BadSrcClass NaeFakeV4l2SrcClass;
G_DEFINE_TYPE(NaeFakeV4l2Src, nae_fake_v4l2_src, GST_TYPE_PUSH_SRC)

static void nae_bad_prop_src_class_init(NaeBadPropSrcClass* klass) {
  common_class_init(klass);
  install_exposure(G_OBJECT_CLASS(klass));
  install_gain(G_OBJECT_CLASS(klass));
}
static void nae_bad_prop_src_init(NaeBadPropSrc* s) { common_init(s); }
static void nae_gain_only_src_class_init(NaeGainOnlySrcClass* klass) {
  common_class_init(klass);
  install_gain(G_OBJECT_CLASS(klass));
}
static void nae_gain_only_src_init(NaeGainOnlySrc* s) { common_init(s); }
static void nae_fake_v4l2_src_class_init(NaeFakeV4l2SrcClass* klass) {
  common_class_init(klass);
  GObjectClass* oc = G_OBJECT_CLASS(klass);
  g_object_class_install_property(oc, PROP_DEVICE_FD,
      g_param_spec_int("device-fd", "fd", "fd", -1, G_MAXINT, -1, G_PARAM_READABLE));
  g_object_class_install_property(oc, PROP_CLOSED_FD,
      g_param_spec_boolean("closed-fd", "closed", "report a closed descriptor", FALSE,
                           G_PARAM_READWRITE));
}
static void nae_fake_v4l2_src_init(NaeFakeV4l2Src* s) { common_init(s); }

namespace {

using nae_test::Collected;

class BadActuation : public nae_test::PipelineTest {
 protected:
  void SetUp() override {
    PipelineTest::SetUp();
    static bool registered = false;
    if (!registered) {
      gst_element_register(nullptr, "naebadpropsrc", GST_RANK_NONE, nae_bad_prop_src_get_type());
      gst_element_register(nullptr, "naegainonlysrc", GST_RANK_NONE, nae_gain_only_src_get_type());
      gst_element_register(nullptr, "naefakev4l2src", GST_RANK_NONE, nae_fake_v4l2_src_get_type());
      registered = true;
    }
  }
  // Runs `desc` to EOS within a watchdog that allows ~10 ms per frame on a
  // loaded machine (the frames take well under 1 ms each).
  Collected run(const std::string& desc, int frames) {
    parse(desc);
    Collected c;
    EXPECT_TRUE(nae_test::run_to_eos(pipeline_, &c, 30.0 + frames * 0.01))
        << "the stream did not reach EOS in time: " << (c.errors.empty() ? "" : c.errors[0]);
    EXPECT_TRUE(c.errors.empty()) << c.errors[0];
    EXPECT_EQ(c.named("noiseawareae").size(), static_cast<std::size_t>(frames));
    for (auto* s : c.named("noiseawareae")) EXPECT_TRUE(nae_test::finite_message(s));
    return c;
  }
  nae_test::FakeV4l2* fake(const char* name) {
    GstElement* e = by_name(name);
    nae_test::FakeV4l2* f = bad_of(e)->fake;
    gst_object_unref(e);
    return f;
  }
  static bool mentions(const Collected& c, const char* text) {
    return nae_test::all_warnings(c).find(text) != std::string::npos;
  }
};

constexpr int kFrames = 3000;

TEST_F(BadActuation, RefusedExposureIsWarnedAboutOnce) {
  Collected c = run("naebadpropsrc name=cam refuse=1 num-buffers=" + std::to_string(kFrames) +
                        " ! noiseawareae name=ae interval=0 ! fakesink sync=false",
                    kFrames);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 1) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "did not take exposure 'exposure'")) << nae_test::all_warnings(c);
  // The frames are labelled with what the source really used, never the command.
  bool gain_moved = false;
  for (auto* s : c.named("noiseawareae")) {
    double e = 0.0, g = 0.0;
    nae_test::has_double(s, "exposure-time", &e);
    nae_test::has_double(s, "gain", &g);
    EXPECT_DOUBLE_EQ(e, 10000.0);
    if (g > 0.5) gain_moved = true;
  }
  EXPECT_TRUE(gain_moved) << "the gain, which works, was not driven";
  EXPECT_NE(string_prop("ae", "state"), "analyzing");
}

TEST_F(BadActuation, SourceRefusingEverythingKeepsBeingAnalysed) {
  Collected c = run("naebadpropsrc name=cam refuse=3 num-buffers=" + std::to_string(kFrames) +
                        " ! noiseawareae name=ae interval=0 ! fakesink sync=false",
                    kFrames);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 1) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "did not take")) << nae_test::all_warnings(c);
}

TEST_F(BadActuation, RangesShrinkingWhileStreamingNarrowTheSearch) {
  constexpr int kShrinkAt = 60;
  Collected c = run("naebadpropsrc name=cam shrink-at=" + std::to_string(kShrinkAt) +
                        " num-buffers=1500 ! noiseawareae name=ae interval=0 ! fakesink sync=false",
                    1500);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 1) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "control range changed")) << nae_test::all_warnings(c);
  int checked = 0;
  for (auto* s : c.named("noiseawareae")) {
    guint64 frame = 0;
    nae_test::has_uint64(s, "frame", &frame);
    // A few frames after the change may still carry the values set before it.
    if (frame < kShrinkAt + 20) continue;
    double e = 0.0, g = 0.0;
    nae_test::has_double(s, "exposure-time", &e);
    nae_test::has_double(s, "gain", &g);
    EXPECT_LE(e, kShrunkExposureMax + 1e-6) << "frame " << frame;
    EXPECT_LE(g, kShrunkGainMax + 1e-6) << "frame " << frame;
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST_F(BadActuation, SourceWithoutExposureIsDrivenOnGainOnly) {
  Collected c = run("naegainonlysrc name=cam num-buffers=600 ! noiseawareae name=ae interval=0 ! "
                    "fakesink sync=false",
                    600);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 0) << nae_test::all_warnings(c);
  EXPECT_EQ(string_prop("ae", "actuator"), "properties");
  auto m = c.named("noiseawareae");
  double e0 = -1.0;
  nae_test::has_double(m.front(), "exposure-time", &e0);
  bool gain_moved = false;
  for (auto* s : m) {
    double e = 0.0, g = 0.0;
    nae_test::has_double(s, "exposure-time", &e);
    nae_test::has_double(s, "gain", &g);
    EXPECT_DOUBLE_EQ(e, e0) << "exposure cannot be driven: it must stay pinned";
    if (g > 0.5) gain_moved = true;
  }
  EXPECT_TRUE(gain_moved);
}

TEST_F(BadActuation, LimitsBeyondTheSourceAreClampedWithOneWarningEach) {
  Collected c = run("naebadpropsrc name=cam num-buffers=1500 ! noiseawareae name=ae interval=0 "
                    "gain-max=40 exposure-min=1 ! fakesink sync=false",
                    1500);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 2) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "gain-max 40 dB is above the source's maximum 30 dB"))
      << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "exposure-min 1 us is below the source's minimum 10 us"))
      << nae_test::all_warnings(c);
  for (auto* s : c.named("noiseawareae")) {
    double e = 0.0, g = 0.0;
    nae_test::has_double(s, "exposure-time", &e);
    nae_test::has_double(s, "gain", &g);
    EXPECT_LE(g, kGainMax);
    EXPECT_GE(e, 10.0);
  }
}

GstPadProbeReturn remove_controls_at_40(GstPad* pad, GstPadProbeInfo*, gpointer) {
  GstElement* src = gst_pad_get_parent_element(pad);
  BadSrc* s = bad_of(src);
  if (s->frame == 40 && s->fake != nullptr) s->fake->remove_controls();
  gst_object_unref(src);
  return GST_PAD_PROBE_OK;
}

TEST_F(BadActuation, V4l2DeviceWorksWhenItsIoctlsDo) {
  Collected c = run("naefakev4l2src name=cam num-buffers=300 ! noiseawareae name=ae interval=0 ! "
                    "fakesink sync=false",
                    300);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 0) << nae_test::all_warnings(c);
  EXPECT_EQ(string_prop("ae", "actuator"), "v4l2");
  nae_test::FakeV4l2* dev = fake("cam");
  ASSERT_NE(dev, nullptr);
  EXPECT_GT(dev->writes(), 3u);
  EXPECT_EQ(dev->value(V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(dev->value(V4L2_CID_AUTOGAIN), 0);
}

// Nelder-Mead: its search sends more than 12 commands and is still searching at frame 40,
// so the failure lands mid-search (the ladder default converges in about 7).
TEST_F(BadActuation, V4l2SetFailingMidStreamWarnsOnce) {
  parse("naefakev4l2src name=cam num-buffers=" + std::to_string(kFrames) +
        " ! noiseawareae name=ae interval=0 controller=nelder-mead ! fakesink sync=false");
  ASSERT_TRUE(set_state(GST_STATE_PAUSED));  // the device is open from here
  nae_test::FakeV4l2* dev = fake("cam");
  ASSERT_NE(dev, nullptr);
  dev->fail_set_after(12, EIO);
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c, 30.0 + kFrames * 0.01));
  EXPECT_EQ(c.named("noiseawareae").size(), static_cast<std::size_t>(kFrames));
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 1) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "VIDIOC_S_EXT_CTRLS failed")) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, g_strerror(EIO))) << nae_test::all_warnings(c);
  EXPECT_GT(dev->set_calls(), 12u) << "the failure was never reached";
  for (auto* s : c.named("noiseawareae")) EXPECT_TRUE(nae_test::finite_message(s));
}

// Nelder-Mead: its search sends more than 12 commands and is still searching at frame 40,
// so the failure lands mid-search (the ladder default converges in about 7).
TEST_F(BadActuation, V4l2ControlsVanishingMidStreamWarnOnce) {
  parse("naefakev4l2src name=cam num-buffers=" + std::to_string(kFrames) +
        " ! noiseawareae name=ae interval=0 controller=nelder-mead ! fakesink sync=false");
  GstElement* cam = by_name("cam");
  GstPad* pad = gst_element_get_static_pad(cam, "src");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, remove_controls_at_40, nullptr, nullptr);
  gst_object_unref(pad);
  gst_object_unref(cam);
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c, 30.0 + kFrames * 0.01));
  EXPECT_EQ(c.named("noiseawareae").size(), static_cast<std::size_t>(kFrames));
  // A failing write and a failing read are two kinds of problem: at most one warning each.
  const int n = nae_test::warnings_from(c, "ae");
  EXPECT_GE(n, 1) << "the vanished controls were not reported";
  EXPECT_LE(n, 2) << nae_test::all_warnings(c);
  for (auto* s : c.named("noiseawareae")) EXPECT_TRUE(nae_test::finite_message(s));
}

TEST_F(BadActuation, V4l2ReadBackFailingWarnsOnce) {
  parse("naefakev4l2src name=cam num-buffers=1000 ! noiseawareae name=ae interval=0 ! "
        "fakesink sync=false");
  ASSERT_TRUE(set_state(GST_STATE_PAUSED));
  nae_test::FakeV4l2* dev = fake("cam");
  ASSERT_NE(dev, nullptr);
  dev->fail_get(true, EIO);
  Collected c;
  ASSERT_TRUE(nae_test::run_to_eos(pipeline_, &c, 40.0));
  EXPECT_EQ(c.named("noiseawareae").size(), 1000u);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 1) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "VIDIOC_G_EXT_CTRLS failed")) << nae_test::all_warnings(c);
}

TEST_F(BadActuation, V4l2OnAClosedDescriptorDegradesWithOneWarning) {
  Collected c = run("naefakev4l2src name=cam closed-fd=true num-buffers=500 ! noiseawareae "
                    "name=ae interval=0 ! fakesink sync=false",
                    500);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 1) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "analysing only")) << nae_test::all_warnings(c);
  EXPECT_EQ(string_prop("ae", "state"), "analyzing");
}

TEST_F(BadActuation, V4l2LimitBeyondTheDeviceIsClampedWithOneWarning) {
  Collected c = run("naefakev4l2src name=cam num-buffers=1500 ! noiseawareae name=ae interval=0 "
                    "exposure-max=1000000 ! video/x-raw,framerate=30/1 ! fakesink sync=false",
                    1500);
  EXPECT_EQ(nae_test::warnings_from(c, "ae"), 1) << nae_test::all_warnings(c);
  EXPECT_TRUE(mentions(c, "exposure-max 1e+06 us is above the source's maximum 500000 us"))
      << nae_test::all_warnings(c);
  // The device answers ERANGE to any value outside its range: none was sent.
  EXPECT_FALSE(mentions(c, "Numerical result out of range")) << nae_test::all_warnings(c);
}

}  // namespace
