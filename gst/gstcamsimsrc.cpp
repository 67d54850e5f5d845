// camsimsrc: live simulated camera (see gstcamsimsrc.h for how to control it).
#include "gstcamsimsrc.h"

#include <algorithm>
#include <gst/base/gstpushsrc.h>
#include <gst/video/video.h>

#include <cmath>
#include <memory>
#include <new>
#include <string>

#include "nae-applied-meta.h"
#include "sim/camera_simulator.hpp"

GST_DEBUG_CATEGORY_STATIC(camsimsrc_debug);
#define GST_CAT_DEFAULT camsimsrc_debug

namespace {

constexpr GParamFlags kReadWrite =
    static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
constexpr GParamFlags kMutablePlaying =
    static_cast<GParamFlags>(kReadWrite | GST_PARAM_MUTABLE_PLAYING);
constexpr GParamFlags kMutableReady = static_cast<GParamFlags>(kReadWrite | GST_PARAM_MUTABLE_READY);

// The source applies what it is told over this wide range; the controller's own
// limits decide the search.  Exposure is further capped by the frame interval.
constexpr double kExposureMinUs = 1.0;
constexpr double kExposureMaxUs = 10e6;
constexpr double kGainMinDb = 0.0;
constexpr double kGainMaxDb = 48.0;

// Everything the properties set; copied under the object lock.
struct Settings {
  double exposure_us = 10000.0;
  double gain_db = 0.0;
  guint64 command_id = 0;
  std::string scene;
  double scene_brightness = 8.0;  // e-/us for a reflectance-1 pixel at 0 dB
  double illumination = 1.0;
  double full_well_e = 32700.0;
  double read_noise_e = 6.8;
  double dark_current_e_per_s = 10.0;
  int adc_bits = 12;
  nae::sim::ResponseCurve response = nae::sim::ResponseCurve::SRGB;
  guint control_delay = 2;
  double motion_px_per_s = 0.0;
  double flicker_hz = 0.0;
  double flicker_depth = 0.0;
  guint64 seed = 1;
  bool applied_meta = true;  // attach NaeAppliedControlsMeta (off: a camera that reports nothing)
  double max_applied_gain_db = kGainMaxDb;  // higher commands are used as this, silently
};

}  // namespace

struct NaeCamSimSrc {
  GstPushSrc parent;

  // Guarded by the object lock.
  Settings* settings;
  gboolean command_pending;     // a new command waits to be handed to the simulator
  gboolean illumination_dirty;

  // Streaming thread only (and start/stop/set_caps, which do not race it).
  nae::sim::CameraSimulator* sim;
  GstVideoInfo info;
  nae::sim::PixelFormat pixel_format;
  guint64 frame_count;
};

struct NaeCamSimSrcClass {
  GstPushSrcClass parent_class;
  void (*set_controls)(NaeCamSimSrc* self, gdouble exposure_us, gdouble gain_db, guint64 id);
};

G_DEFINE_TYPE(NaeCamSimSrc, nae_cam_sim_src, GST_TYPE_PUSH_SRC)

namespace {

enum {
  PROP_0,
  PROP_EXPOSURE_TIME,
  PROP_GAIN,
  PROP_COMMAND_ID,
  PROP_SCENE,
  PROP_SCENE_BRIGHTNESS,
  PROP_ILLUMINATION,
  PROP_FULL_WELL,
  PROP_READ_NOISE,
  PROP_DARK_CURRENT,
  PROP_ADC_BITS,
  PROP_RESPONSE,
  PROP_CONTROL_DELAY,
  PROP_MOTION,
  PROP_FLICKER_FREQUENCY,
  PROP_FLICKER_DEPTH,
  PROP_SEED,
  PROP_IS_LIVE,
  PROP_APPLIED_META,
  PROP_MAX_APPLIED_GAIN,
};

enum { SIGNAL_SET_CONTROLS, N_SIGNALS };
guint signals[N_SIGNALS];

GType response_curve_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(nae::sim::ResponseCurve::Linear), "Linear (raw sensor values)", "linear"},
      {static_cast<gint>(nae::sim::ResponseCurve::Gamma), "Gamma 1/2.2", "gamma"},
      {static_cast<gint>(nae::sim::ResponseCurve::SRGB), "sRGB transfer curve", "srgb"},
      {0, nullptr, nullptr},
  };
  if (g_once_init_enter(&type)) {
    GType t = g_enum_register_static("NaeCamSimResponse", values);
    g_once_init_leave(&type, t);
  }
  return type;
}

