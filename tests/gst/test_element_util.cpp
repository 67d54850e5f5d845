#include "test_element_util.h"

#include <gtest/gtest.h>

#include <gst/base/gstpushsrc.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>

namespace {

constexpr int kW = 64, kH = 48;

struct NaeTestSrc {
  GstPushSrc parent;
  double exposure_us;
  double gain_db;
  gboolean ae_enable;
  gint exposure_mode;  // 0 auto, 1 manual
  gint gain_mode;
  gint exposure_auto;  // 0 off, 1 once, 2 continuous
  gint gain_auto;
  guint writes;
  guint64 frame;
  guint32 rng;
  gchar* camera_name;
  gint fd;  // naetestfdsrc: /dev/null, not a V4L2 device
};
struct NaeTestSrcClass {
  GstPushSrcClass parent_class;
};

enum {
  PROP_0,
  PROP_CAMERA_NAME,
  PROP_EXPOSURE_TIME,
  PROP_ANALOGUE_GAIN,
  PROP_AE_ENABLE,
  PROP_EXPOSURE_TIME_MODE,
  PROP_ANALOGUE_GAIN_MODE,
  PROP_EXPOSURE,
  PROP_GAIN,
  PROP_EXPOSURE_AUTO,
  PROP_GAIN_AUTO,
  PROP_WRITES,
  PROP_DEVICE_FD,
};

GType mode_type() {
  static GType t = 0;
  static const GEnumValue v[] = {{0, "Auto", "auto"}, {1, "Manual", "manual"}, {0, nullptr, nullptr}};
  if (g_once_init_enter(&t)) g_once_init_leave(&t, g_enum_register_static("NaeTestMode", v));
  return t;
}
GType auto_type() {
  static GType t = 0;
  static const GEnumValue v[] = {
      {0, "Off", "off"}, {1, "Once", "once"}, {2, "Continuous", "continuous"}, {0, nullptr, nullptr}};
  if (g_once_init_enter(&t)) g_once_init_leave(&t, g_enum_register_static("NaeTestAuto", v));
  return t;
}

NaeTestSrc* src_of(gpointer p) { return reinterpret_cast<NaeTestSrc*>(p); }

void test_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  NaeTestSrc* s = src_of(object);
  GST_OBJECT_LOCK(s);
  switch (id) {
    case PROP_CAMERA_NAME:
      g_free(s->camera_name);
      s->camera_name = g_value_dup_string(value);
      break;
    case PROP_EXPOSURE_TIME: s->exposure_us = g_value_get_int(value); ++s->writes; break;
    case PROP_ANALOGUE_GAIN:
      s->gain_db = 20.0 * std::log10(std::max(1.0f, g_value_get_float(value)));
      ++s->writes;
      break;
    case PROP_AE_ENABLE: s->ae_enable = g_value_get_boolean(value); break;
    // Like libcamerasrc 0.7.1 on a UVC camera: a mode set once the source has
    // started never reaches the camera (tests/vm/run-libcamera.sh found it).
    case PROP_EXPOSURE_TIME_MODE:
      if (!GST_OBJECT_FLAG_IS_SET(s, GST_BASE_SRC_FLAG_STARTED)) s->exposure_mode = g_value_get_enum(value);
      break;
    case PROP_ANALOGUE_GAIN_MODE:
      if (!GST_OBJECT_FLAG_IS_SET(s, GST_BASE_SRC_FLAG_STARTED)) s->gain_mode = g_value_get_enum(value);
      break;
    case PROP_EXPOSURE: s->exposure_us = g_value_get_double(value); ++s->writes; break;
    case PROP_GAIN: s->gain_db = g_value_get_double(value); ++s->writes; break;
    case PROP_EXPOSURE_AUTO: s->exposure_auto = g_value_get_enum(value); break;
    case PROP_GAIN_AUTO: s->gain_auto = g_value_get_enum(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(s);
}

void test_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  NaeTestSrc* s = src_of(object);
  GST_OBJECT_LOCK(s);
  switch (id) {
    case PROP_CAMERA_NAME: g_value_set_string(value, s->camera_name); break;
    case PROP_EXPOSURE_TIME: g_value_set_int(value, static_cast<gint>(std::lround(s->exposure_us))); break;
    case PROP_ANALOGUE_GAIN:
      g_value_set_float(value, static_cast<gfloat>(std::pow(10.0, s->gain_db / 20.0)));
      break;
    case PROP_AE_ENABLE: g_value_set_boolean(value, s->ae_enable); break;
    case PROP_EXPOSURE_TIME_MODE: g_value_set_enum(value, s->exposure_mode); break;
    case PROP_ANALOGUE_GAIN_MODE: g_value_set_enum(value, s->gain_mode); break;
    case PROP_EXPOSURE: g_value_set_double(value, s->exposure_us); break;
    case PROP_GAIN: g_value_set_double(value, s->gain_db); break;
    case PROP_EXPOSURE_AUTO: g_value_set_enum(value, s->exposure_auto); break;
    case PROP_GAIN_AUTO: g_value_set_enum(value, s->gain_auto); break;
    case PROP_WRITES: g_value_set_uint(value, s->writes); break;
    case PROP_DEVICE_FD: g_value_set_int(value, s->fd); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(s);
}

// A textured scene; brightness ~ exposure x linear gain, noise ~ gain.
GstFlowReturn test_create(GstPushSrc* push, GstBuffer** out) {
  NaeTestSrc* s = src_of(push);
  GST_OBJECT_LOCK(s);
  const double glin = std::pow(10.0, s->gain_db / 20.0);
  const double k = s->exposure_us / 10000.0 * glin;
  const guint64 n = s->frame++;
  guint32 rng = s->rng;
  GST_OBJECT_UNLOCK(s);
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, kW * kH, nullptr);
  GstMapInfo map;
  gst_buffer_map(buf, &map, GST_MAP_WRITE);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      rng = rng * 1664525u + 1013904223u;
      const double scene = 20.0 + 40.0 * (((x / 8) + (y / 8)) % 2) + 0.5 * x;
      const double noise = (static_cast<int>(rng >> 28) - 8) * 0.5 * glin;
      map.data[y * kW + x] = static_cast<guint8>(std::clamp(scene * k + noise, 0.0, 255.0));
    }
  }
  gst_buffer_unmap(buf, &map);
  GST_OBJECT_LOCK(s);
  s->rng = rng;
  GST_OBJECT_UNLOCK(s);
  GST_BUFFER_PTS(buf) = gst_util_uint64_scale(n, GST_SECOND, 30);
  GST_BUFFER_DURATION(buf) = gst_util_uint64_scale(n + 1, GST_SECOND, 30) - GST_BUFFER_PTS(buf);
  GST_BUFFER_OFFSET(buf) = n;
  *out = buf;
  return GST_FLOW_OK;
}