NaeCamSimSrc* self_of(gpointer obj) { return reinterpret_cast<NaeCamSimSrc*>(obj); }

double finite_clamp(double v, double lo, double hi, double fallback) {
  if (!std::isfinite(v)) return fallback;
  return v < lo ? lo : (v > hi ? hi : v);
}

// Called with the object lock held.
void queue_command_locked(NaeCamSimSrc* self) { self->command_pending = TRUE; }

void set_controls_impl(NaeCamSimSrc* self, gdouble exposure_us, gdouble gain_db, guint64 id) {
  GST_OBJECT_LOCK(self);
  Settings& s = *self->settings;
  s.exposure_us = finite_clamp(exposure_us, kExposureMinUs, kExposureMaxUs, s.exposure_us);
  s.gain_db = finite_clamp(gain_db, kGainMinDb, kGainMaxDb, s.gain_db);
  s.command_id = id;
  queue_command_locked(self);
  GST_OBJECT_UNLOCK(self);
  GST_LOG_OBJECT(self, "set-controls %.1f us %.2f dB id %" G_GUINT64_FORMAT, exposure_us, gain_db, id);
}

void set_property(GObject* object, guint prop_id, const GValue* value, GParamSpec* pspec) {
  NaeCamSimSrc* self = self_of(object);
  GST_OBJECT_LOCK(self);
  Settings& s = *self->settings;
  switch (prop_id) {
    case PROP_EXPOSURE_TIME:
      s.exposure_us = g_value_get_double(value);
      queue_command_locked(self);
      break;
    case PROP_GAIN:
      s.gain_db = g_value_get_double(value);
      queue_command_locked(self);
      break;
    case PROP_COMMAND_ID:
      s.command_id = g_value_get_uint64(value);
      queue_command_locked(self);
      break;
    case PROP_SCENE: {
      const gchar* str = g_value_get_string(value);
      s.scene = str ? str : "";
      break;
    }
    case PROP_SCENE_BRIGHTNESS: s.scene_brightness = g_value_get_double(value); break;
    case PROP_ILLUMINATION:
      s.illumination = g_value_get_double(value);
      self->illumination_dirty = TRUE;
      break;
    case PROP_FULL_WELL: s.full_well_e = g_value_get_double(value); break;
    case PROP_READ_NOISE: s.read_noise_e = g_value_get_double(value); break;
    case PROP_DARK_CURRENT: s.dark_current_e_per_s = g_value_get_double(value); break;
    case PROP_ADC_BITS: s.adc_bits = g_value_get_int(value); break;
    case PROP_RESPONSE:
      s.response = static_cast<nae::sim::ResponseCurve>(g_value_get_enum(value));
      break;
    case PROP_CONTROL_DELAY: s.control_delay = g_value_get_uint(value); break;
    case PROP_MOTION: s.motion_px_per_s = g_value_get_double(value); break;
    case PROP_FLICKER_FREQUENCY: s.flicker_hz = g_value_get_double(value); break;
    case PROP_FLICKER_DEPTH: s.flicker_depth = g_value_get_double(value); break;
    case PROP_SEED: s.seed = g_value_get_uint64(value); break;
    case PROP_APPLIED_META: s.applied_meta = g_value_get_boolean(value); break;
    case PROP_MAX_APPLIED_GAIN: s.max_applied_gain_db = g_value_get_double(value); break;
    case PROP_IS_LIVE:
      GST_OBJECT_UNLOCK(self);  // basesrc takes the object lock itself
      gst_base_src_set_live(GST_BASE_SRC(self), g_value_get_boolean(value));
      return;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

void get_property(GObject* object, guint prop_id, GValue* value, GParamSpec* pspec) {
  NaeCamSimSrc* self = self_of(object);
  GST_OBJECT_LOCK(self);
  const Settings& s = *self->settings;
  switch (prop_id) {
    case PROP_EXPOSURE_TIME: g_value_set_double(value, s.exposure_us); break;
    case PROP_GAIN: g_value_set_double(value, s.gain_db); break;
    case PROP_COMMAND_ID: g_value_set_uint64(value, s.command_id); break;
    case PROP_SCENE: g_value_set_string(value, s.scene.c_str()); break;
    case PROP_SCENE_BRIGHTNESS: g_value_set_double(value, s.scene_brightness); break;
    case PROP_ILLUMINATION: g_value_set_double(value, s.illumination); break;
    case PROP_FULL_WELL: g_value_set_double(value, s.full_well_e); break;
    case PROP_READ_NOISE: g_value_set_double(value, s.read_noise_e); break;
    case PROP_DARK_CURRENT: g_value_set_double(value, s.dark_current_e_per_s); break;
    case PROP_ADC_BITS: g_value_set_int(value, s.adc_bits); break;
    case PROP_RESPONSE: g_value_set_enum(value, static_cast<gint>(s.response)); break;
    case PROP_CONTROL_DELAY: g_value_set_uint(value, s.control_delay); break;
    case PROP_MOTION: g_value_set_double(value, s.motion_px_per_s); break;
    case PROP_FLICKER_FREQUENCY: g_value_set_double(value, s.flicker_hz); break;
    case PROP_FLICKER_DEPTH: g_value_set_double(value, s.flicker_depth); break;
    case PROP_SEED: g_value_set_uint64(value, s.seed); break;
    case PROP_APPLIED_META: g_value_set_boolean(value, s.applied_meta); break;
    case PROP_MAX_APPLIED_GAIN: g_value_set_double(value, s.max_applied_gain_db); break;
    case PROP_IS_LIVE:
      GST_OBJECT_UNLOCK(self);
      g_value_set_boolean(value, gst_base_src_is_live(GST_BASE_SRC(self)));
      return;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

Settings copy_settings(NaeCamSimSrc* self) {
  GST_OBJECT_LOCK(self);
  Settings s = *self->settings;
  GST_OBJECT_UNLOCK(self);
  return s;
}

nae::sim::SceneLoadOptions scene_options(const Settings& s, int width, int height, int channels) {
  nae::sim::SceneLoadOptions opt;
  opt.width = width;
  opt.height = height;
  opt.channels = channels;
  opt.brightness_e_per_us = s.scene_brightness;
  return opt;
}

nae::sim::Scene resample_nearest(const nae::sim::Scene& in, int width, int height) {
  nae::sim::Scene out;
  out.width = width;
  out.height = height;
  out.channels = in.channels;
  out.radiance.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) *
                      static_cast<std::size_t>(in.channels));
  std::size_t i = 0;
  for (int y = 0; y < height; ++y) {
    const int sy = static_cast<int>((static_cast<long long>(y) * in.height) / height);
    for (int x = 0; x < width; ++x) {
      const int sx = static_cast<int>((static_cast<long long>(x) * in.width) / width);
      for (int c = 0; c < in.channels; ++c) out.radiance[i++] = in.at(sx, sy, c);
    }
  }
  return out;
}

// Builds the simulator for the negotiated size; false (and an element error) on failure.
bool build_simulator(NaeCamSimSrc* self, int width, int height, int channels, double fps) {
  Settings s = copy_settings(self);
  nae::sim::SceneLoadResult scene =
      nae::sim::load_or_make_scene(s.scene, scene_options(s, width, height, channels), s.seed);
  if (!scene.ok()) {
    GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ, ("Cannot use scene \"%s\"", s.scene.c_str()),
                      ("%s", scene.error.c_str()));
    return false;
  }
  if (scene.scene.width != width || scene.scene.height != height) {
    // The procedural scene has a minimum size; tiny frames sample it.
    GST_DEBUG_OBJECT(self, "scene is %dx%d, resampling to %dx%d", scene.scene.width,
                     scene.scene.height, width, height);
    scene.scene = resample_nearest(scene.scene, width, height);
  }

  nae::sim::SimParams p;
  p.sensor.full_well_e = s.full_well_e;
  p.sensor.read_noise_e = s.read_noise_e;
  p.sensor.dark_current_e_per_s = s.dark_current_e_per_s;
  p.sensor.adc_bits = s.adc_bits;
  p.sensor.response = s.response;
  p.delay_frames = s.control_delay;
  p.frame_interval_us = 1e6 / fps;
  p.limits.exposure_min_us = kExposureMinUs;
  p.limits.exposure_max_us = kExposureMaxUs;
  p.limits.gain_min_db = kGainMinDb;
  p.limits.gain_max_db = kGainMaxDb;
  p.motion_blur_px_per_s = s.motion_px_per_s;
  p.flicker_hz = s.flicker_hz;
  p.flicker_depth = s.flicker_depth;
  p.illumination = s.illumination;
  p.seed = s.seed;
  p.initial.exposure_us = s.exposure_us;
  p.initial.gain_db = s.gain_db;
  const std::string invalid = p.validate();
  if (!invalid.empty()) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("Invalid sensor settings: %s", invalid.c_str()),
                      (nullptr));
    return false;
  }

  auto* sim = new (std::nothrow) nae::sim::CameraSimulator(std::move(scene.scene), p);
  if (sim == nullptr) {
    GST_ELEMENT_ERROR(self, RESOURCE, NO_SPACE_LEFT, ("Out of memory"), (nullptr));
    return false;
  }
  if (!sim->last_error().empty())
    GST_ELEMENT_WARNING(self, LIBRARY, SETTINGS, ("Simulator settings fixed: %s",
                        sim->last_error().c_str()), (nullptr));
  // A tagged command given before the stream started must still show up with
  // its id, or a controller waiting for that id would wait forever.
  if (s.command_id != 0)
    sim->command(nae::ControlCommand{nae::ExposureGain{s.exposure_us, s.gain_db}, s.command_id});
  GST_OBJECT_LOCK(self);
  self->command_pending = FALSE;
  self->illumination_dirty = FALSE;
  GST_OBJECT_UNLOCK(self);

  delete self->sim;
  self->sim = sim;
  return true;
}

// --- GstBaseSrc / GstPushSrc vfuncs -------------------------------------------

gboolean start(GstBaseSrc* bsrc) {
  NaeCamSimSrc* self = self_of(bsrc);
  Settings s = copy_settings(self);
  self->frame_count = 0;
  gst_video_info_init(&self->info);
  if (!s.scene.empty()) {
    // Fail the state change early with a clear message rather than at negotiation.
    nae::sim::SceneLoadResult probe = nae::sim::load_scene(s.scene, scene_options(s, 16, 16, 1));
    if (!probe.ok()) {
      GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ, ("Cannot read scene file \"%s\"", s.scene.c_str()),
                        ("%s", probe.error.c_str()));
      return FALSE;
    }
  }
  return TRUE;
}

gboolean stop(GstBaseSrc* bsrc) {
  NaeCamSimSrc* self = self_of(bsrc);
  delete self->sim;
  self->sim = nullptr;
  return TRUE;
}

GstCaps* fixate(GstBaseSrc* bsrc, GstCaps* caps) {
  caps = gst_caps_make_writable(caps);
  caps = gst_caps_truncate(caps);
  GstStructure* st = gst_caps_get_structure(caps, 0);
  gst_structure_fixate_field_nearest_int(st, "width", 640);
  gst_structure_fixate_field_nearest_int(st, "height", 480);
  gst_structure_fixate_field_nearest_fraction(st, "framerate", 30, 1);
  if (gst_structure_has_field(st, "pixel-aspect-ratio"))
    gst_structure_fixate_field_nearest_fraction(st, "pixel-aspect-ratio", 1, 1);
  return GST_BASE_SRC_CLASS(nae_cam_sim_src_parent_class)->fixate(bsrc, caps);
}