void test_finalize(GObject* object);

void base_class_init(gpointer klass) {
  GObjectClass* oc = G_OBJECT_CLASS(klass);
  oc->set_property = test_set_property;
  oc->get_property = test_get_property;
  oc->finalize = test_finalize;
  GstElementClass* ec = GST_ELEMENT_CLASS(klass);
  GstCaps* caps = gst_caps_from_string("video/x-raw,format=GRAY8,width=64,height=48,framerate=30/1");
  gst_element_class_add_pad_template(ec, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(ec, "test camera", "Source/Video", "test", "tests");
  GST_PUSH_SRC_CLASS(klass)->create = test_create;
  g_object_class_install_property(oc, PROP_WRITES,
      g_param_spec_uint("control-writes", "writes", "writes", 0, G_MAXUINT, 0, G_PARAM_READABLE));
}

void base_init(NaeTestSrc* s) {
  s->exposure_us = 10000.0;
  s->gain_db = 0.0;
  s->ae_enable = TRUE;
  s->exposure_auto = s->gain_auto = 2;
  s->rng = 12345u;
  s->fd = -1;
  gst_base_src_set_format(GST_BASE_SRC(s), GST_FORMAT_TIME);
}

}  // namespace

typedef NaeTestSrc NaeTestLibcam04Src;
typedef NaeTestSrcClass NaeTestLibcam04SrcClass;
G_DEFINE_TYPE(NaeTestLibcam04Src, nae_test_libcam04_src, GST_TYPE_PUSH_SRC)
typedef NaeTestSrc NaeTestLibcam05Src;
typedef NaeTestSrcClass NaeTestLibcam05SrcClass;
G_DEFINE_TYPE(NaeTestLibcam05Src, nae_test_libcam05_src, nae_test_libcam04_src_get_type())
typedef NaeTestSrc NaeTestPropSrc;
typedef NaeTestSrcClass NaeTestPropSrcClass;
G_DEFINE_TYPE(NaeTestPropSrc, nae_test_prop_src, GST_TYPE_PUSH_SRC)
typedef NaeTestSrc NaeTestFdSrc;
typedef NaeTestSrcClass NaeTestFdSrcClass;
G_DEFINE_TYPE(NaeTestFdSrc, nae_test_fd_src, GST_TYPE_PUSH_SRC)