gboolean set_caps(GstBaseSrc* bsrc, GstCaps* caps) {
  NaeCamSimSrc* self = self_of(bsrc);
  GstVideoInfo info;
  if (!gst_video_info_from_caps(&info, caps) || GST_VIDEO_INFO_FPS_N(&info) <= 0 ||
      GST_VIDEO_INFO_FPS_D(&info) <= 0) {
    GST_ERROR_OBJECT(self, "unusable caps %" GST_PTR_FORMAT, static_cast<void*>(caps));
    return FALSE;
  }
  const std::optional<nae::sim::PixelFormat> fmt =
      nae::sim::pixel_format_from_string(gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(&info)));
  if (!fmt) {
    GST_ERROR_OBJECT(self, "unsupported format in %" GST_PTR_FORMAT, static_cast<void*>(caps));
    return FALSE;
  }
  const int channels = *fmt == nae::sim::PixelFormat::GRAY8 ? 1 : 3;
  const double fps = static_cast<double>(GST_VIDEO_INFO_FPS_N(&info)) / GST_VIDEO_INFO_FPS_D(&info);
  if (!build_simulator(self, GST_VIDEO_INFO_WIDTH(&info), GST_VIDEO_INFO_HEIGHT(&info), channels, fps))
    return FALSE;
  // Under the lock: the latency query reads the frame rate from other threads.
  GST_OBJECT_LOCK(self);
  self->info = info;
  GST_OBJECT_UNLOCK(self);
  self->pixel_format = *fmt;
  return TRUE;
}

gboolean decide_allocation(GstBaseSrc* bsrc, GstQuery* query) {
  NaeCamSimSrc* self = self_of(bsrc);
  GstCaps* caps = nullptr;
  gst_query_parse_allocation(query, &caps, nullptr);
  if (caps == nullptr) return FALSE;
  GstVideoInfo info;
  if (!gst_video_info_from_caps(&info, caps)) return FALSE;

  GstBufferPool* pool = nullptr;
  guint size = static_cast<guint>(info.size), min = 0, max = 0;
  const bool update = gst_query_get_n_allocation_pools(query) > 0;
  if (update) {
    gst_query_parse_nth_allocation_pool(query, 0, &pool, &size, &min, &max);
    size = MAX(size, static_cast<guint>(info.size));
  }
  if (pool == nullptr) pool = gst_video_buffer_pool_new();
  GstStructure* config = gst_buffer_pool_get_config(pool);
  gst_buffer_pool_config_set_params(config, caps, size, min, max);
  if (gst_query_find_allocation_meta(query, GST_VIDEO_META_API_TYPE, nullptr))
    gst_buffer_pool_config_add_option(config, GST_BUFFER_POOL_OPTION_VIDEO_META);
  if (!gst_buffer_pool_set_config(pool, config)) {
    GST_WARNING_OBJECT(self, "downstream pool refused our configuration");
  }
  if (update)
    gst_query_set_nth_allocation_pool(query, 0, pool, size, min, max);
  else
    gst_query_add_allocation_pool(query, pool, size, min, max);
  gst_object_unref(pool);
  return GST_BASE_SRC_CLASS(nae_cam_sim_src_parent_class)->decide_allocation(bsrc, query);
}

void get_times(GstBaseSrc* bsrc, GstBuffer* buffer, GstClockTime* start, GstClockTime* end) {
  // Live: basesrc waits on the clock until the frame's time, like a real camera.
  if (gst_base_src_is_live(bsrc) && GST_BUFFER_PTS_IS_VALID(buffer)) {
    *start = GST_BUFFER_PTS(buffer);
    *end = GST_BUFFER_DURATION_IS_VALID(buffer) ? *start + GST_BUFFER_DURATION(buffer)
                                                : GST_CLOCK_TIME_NONE;
  } else {
    *start = GST_CLOCK_TIME_NONE;
    *end = GST_CLOCK_TIME_NONE;
  }
}