namespace {
void test_finalize(GObject* object) {
  g_free(src_of(object)->camera_name);
  if (src_of(object)->fd >= 0) close(src_of(object)->fd);
  // Chain to GstPushSrc's finalize whatever the concrete type.
  GObjectClass* push = G_OBJECT_CLASS(g_type_class_peek(GST_TYPE_PUSH_SRC));
  push->finalize(object);
}
}  // namespace

static void nae_test_libcam04_src_class_init(NaeTestLibcam04SrcClass* klass) {
  base_class_init(klass);
  GObjectClass* oc = G_OBJECT_CLASS(klass);
  const auto rw = static_cast<GParamFlags>(G_PARAM_READWRITE | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(oc, PROP_CAMERA_NAME,
      g_param_spec_string("camera-name", "camera", "camera", nullptr, rw));
  g_object_class_install_property(oc, PROP_EXPOSURE_TIME,
      g_param_spec_int("exposure-time", "exposure", "us", 1, 1000000, 10000, rw));
  g_object_class_install_property(oc, PROP_ANALOGUE_GAIN,
      g_param_spec_float("analogue-gain", "gain", "linear", 1.0f, 16.0f, 1.0f, rw));
  g_object_class_install_property(oc, PROP_AE_ENABLE,
      g_param_spec_boolean("ae-enable", "ae", "ae", TRUE, rw));
}
static void nae_test_libcam04_src_init(NaeTestLibcam04Src* s) { base_init(s); }

static void nae_test_libcam05_src_class_init(NaeTestLibcam05SrcClass* klass) {
  GObjectClass* oc = G_OBJECT_CLASS(klass);
  oc->set_property = test_set_property;
  oc->get_property = test_get_property;
  const auto rw = static_cast<GParamFlags>(G_PARAM_READWRITE | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(oc, PROP_EXPOSURE_TIME_MODE,
      g_param_spec_enum("exposure-time-mode", "mode", "mode", mode_type(), 0, rw));
  g_object_class_install_property(oc, PROP_ANALOGUE_GAIN_MODE,
      g_param_spec_enum("analogue-gain-mode", "mode", "mode", mode_type(), 0, rw));
}
static void nae_test_libcam05_src_init(NaeTestLibcam05Src* /*s*/) {}

static void nae_test_prop_src_class_init(NaeTestPropSrcClass* klass) {
  base_class_init(klass);
  GObjectClass* oc = G_OBJECT_CLASS(klass);
  const auto rw = static_cast<GParamFlags>(G_PARAM_READWRITE | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(oc, PROP_EXPOSURE,
      g_param_spec_double("exposure", "exposure", "us", 10.0, 200000.0, 10000.0, rw));
  g_object_class_install_property(oc, PROP_GAIN,
      g_param_spec_double("gain", "gain", "dB", 0.0, 30.0, 0.0, rw));
  g_object_class_install_property(oc, PROP_EXPOSURE_AUTO,
      g_param_spec_enum("exposure-auto", "auto", "auto", auto_type(), 2, rw));
  g_object_class_install_property(oc, PROP_GAIN_AUTO,
      g_param_spec_enum("gain-auto", "auto", "auto", auto_type(), 2, rw));
}
static void nae_test_prop_src_init(NaeTestPropSrc* s) { base_init(s); }

static void nae_test_fd_src_class_init(NaeTestFdSrcClass* klass) {
  base_class_init(klass);
  g_object_class_install_property(G_OBJECT_CLASS(klass), PROP_DEVICE_FD,
      g_param_spec_int("device-fd", "fd", "fd", -1, G_MAXINT, -1, G_PARAM_READABLE));
}
static void nae_test_fd_src_init(NaeTestFdSrc* s) {
  base_init(s);
  s->fd = open("/dev/null", O_RDWR | O_CLOEXEC);
}

namespace nae_test {

void init_gstreamer() {
  static std::once_flag once;
  std::call_once(once, [] {
    gst_init(nullptr, nullptr);
    register_fake_sources();
  });
}

bool plugin_available() {
  GstElementFactory* f = gst_element_factory_find("noiseawareae");
  if (f == nullptr) return false;
  gst_object_unref(f);
  return true;
}

void register_fake_sources() {
  gst_element_register(nullptr, "naetestlibcam04src", GST_RANK_NONE, nae_test_libcam04_src_get_type());
  gst_element_register(nullptr, "naetestlibcam05src", GST_RANK_NONE, nae_test_libcam05_src_get_type());
  gst_element_register(nullptr, "naetestpropsrc", GST_RANK_NONE, nae_test_prop_src_get_type());
  gst_element_register(nullptr, "naetestfdsrc", GST_RANK_NONE, nae_test_fd_src_get_type());
}

Collected& Collected::operator=(Collected&& o) noexcept {
  if (this != &o) {
    for (GstStructure* s : elements) gst_structure_free(s);
    elements = std::move(o.elements);
    o.elements.clear();
    warnings = std::move(o.warnings);
    errors = std::move(o.errors);
    eos = o.eos;
  }
  return *this;
}

Collected::~Collected() {
  for (GstStructure* s : elements) gst_structure_free(s);
}

std::vector<const GstStructure*> Collected::named(const char* name) const {
  std::vector<const GstStructure*> out;
  for (GstStructure* s : elements)
    if (gst_structure_has_name(s, name)) out.push_back(s);
  return out;
}

namespace {
void take(GstMessage* msg, Collected* out) {
  switch (GST_MESSAGE_TYPE(msg)) {
    case GST_MESSAGE_ELEMENT:
      if (const GstStructure* s = gst_message_get_structure(msg))
        out->elements.push_back(gst_structure_copy(s));
      break;
    case GST_MESSAGE_WARNING:
    case GST_MESSAGE_ERROR: {
      GError* err = nullptr;
      gchar* dbg = nullptr;
      if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_WARNING)
        gst_message_parse_warning(msg, &err, &dbg);
      else
        gst_message_parse_error(msg, &err, &dbg);
      std::string text = std::string(GST_OBJECT_NAME(GST_MESSAGE_SRC(msg))) + ": " +
                         (err ? err->message : "");
      (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_WARNING ? out->warnings : out->errors).push_back(text);
      g_clear_error(&err);
      g_free(dbg);
      break;
    }
    case GST_MESSAGE_EOS: out->eos = true; break;
    default: break;
  }
}
}  // namespace

void drain_bus(GstBus* bus, Collected* out) {
  while (GstMessage* msg = gst_bus_pop(bus)) {
    take(msg, out);
    gst_message_unref(msg);
  }
}

bool run_description(const std::string& desc, Collected* out, double timeout_s) {
  GError* err = nullptr;
  GstElement* pipeline = gst_parse_launch(desc.c_str(), &err);
  if (pipeline == nullptr) {
    ADD_FAILURE() << desc << ": " << (err ? err->message : "parse failed");
    g_clear_error(&err);
    return false;
  }
  g_clear_error(&err);  // a recoverable parse warning
  const bool eos = run_to_eos(pipeline, out, timeout_s);
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(pipeline);
  return eos;
}

bool run_to_eos(GstElement* pipeline, Collected* out, double timeout_s) {
  GstBus* bus = gst_element_get_bus(pipeline);
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  const gint64 deadline = g_get_monotonic_time() + static_cast<gint64>(timeout_s * 1e6);
  bool done = false;
  while (!done && g_get_monotonic_time() < deadline) {
    GstMessage* msg = gst_bus_timed_pop(bus, 100 * GST_MSECOND);
    if (msg == nullptr) continue;
    take(msg, out);
    done = GST_MESSAGE_TYPE(msg) == GST_MESSAGE_EOS || GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR;
    gst_message_unref(msg);
  }
  gst_object_unref(bus);
  return out->eos;
}

GstBuffer* make_frame(GstVideoFormat format, int width, int height, int (*pattern)(int, int)) {
  GstVideoInfo info;
  gst_video_info_set_format(&info, format, static_cast<guint>(width), static_cast<guint>(height));
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, GST_VIDEO_INFO_SIZE(&info), nullptr);
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &info, buf, GST_MAP_WRITE)) return buf;
  // Everything that is not luma (chroma, padding, alpha-less x bytes) gets 233.
  for (guint p = 0; p < GST_VIDEO_FRAME_N_PLANES(&frame); ++p) {
    auto* d = static_cast<guint8*>(GST_VIDEO_FRAME_PLANE_DATA(&frame, p));
    const int rows = GST_VIDEO_FRAME_COMP_HEIGHT(&frame, p);
    std::fill(d, d + static_cast<std::ptrdiff_t>(GST_VIDEO_FRAME_PLANE_STRIDE(&frame, p)) * rows,
              static_cast<guint8>(233));
  }
  const bool rgb = GST_VIDEO_INFO_IS_RGB(&info);
  const int comps = rgb ? 3 : 1;
  for (int c = 0; c < comps; ++c) {
    auto* d = static_cast<guint8*>(GST_VIDEO_FRAME_COMP_DATA(&frame, c));
    const int stride = GST_VIDEO_FRAME_COMP_STRIDE(&frame, c);
    const int ps = GST_VIDEO_FRAME_COMP_PSTRIDE(&frame, c);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        guint8* px = d + y * stride + x * ps;
        const auto v = static_cast<guint8>(pattern(x, y));
        if (format == GST_VIDEO_FORMAT_GRAY16_LE) {
          px[0] = 0xAB;  // low byte: must not matter
          px[1] = v;
        } else {
          px[0] = v;
        }
      }
  }
  gst_video_frame_unmap(&frame);
  return buf;
}