gboolean query(GstBaseSrc* bsrc, GstQuery* q) {
  NaeCamSimSrc* self = self_of(bsrc);
  GST_OBJECT_LOCK(self);
  const gint fps_n = GST_VIDEO_INFO_FPS_N(&self->info), fps_d = GST_VIDEO_INFO_FPS_D(&self->info);
  GST_OBJECT_UNLOCK(self);
  if (GST_QUERY_TYPE(q) == GST_QUERY_LATENCY && fps_n > 0) {
    // A frame is available one frame interval after its exposure starts.
    const GstClockTime frame = gst_util_uint64_scale_int(GST_SECOND, fps_d, fps_n);
    gst_query_set_latency(q, gst_base_src_is_live(bsrc), frame, frame);
    return TRUE;
  }
  return GST_BASE_SRC_CLASS(nae_cam_sim_src_parent_class)->query(bsrc, q);
}

GstFlowReturn fill(GstPushSrc* psrc, GstBuffer* buffer) {
  NaeCamSimSrc* self = self_of(psrc);
  if (self->sim == nullptr) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Not negotiated"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }

  GST_OBJECT_LOCK(self);
  const bool has_command = self->command_pending;
  // A sensor whose gain ends below the property's range clamps silently (as
  // libcamera's UVC handler does); the meta reports the value really used.
  const nae::ControlCommand cmd{
      nae::ExposureGain{self->settings->exposure_us,
                        std::min(self->settings->gain_db, self->settings->max_applied_gain_db)},
      self->settings->command_id};
  const bool illum_dirty = self->illumination_dirty;
  const double illumination = self->settings->illumination;
  const bool applied_meta = self->settings->applied_meta;
  self->command_pending = FALSE;
  self->illumination_dirty = FALSE;
  GST_OBJECT_UNLOCK(self);
  if (has_command) self->sim->command(cmd);
  if (illum_dirty) self->sim->set_illumination(illumination);

  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &self->info, buffer, GST_MAP_WRITE)) {
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("Cannot map output buffer"), (nullptr));
    return GST_FLOW_ERROR;
  }
  const nae::sim::FrameInfo fi =
      self->sim->render_next(static_cast<std::uint8_t*>(GST_VIDEO_FRAME_PLANE_DATA(&frame, 0)),
                             GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0), self->pixel_format);
  gst_video_frame_unmap(&frame);

  if (applied_meta)
    nae_buffer_add_applied_controls_meta(buffer, fi.applied.value.exposure_us,
                                         fi.applied.value.gain_db, fi.applied.command_id);

  const gint fps_n = GST_VIDEO_INFO_FPS_N(&self->info);
  const gint fps_d = GST_VIDEO_INFO_FPS_D(&self->info);
  const guint64 n = self->frame_count++;
  const GstClockTime pts = gst_util_uint64_scale_int(n * GST_SECOND, fps_d, fps_n);
  GST_BUFFER_PTS(buffer) = pts;
  GST_BUFFER_DTS(buffer) = GST_CLOCK_TIME_NONE;
  GST_BUFFER_DURATION(buffer) = gst_util_uint64_scale_int((n + 1) * GST_SECOND, fps_d, fps_n) - pts;
  GST_BUFFER_OFFSET(buffer) = n;
  GST_BUFFER_OFFSET_END(buffer) = n + 1;
  if (n == 0) GST_BUFFER_FLAG_SET(buffer, GST_BUFFER_FLAG_DISCONT);
  GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": %.1f us %.2f dB id %" G_GUINT64_FORMAT, n,
                 fi.applied.value.exposure_us, fi.applied.value.gain_db, fi.applied.command_id);
  return GST_FLOW_OK;
}

void finalize(GObject* object) {
  NaeCamSimSrc* self = self_of(object);
  delete self->sim;
  self->sim = nullptr;
  delete self->settings;
  self->settings = nullptr;
  G_OBJECT_CLASS(nae_cam_sim_src_parent_class)->finalize(object);
}

GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("video/x-raw, format = (string) { GRAY8, RGB, BGR, BGRx }, "
                    "width = (int) [ 1, 16384 ], height = (int) [ 1, 16384 ], "
                    "framerate = (fraction) [ 1/1000, 1000/1 ], "
                    "pixel-aspect-ratio = (fraction) 1/1"));

}  // namespace