void set_props(GstElement* element, const char* props) {
  gchar** parts = g_strsplit(props, " ", -1);
  for (gchar** p = parts; *p != nullptr; ++p) {
    gchar* eq = std::strchr(*p, '=');
    if (eq == nullptr) continue;
    *eq = '\0';
    gst_util_set_object_arg(G_OBJECT(element), *p, eq + 1);
  }
  g_strfreev(parts);
}

bool has_uint64(const GstStructure* s, const char* field, guint64* value) {
  guint64 v = 0;
  if (!gst_structure_get_uint64(s, field, &v)) return false;
  if (value) *value = v;
  return true;
}

std::string enum_nick(GstElement* element, const char* property) {
  GParamSpec* spec = g_object_class_find_property(G_OBJECT_GET_CLASS(element), property);
  if (!spec || !G_IS_PARAM_SPEC_ENUM(spec)) return "";
  gint value = -1;
  g_object_get(element, property, &value, nullptr);
  GEnumClass* k = G_ENUM_CLASS(g_type_class_ref(G_PARAM_SPEC_VALUE_TYPE(spec)));
  const GEnumValue* v = g_enum_get_value(k, value);
  std::string nick = v ? v->value_nick : "?";
  g_type_class_unref(k);
  return nick;
}

bool has_double(const GstStructure* s, const char* field, double* value) {
  double v = 0.0;
  if (!gst_structure_get_double(s, field, &v)) return false;
  if (value) *value = v;
  return std::isfinite(v);
}

int stretched_luma(int v) {
  return static_cast<int>(std::clamp(std::lround((v - 16) * 255.0 / 219.0), 0L, 255L));
}

bool is_yuv_format(const char* format) {
  const GstVideoFormatInfo* info = gst_video_format_get_info(gst_video_format_from_string(format));
  return info != nullptr && GST_VIDEO_FORMAT_INFO_IS_YUV(info);
}

}  // namespace nae_test