static void nae_cam_sim_src_init(NaeCamSimSrc* self) {
  self->settings = new Settings();
  self->command_pending = FALSE;
  self->illumination_dirty = FALSE;
  self->sim = nullptr;
  gst_video_info_init(&self->info);
  self->pixel_format = nae::sim::PixelFormat::GRAY8;
  self->frame_count = 0;
  gst_base_src_set_live(GST_BASE_SRC(self), TRUE);
  gst_base_src_set_format(GST_BASE_SRC(self), GST_FORMAT_TIME);
}

static void nae_cam_sim_src_class_init(NaeCamSimSrcClass* klass) {
  GObjectClass* gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass* element_class = GST_ELEMENT_CLASS(klass);
  GstBaseSrcClass* basesrc_class = GST_BASE_SRC_CLASS(klass);
  GstPushSrcClass* pushsrc_class = GST_PUSH_SRC_CLASS(klass);

  GST_DEBUG_CATEGORY_INIT(camsimsrc_debug, "camsimsrc", 0, "simulated camera source");

  gobject_class->set_property = set_property;
  gobject_class->get_property = get_property;
  gobject_class->finalize = finalize;
  klass->set_controls = set_controls_impl;

  const Settings d;
  g_object_class_install_property(gobject_class, PROP_EXPOSURE_TIME,
      g_param_spec_double("exposure-time", "Exposure time",
          "Commanded exposure time in microseconds; lands control-delay frames later, capped by "
          "the frame interval (the buffer's NaeAppliedControlsMeta has the value really used)",
          kExposureMinUs, kExposureMaxUs, d.exposure_us, kMutablePlaying));
  g_object_class_install_property(gobject_class, PROP_GAIN,
      g_param_spec_double("gain", "Gain", "Commanded sensor gain in dB (0 dB = unity, 6 dB ~ 2x); "
          "lands control-delay frames later", kGainMinDb, kGainMaxDb, d.gain_db, kMutablePlaying));
  g_object_class_install_property(gobject_class, PROP_COMMAND_ID,
      g_param_spec_uint64("command-id", "Command id",
          "Tag carried in the NaeAppliedControlsMeta of the frames that use the current "
          "exposure-time and gain; write it after them (or use the set-controls action signal)",
          0, G_MAXUINT64, 0, kMutablePlaying));
  g_object_class_install_property(gobject_class, PROP_SCENE,
      g_param_spec_string("scene", "Scene file",
          "Image (png/jpg/..., linearised with inverse sRGB) or HDR radiance map (.exr/.hdr) "
          "resized to the output size; empty = procedural test scene", "", kMutableReady));
  g_object_class_install_property(gobject_class, PROP_SCENE_BRIGHTNESS,
      g_param_spec_double("scene-brightness", "Scene brightness",
          "Radiance of a white (reflectance 1, or HDR value 1.0) pixel in electrons per "
          "microsecond at 0 dB and illumination 1", 1e-6, 1e6, d.scene_brightness, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_ILLUMINATION,
      g_param_spec_double("illumination", "Illumination",
          "Scene light multiplier; change it while playing to simulate a scene change",
          0.0, 1e6, d.illumination, kMutablePlaying));
  g_object_class_install_property(gobject_class, PROP_FULL_WELL,
      g_param_spec_double("full-well", "Full well", "Saturation capacity in electrons (IMX174: 32700)",
          1.0, 1e8, d.full_well_e, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_READ_NOISE,
      g_param_spec_double("read-noise", "Read noise",
          "Temporal dark noise in electrons rms (IMX174: 6.8)", 0.0, 1e4, d.read_noise_e,
          kMutableReady));
  g_object_class_install_property(gobject_class, PROP_DARK_CURRENT,
      g_param_spec_double("dark-current", "Dark current", "Dark electrons per second per pixel",
          0.0, 1e7, d.dark_current_e_per_s, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_ADC_BITS,
      g_param_spec_int("adc-bits", "ADC bits", "ADC resolution in bits (real sensors: 10 or 12)", 8, 16,
          d.adc_bits, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_RESPONSE,
      g_param_spec_enum("response", "Response curve", "Camera response from ADC value to 8-bit output",
          response_curve_get_type(), static_cast<gint>(d.response), kMutableReady));
  g_object_class_install_property(gobject_class, PROP_CONTROL_DELAY,
      g_param_spec_uint("control-delay", "Control delay",
          "A command given after frame k is output is used from frame k + control-delay on "
          "(0 and 1: the next frame); most real sensors: 2", 0, 16, d.control_delay, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_MOTION,
      g_param_spec_double("motion", "Motion", "Horizontal image speed in pixels per second; "
          "blur length = speed x exposure", 0.0, 1e6, d.motion_px_per_s, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_FLICKER_FREQUENCY,
      g_param_spec_double("flicker-frequency", "Flicker frequency",
          "Mains frequency in Hz (50 or 60; light flickers at twice it); 0 = no flicker",
          0.0, 1000.0, d.flicker_hz, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_FLICKER_DEPTH,
      g_param_spec_double("flicker-depth", "Flicker depth",
          "Light dips to (1 - depth) of its peak", 0.0, 1.0, d.flicker_depth, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_SEED,
      g_param_spec_uint64("seed", "Seed", "Noise and procedural-scene seed: same seed, same frames",
          0, G_MAXUINT64, d.seed, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_APPLIED_META,
      g_param_spec_boolean("applied-meta", "Applied meta",
          "Attach the exposure, gain and command id each frame was taken with "
          "(NaeAppliedControlsMeta); false: report nothing per frame, like most real cameras",
          TRUE, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_MAX_APPLIED_GAIN,
      g_param_spec_double("max-applied-gain", "Max applied gain",
          "Highest gain in dB the simulated sensor really applies: higher commands are used as "
          "this, silently, like a webcam behind libcamera (the meta reports the value used)",
          kGainMinDb, kGainMaxDb, kGainMaxDb, kMutableReady));
  g_object_class_install_property(gobject_class, PROP_IS_LIVE,
      g_param_spec_boolean("is-live", "Is live",
          "Live: frames come at the frame rate of the caps, like a camera; false: as fast as "
          "downstream takes them (tests, offline runs)", TRUE, kMutableReady));

  /**
   * camsimsrc::set-controls:
   * @exposure_us: exposure time, microseconds
   * @gain_db: gain, dB
   * @command_id: tag reported in the meta of the frames that use these values
   *
   * Atomic command: all three land together control-delay frames later.
   */
  signals[SIGNAL_SET_CONTROLS] = g_signal_new(
      "set-controls", G_TYPE_FROM_CLASS(klass),
      static_cast<GSignalFlags>(G_SIGNAL_RUN_LAST | G_SIGNAL_ACTION),
      G_STRUCT_OFFSET(NaeCamSimSrcClass, set_controls), nullptr, nullptr, nullptr, G_TYPE_NONE, 3,
      G_TYPE_DOUBLE, G_TYPE_DOUBLE, G_TYPE_UINT64);

  gst_element_class_set_static_metadata(element_class, "Simulated camera", "Source/Video",
      "Live camera simulator (EMVA 1288 sensor model) with controllable exposure and gain; "
      "every buffer carries the exposure, gain and command id really applied",
      "noiseawareae project");
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_type_mark_as_plugin_api(response_curve_get_type(), static_cast<GstPluginAPIFlags>(0));

  basesrc_class->start = start;
  basesrc_class->stop = stop;
  basesrc_class->fixate = fixate;
  basesrc_class->set_caps = set_caps;
  basesrc_class->decide_allocation = decide_allocation;
  basesrc_class->get_times = get_times;
  basesrc_class->query = query;
  pushsrc_class->fill = fill;
}

gboolean nae_camsimsrc_register(GstPlugin* plugin) {
  return gst_element_register(plugin, "camsimsrc", GST_RANK_NONE, NAE_TYPE_CAM_SIM_SRC);
}
