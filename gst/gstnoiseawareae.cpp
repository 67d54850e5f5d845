// noiseawareae element: GObject glue, properties and bus messages.  The
// per-frame work (metric, attribution, controller, actuator) is in
// nae-engine.cpp; this file only moves settings in and results out.
#include "gstnoiseawareae.h"

#include <gst/video/video.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "nae-engine.h"
#include "nae-frame.h"

GST_DEBUG_CATEGORY_STATIC(nae_debug);
#define GST_CAT_DEFAULT nae_debug

using nae::gst::Engine;
using nae::gst::Settings;

struct _GstNoiseAwareAe {
  GstVideoFilter parent;
  // Written under the object lock by set_property; copied by the streaming
  // thread when `generation` moved.
  Settings* settings;
  guint64 generation;
  // Last per-frame results, under the object lock (read-only properties).
  nae::gst::Status* status;
  // Streaming-thread state (and state-change thread while not streaming).
  Engine* engine;
};

G_DEFINE_TYPE(GstNoiseAwareAe, gst_noise_aware_ae, GST_TYPE_VIDEO_FILTER)

namespace {

enum {
  PROP_0,
  PROP_MODE,
  PROP_METRIC,
  PROP_CONTROLLER,
  PROP_CAMERA,
  PROP_EXPOSURE_CONTROL_ID,
  PROP_GAIN_CONTROL_ID,
  PROP_EXPOSURE_UNIT_US,
  PROP_GAIN_DB_PER_UNIT,
  PROP_EXPOSURE_PROPERTY,
  PROP_EXPOSURE_PROPERTY_UNIT,
  PROP_GAIN_PROPERTY,
  PROP_GAIN_PROPERTY_UNIT,
  PROP_EXPOSURE_MIN,
  PROP_EXPOSURE_MAX,
  PROP_GAIN_MIN,
  PROP_GAIN_MAX,
  PROP_SETTLE_FRAMES,
  PROP_MEASURE_DELAY,
  PROP_ROI_X,
  PROP_ROI_Y,
  PROP_ROI_WIDTH,
  PROP_ROI_HEIGHT,
  PROP_DOWNSCALE,
  PROP_POST_MESSAGES,
  PROP_INTERVAL,
  PROP_CURRENT_EXPOSURE,
  PROP_CURRENT_GAIN,
  PROP_CURRENT_SCORE,
  PROP_STATE,
  PROP_EVALUATIONS,
  PROP_ACTUATOR,
  PROP_NOISE_METHOD,
  PROP_HOLD_INTERVAL,
  PROP_TABLE_BASE = 100,  // then one id per entry of nae::gst::param_table()
};

constexpr GParamFlags kMutable =
    static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_PLAYING);
constexpr GParamFlags kReadOnly = static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);

GType mode_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(nae::gst::Mode::Analyze), "Score frames and post messages only", "analyze"},
      {static_cast<gint>(nae::gst::Mode::Control), "Also drive the source's exposure and gain",
       "control"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("NaeMode", values));
  return type;
}

GType metric_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(nae::MetricKind::NoiseAware),
       "alpha*L_gradient + (1-alpha)*L_entropy - beta*sigma_noise (paper eq. 9)", "noise-aware"},
      {static_cast<gint>(nae::MetricKind::GradientOnly), "L_gradient only (ablation)", "gradient"},
      {static_cast<gint>(nae::MetricKind::EntropyOnly), "L_entropy only (ablation)", "entropy"},
      {static_cast<gint>(nae::MetricKind::GradientEntropy),
       "alpha*L_gradient + (1-alpha)*L_entropy, no noise term (ablation)", "gradient-entropy"},
      {static_cast<gint>(nae::MetricKind::NoiseAwareRobust),
       "noise-aware with the gradient threshold raised to the noise level (not in the paper)",
       "noise-aware-robust"},
      // Baselines of the paper's comparison (issue 8), see docs/algorithm.md.
      {static_cast<gint>(nae::MetricKind::Mean),
       "mean-brightness target with a highlight constraint (libcamera-style AE)", "mean"},
      {static_cast<gint>(nae::MetricKind::Shim2014),
       "sum of the log-mapped gradient (Shim et al., IROS 2014)", "shim2014"},
      {static_cast<gint>(nae::MetricKind::Zhang2017),
       "soft-percentile weighted squared gradient (Zhang et al., ICRA 2017)", "zhang2017"},
      {static_cast<gint>(nae::MetricKind::Kim2018),
       "entropy-weighted gradient minus a saturation penalty (Kim et al., ICRA 2018)", "kim2018"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("NaeMetric", values));
  return type;
}

GType noise_method_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(nae::NoiseMethod::Masked),
       "masked Immerkaer on homogeneous unsaturated pixels (paper eq. 6-8)", "masked"},
      {static_cast<gint>(nae::NoiseMethod::Pca),
       "patch PCA with weak-texture refinement (not in the paper)", "pca"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("NaeNoiseMethod", values));
  return type;
}

GType controller_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(nae::gst::ControllerKind::NelderMead),
       "Nelder-Mead search maximising the metric (paper Algorithm 1)", "nelder-mead"},
      // Same value: the nick of earlier versions keeps working (reads give nelder-mead).
      {static_cast<gint>(nae::gst::ControllerKind::NelderMead),
       "Alias of nelder-mead", "noise-aware"},
      {static_cast<gint>(nae::gst::ControllerKind::MeanBrightness),
       "Classic AE baseline: drive the mean intensity to target-mean", "mean-brightness"},
      {static_cast<gint>(nae::gst::ControllerKind::Ladder),
       "Ladder over total exposure, then local refinement, maximising the metric (issue 15)",
       "ladder"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("NaeController", values));
  return type;
}

GType time_unit_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(nae::gst::TimeUnit::Microseconds), "Microseconds", "us"},
      {static_cast<gint>(nae::gst::TimeUnit::Milliseconds), "Milliseconds", "ms"},
      {static_cast<gint>(nae::gst::TimeUnit::Nanoseconds), "Nanoseconds", "ns"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("NaeTimeUnit", values));
  return type;
}

GType gain_unit_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(nae::gst::GainUnit::Decibel), "Decibels (0 dB = unity)", "db"},
      {static_cast<gint>(nae::gst::GainUnit::Linear), "Linear multiplier (1.0 = unity)", "linear"},
      {static_cast<gint>(nae::gst::GainUnit::Code), "A code without unit: dB = (value - minimum) x gain-db-per-unit", "code"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("NaeGainUnit", values));
  return type;
}

GstNoiseAwareAe* self_of(gpointer p) { return GST_NOISE_AWARE_AE(p); }

void set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  GstNoiseAwareAe* self = self_of(object);
  // GParamSpecDouble's range check lets NaN through; never store one.
  if (G_VALUE_HOLDS_DOUBLE(value) && !std::isfinite(g_value_get_double(value))) {
    GST_WARNING_OBJECT(self, "ignoring non-finite value for %s", pspec->name);
    return;
  }
  GST_OBJECT_LOCK(self);
  Settings& s = *self->settings;
  bool known = true;
  switch (id) {
    case PROP_MODE: s.mode = static_cast<nae::gst::Mode>(g_value_get_enum(value)); break;
    case PROP_METRIC:
      s.metric.kind = static_cast<nae::MetricKind>(g_value_get_enum(value));
      ++s.metric_serial;
      break;
    case PROP_NOISE_METHOD:
      s.metric.noise_method = static_cast<nae::NoiseMethod>(g_value_get_enum(value));
      ++s.metric_serial;
      break;
    case PROP_CONTROLLER:
      s.controller = static_cast<nae::gst::ControllerKind>(g_value_get_enum(value));
      break;
    case PROP_CAMERA: {
      const gchar* v = g_value_get_string(value);
      s.camera = v ? v : "";
      break;
    }
    case PROP_EXPOSURE_CONTROL_ID: s.actuator.exposure_control_id = g_value_get_uint(value); break;
    case PROP_GAIN_CONTROL_ID: s.actuator.gain_control_id = g_value_get_uint(value); break;
    case PROP_EXPOSURE_UNIT_US: s.actuator.exposure_unit_us = g_value_get_double(value); break;
    case PROP_GAIN_DB_PER_UNIT:
      s.actuator.gain_db_per_unit = g_value_get_double(value);
      s.actuator.gain_db_per_unit_set = true;
      break;
    case PROP_EXPOSURE_PROPERTY: {
      const gchar* v = g_value_get_string(value);
      s.actuator.exposure_property = v ? v : "";
      break;
    }
    case PROP_EXPOSURE_PROPERTY_UNIT:
      s.actuator.exposure_property_unit = static_cast<nae::gst::TimeUnit>(g_value_get_enum(value));
      break;
    case PROP_GAIN_PROPERTY: {
      const gchar* v = g_value_get_string(value);
      s.actuator.gain_property = v ? v : "";
      break;
    }
    case PROP_GAIN_PROPERTY_UNIT:
      s.actuator.gain_property_unit = static_cast<nae::gst::GainUnit>(g_value_get_enum(value));
      break;
    case PROP_EXPOSURE_MIN:
      s.limits.exposure_min_us = g_value_get_double(value);
      s.limits_set.exposure_min = true;
      break;
    case PROP_EXPOSURE_MAX:
      s.limits.exposure_max_us = g_value_get_double(value);
      s.limits_set.exposure_max = true;
      break;
    case PROP_GAIN_MIN:
      s.limits.gain_min_db = g_value_get_double(value);
      s.limits_set.gain_min = true;
      break;
    case PROP_GAIN_MAX:
      s.limits.gain_max_db = g_value_get_double(value);
      s.limits_set.gain_max = true;
      break;
    case PROP_SETTLE_FRAMES: s.settle_frames = g_value_get_uint(value); break;
    case PROP_MEASURE_DELAY: s.measure_delay = g_value_get_boolean(value); break;
    case PROP_ROI_X: s.roi.x = g_value_get_uint(value); break;
    case PROP_ROI_Y: s.roi.y = g_value_get_uint(value); break;
    case PROP_ROI_WIDTH: s.roi.width = g_value_get_uint(value); break;
    case PROP_ROI_HEIGHT: s.roi.height = g_value_get_uint(value); break;
    case PROP_DOWNSCALE: s.downscale = g_value_get_uint(value); break;
    case PROP_HOLD_INTERVAL: s.hold_interval = g_value_get_uint(value); break;
    case PROP_POST_MESSAGES: s.post_messages = g_value_get_boolean(value); break;
    case PROP_INTERVAL: s.interval_ns = g_value_get_uint64(value); break;
    default:
      known = nae::gst::table_set(s, id - PROP_TABLE_BASE, value);
  }
  if (known) ++self->generation;
  GST_OBJECT_UNLOCK(self);
  if (!known) G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
}

void get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  GstNoiseAwareAe* self = self_of(object);
  GST_OBJECT_LOCK(self);
  const Settings& s = *self->settings;
  const nae::gst::Status& st = *self->status;
  bool known = true;
  switch (id) {
    case PROP_MODE: g_value_set_enum(value, static_cast<gint>(s.mode)); break;
    case PROP_METRIC: g_value_set_enum(value, static_cast<gint>(s.metric.kind)); break;
    case PROP_NOISE_METHOD: g_value_set_enum(value, static_cast<gint>(s.metric.noise_method)); break;
    case PROP_CONTROLLER: g_value_set_enum(value, static_cast<gint>(s.controller)); break;
    case PROP_CAMERA: g_value_set_string(value, s.camera.empty() ? nullptr : s.camera.c_str()); break;
    case PROP_EXPOSURE_CONTROL_ID: g_value_set_uint(value, s.actuator.exposure_control_id); break;
    case PROP_GAIN_CONTROL_ID: g_value_set_uint(value, s.actuator.gain_control_id); break;
    case PROP_EXPOSURE_UNIT_US: g_value_set_double(value, s.actuator.exposure_unit_us); break;
    case PROP_GAIN_DB_PER_UNIT: g_value_set_double(value, s.actuator.gain_db_per_unit); break;
    case PROP_EXPOSURE_PROPERTY:
      g_value_set_string(value, s.actuator.exposure_property.empty()
                                    ? nullptr
                                    : s.actuator.exposure_property.c_str());
      break;
    case PROP_EXPOSURE_PROPERTY_UNIT:
      g_value_set_enum(value, static_cast<gint>(s.actuator.exposure_property_unit));
      break;
    case PROP_GAIN_PROPERTY:
      g_value_set_string(value,
                         s.actuator.gain_property.empty() ? nullptr : s.actuator.gain_property.c_str());
      break;
    case PROP_GAIN_PROPERTY_UNIT:
      g_value_set_enum(value, static_cast<gint>(s.actuator.gain_property_unit));
      break;
    case PROP_EXPOSURE_MIN: g_value_set_double(value, s.limits.exposure_min_us); break;
    case PROP_EXPOSURE_MAX: g_value_set_double(value, s.limits.exposure_max_us); break;
    case PROP_GAIN_MIN: g_value_set_double(value, s.limits.gain_min_db); break;
    case PROP_GAIN_MAX: g_value_set_double(value, s.limits.gain_max_db); break;
    case PROP_SETTLE_FRAMES: g_value_set_uint(value, s.settle_frames); break;
    case PROP_MEASURE_DELAY: g_value_set_boolean(value, s.measure_delay); break;
    case PROP_ROI_X: g_value_set_uint(value, s.roi.x); break;
    case PROP_ROI_Y: g_value_set_uint(value, s.roi.y); break;
    case PROP_ROI_WIDTH: g_value_set_uint(value, s.roi.width); break;
    case PROP_ROI_HEIGHT: g_value_set_uint(value, s.roi.height); break;
    case PROP_DOWNSCALE: g_value_set_uint(value, s.downscale); break;
    case PROP_HOLD_INTERVAL: g_value_set_uint(value, s.hold_interval); break;
    case PROP_POST_MESSAGES: g_value_set_boolean(value, s.post_messages); break;
    case PROP_INTERVAL: g_value_set_uint64(value, s.interval_ns); break;
    case PROP_CURRENT_EXPOSURE: g_value_set_double(value, st.exposure_us); break;
    case PROP_CURRENT_GAIN: g_value_set_double(value, st.gain_db); break;
    case PROP_CURRENT_SCORE: g_value_set_double(value, st.score); break;
    case PROP_STATE:
      // Before the first frame the state follows the mode.
      g_value_set_string(value, st.from_frame ? st.state.c_str()
                                              : (s.mode == nae::gst::Mode::Control ? "idle"
                                                                                   : "analyzing"));
      break;
    case PROP_EVALUATIONS: g_value_set_uint(value, st.evaluations); break;
    case PROP_ACTUATOR: g_value_set_string(value, st.actuator.c_str()); break;
    default: known = nae::gst::table_get(s, id - PROP_TABLE_BASE, value);
  }
  GST_OBJECT_UNLOCK(self);
  if (!known) G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
}

// Snapshot of the settings when they changed since the engine last saw them.
void sync_settings(GstNoiseAwareAe* self) {
  GST_OBJECT_LOCK(self);
  if (self->engine->generation() == self->generation) {
    GST_OBJECT_UNLOCK(self);
    return;
  }
  Settings copy = *self->settings;
  const guint64 gen = self->generation;
  GST_OBJECT_UNLOCK(self);
  self->engine->update(copy, gen);
}

void publish(GstNoiseAwareAe* self, const nae::gst::Status& status,
             std::vector<GstStructure*>& messages) {
  GST_OBJECT_LOCK(self);
  *self->status = status;
  GST_OBJECT_UNLOCK(self);
  // Outside the lock: an application's bus handler may call back into us.
  for (GstStructure* s : messages)
    gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
  messages.clear();
}

gboolean set_info(GstVideoFilter* filter, GstCaps* /*incaps*/, GstVideoInfo* in_info,
                  GstCaps* /*outcaps*/, GstVideoInfo* /*out_info*/) {
  GstNoiseAwareAe* self = self_of(filter);
  if (!nae::gst::format_supported(GST_VIDEO_INFO_FORMAT(in_info))) return FALSE;
  self->engine->set_video_info(*in_info);
  return TRUE;
}

GstFlowReturn transform_frame_ip(GstVideoFilter* filter, GstVideoFrame* frame) {
  GstNoiseAwareAe* self = self_of(filter);
  sync_settings(self);
  std::vector<GstStructure*> messages;
  nae::gst::Status status;
  self->engine->process(frame, &GST_BASE_TRANSFORM(self)->segment, &status, &messages);
  publish(self, status, messages);
  return GST_FLOW_OK;
}

// GstVideoFilter's transform_ip, with the frame mapped read-only (we never
// write) and a buffer that does not fit the caps refused with one warning per
// run instead of GstVideoFilter's warning per buffer.  Passed on untouched,
// as GstVideoFilter does: an analyser must not stop the stream.
GstFlowReturn transform_ip(GstBaseTransform* trans, GstBuffer* buffer) {
  GstVideoFilter* filter = GST_VIDEO_FILTER(trans);
  if (!filter->negotiated) {
    GST_ELEMENT_ERROR(trans, CORE, NEGOTIATION, (nullptr), ("unknown format"));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &filter->in_info, buffer, GST_MAP_READ)) {
    GstVideoMeta* meta = gst_buffer_get_video_meta(buffer);
    self_of(trans)->engine->refuse_buffer(
        meta != nullptr ? std::string("its video meta does not map")
                        : "size " + std::to_string(gst_buffer_get_size(buffer)) +
                              " bytes, the caps need " +
                              std::to_string(GST_VIDEO_INFO_SIZE(&filter->in_info)));
    return GST_FLOW_OK;
  }
  const GstFlowReturn ret = transform_frame_ip(filter, &frame);
  gst_video_frame_unmap(&frame);
  return ret;
}

gboolean sink_event(GstBaseTransform* trans, GstEvent* event) {
  GstNoiseAwareAe* self = self_of(trans);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_EOS: {
      // The last frame's results, if throttling held them back.
      std::vector<GstStructure*> messages;
      nae::gst::Status status;
      if (self->engine->final_message(&status, &messages)) publish(self, status, messages);
      break;
    }
    case GST_EVENT_FLUSH_STOP: self->engine->flush(); break;
    case GST_EVENT_STREAM_START: self->engine->stream_started(); break;
    default: break;
  }
  return GST_BASE_TRANSFORM_CLASS(gst_noise_aware_ae_parent_class)->sink_event(trans, event);
}

gboolean start(GstBaseTransform* trans) {
  GstNoiseAwareAe* self = self_of(trans);
  sync_settings(self);
  self->engine->start();
  return TRUE;
}

gboolean stop(GstBaseTransform* trans) {
  self_of(trans)->engine->stop();
  return TRUE;
}

GstStateChangeReturn change_state(GstElement* element, GstStateChange transition) {
  GstNoiseAwareAe* self = self_of(element);
  if (transition == GST_STATE_CHANGE_NULL_TO_READY) {
    // Classify the source now: an uncontrollable one (e.g. libcamerasrc 0.0.3)
    // is reported even if it then fails to start.
    sync_settings(self);
    self->engine->classify_source(GST_ELEMENT(self), GST_BASE_TRANSFORM(self)->sinkpad);
  } else if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) {
    // Upstream is still READY: settings a source takes only before it starts.
    sync_settings(self);
    self->engine->before_source_start();
  }
  return GST_ELEMENT_CLASS(gst_noise_aware_ae_parent_class)->change_state(element, transition);
}

void finalize(GObject* object) {
  GstNoiseAwareAe* self = self_of(object);
  delete self->engine;
  delete self->status;
  delete self->settings;
  G_OBJECT_CLASS(gst_noise_aware_ae_parent_class)->finalize(object);
}

void install_double(GObjectClass* klass, guint id, const char* name, const char* nick,
                    const char* blurb, double lo, double hi, double def, GParamFlags flags) {
  g_object_class_install_property(klass, id, g_param_spec_double(name, nick, blurb, lo, hi, def, flags));
}

void install_uint(GObjectClass* klass, guint id, const char* name, const char* nick,
                  const char* blurb, guint lo, guint hi, guint def, GParamFlags flags) {
  g_object_class_install_property(klass, id, g_param_spec_uint(name, nick, blurb, lo, hi, def, flags));
}

}  // namespace

static void gst_noise_aware_ae_class_init(GstNoiseAwareAeClass* klass) {
  GObjectClass* gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass* element_class = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans_class = GST_BASE_TRANSFORM_CLASS(klass);
  GstVideoFilterClass* filter_class = GST_VIDEO_FILTER_CLASS(klass);

  gobject_class->set_property = set_property;
  gobject_class->get_property = get_property;
  gobject_class->finalize = finalize;

  const Settings d;  // defaults, from the core's parameter structs
  g_object_class_install_property(
      gobject_class, PROP_MODE,
      g_param_spec_enum("mode", "Mode",
                        "analyze: score frames and post messages only; control: also drive the "
                        "source's exposure and gain (falls back to analysis, with one warning, "
                        "when no controllable source is found)",
                        mode_get_type(), static_cast<gint>(d.mode), kMutable));
  g_object_class_install_property(
      gobject_class, PROP_METRIC,
      g_param_spec_enum("metric", "Metric", "Score maximised and reported as `score`",
                        metric_get_type(), static_cast<gint>(d.metric.kind), kMutable));
  g_object_class_install_property(
      gobject_class, PROP_NOISE_METHOD,
      g_param_spec_enum("noise-method", "Noise method",
                        "Estimator of the noise field (sigma_noise): masked (the paper, eq. "
                        "6-8) or pca (patch PCA, not in the paper); both fall back to "
                        "whole-image Immerkaer on frames they cannot estimate",
                        noise_method_get_type(), static_cast<gint>(d.metric.noise_method),
                        kMutable));
  g_object_class_install_property(
      gobject_class, PROP_CONTROLLER,
      g_param_spec_enum("controller", "Controller", "Exposure control algorithm",
                        controller_get_type(), static_cast<gint>(d.controller), kMutable));
  g_object_class_install_property(
      gobject_class, PROP_CAMERA,
      g_param_spec_string("camera", "Camera",
                          "Name of the element to drive; NULL: walk upstream to the source",
                          nullptr, kMutable));
  install_uint(gobject_class, PROP_EXPOSURE_CONTROL_ID, "exposure-control-id", "Exposure control ID",
               "v4l2src: V4L2 control ID used for exposure; 0: V4L2_CID_EXPOSURE_ABSOLUTE "
               "(100 us units), else V4L2_CID_EXPOSURE (exposure-unit-us per unit)",
               0, G_MAXUINT, 0, kMutable);
  install_uint(gobject_class, PROP_GAIN_CONTROL_ID, "gain-control-id", "Gain control ID",
               "v4l2src: V4L2 control ID used for gain; 0: V4L2_CID_GAIN, else "
               "V4L2_CID_ANALOGUE_GAIN",
               0, G_MAXUINT, 0, kMutable);
  install_double(gobject_class, PROP_EXPOSURE_UNIT_US, "exposure-unit-us", "Exposure unit (us)",
                 "v4l2src: microseconds per unit of the exposure control when it is not "
                 "V4L2_CID_EXPOSURE_ABSOLUTE (that one is always 100 us)",
                 1e-3, 1e6, d.actuator.exposure_unit_us, kMutable);
  install_double(gobject_class, PROP_GAIN_DB_PER_UNIT, "gain-db-per-unit", "Gain dB per unit",
                 "v4l2src and gain-property-unit=code: gain in dB = (code - minimum) * this; "
                 "unset, 0.1 is assumed and then measured from the frames (and corrected when "
                 "the camera's step differs)",
                 1e-4, 100.0, d.actuator.gain_db_per_unit, kMutable);
  g_object_class_install_property(
      gobject_class, PROP_EXPOSURE_PROPERTY,
      g_param_spec_string("exposure-property", "Exposure property",
                          "Generic sources: name of the numeric exposure property; NULL: "
                          "'exposure-time', then 'exposure'",
                          nullptr, kMutable));
  g_object_class_install_property(
      gobject_class, PROP_EXPOSURE_PROPERTY_UNIT,
      g_param_spec_enum("exposure-property-unit", "Exposure property unit",
                        "Unit of the generic exposure property", time_unit_get_type(),
                        static_cast<gint>(d.actuator.exposure_property_unit), kMutable));
  g_object_class_install_property(
      gobject_class, PROP_GAIN_PROPERTY,
      g_param_spec_string("gain-property", "Gain property",
                          "Generic sources: name of the numeric gain property; NULL: 'gain'",
                          nullptr, kMutable));
  g_object_class_install_property(
      gobject_class, PROP_GAIN_PROPERTY_UNIT,
      g_param_spec_enum("gain-property-unit", "Gain property unit",
                        "Unit of the generic gain property", gain_unit_get_type(),
                        static_cast<gint>(d.actuator.gain_property_unit), kMutable));
  install_double(gobject_class, PROP_EXPOSURE_MIN, "exposure-min", "Minimum exposure (us)",
                 "Lower bound of the exposure search, microseconds (also limited by the source)",
                 1.0, 1e7, d.limits.exposure_min_us, kMutable);
  install_double(gobject_class, PROP_EXPOSURE_MAX, "exposure-max", "Maximum exposure (us)",
                 "Upper bound of the exposure search, microseconds (also limited by the source "
                 "and the frame interval)",
                 1.0, 1e7, d.limits.exposure_max_us, kMutable);
  install_double(gobject_class, PROP_GAIN_MIN, "gain-min", "Minimum gain (dB)",
                 "Lower bound of the gain search, dB (0 dB = unity)", 0.0, 100.0,
                 d.limits.gain_min_db, kMutable);
  install_double(gobject_class, PROP_GAIN_MAX, "gain-max", "Maximum gain (dB)",
                 "Upper bound of the gain search, dB", 0.0, 100.0, d.limits.gain_max_db, kMutable);
  install_uint(gobject_class, PROP_SETTLE_FRAMES, "settle-frames", "Settle frames",
               "Sources that do not report applied values: frames after a command that still "
               "show the old values (the next one is attributed to the command)",
               0, 100, d.settle_frames, kMutable);
  g_object_class_install_property(
      gobject_class, PROP_MEASURE_DELAY,
      g_param_spec_boolean("measure-delay", "Measure delay",
                           "Sources that do not report applied values: time commands of a stop "
                           "or more in the image and raise settle-frames when the camera is slower",
                           d.measure_delay, kMutable));
  install_uint(gobject_class, PROP_ROI_X, "roi-x", "ROI x", "Analysis region left edge, pixels",
               0, G_MAXINT, 0, kMutable);
  install_uint(gobject_class, PROP_ROI_Y, "roi-y", "ROI y", "Analysis region top edge, pixels",
               0, G_MAXINT, 0, kMutable);
  install_uint(gobject_class, PROP_ROI_WIDTH, "roi-width", "ROI width",
               "Analysis region width, pixels; 0: to the right edge", 0, G_MAXINT, 0, kMutable);
  install_uint(gobject_class, PROP_ROI_HEIGHT, "roi-height", "ROI height",
               "Analysis region height, pixels; 0: to the bottom edge", 0, G_MAXINT, 0, kMutable);
  install_uint(gobject_class, PROP_DOWNSCALE, "downscale", "Downscale",
               "Analyse every n-th pixel of every n-th row (subsampling, no averaging: per-pixel "
               "noise statistics are kept)",
               1, 64, d.downscale, kMutable);
  install_uint(gobject_class, PROP_HOLD_INTERVAL, "hold-interval", "Hold interval",
               "While converged, run the full metric on every n-th frame only and watch the "
               "frames in between with a subsampled mean/histogram summary (a summary that "
               "moves brings the full metric back at once); 1: full metric on every frame; "
               "0: automatic, from the metric's measured time (8..64, see the frame "
               "messages' hold-interval)",
               0, 1000, d.hold_interval, kMutable);
  g_object_class_install_property(
      gobject_class, PROP_POST_MESSAGES,
      g_param_spec_boolean("post-messages", "Post messages",
                           "Post 'noiseawareae' element messages (and the converged/restarted "
                           "ones) on the bus",
                           d.post_messages, kMutable));
  g_object_class_install_property(
      gobject_class, PROP_INTERVAL,
      g_param_spec_uint64("interval", "Interval",
                          "Minimum running time between two 'noiseawareae' messages, ns; 0: "
                          "every frame",
                          0, G_MAXUINT64, d.interval_ns, kMutable));
  install_double(gobject_class, PROP_CURRENT_EXPOSURE, "current-exposure-time",
                 "Current exposure (us)", "Exposure in effect for the last scored frame, us",
                 0.0, G_MAXDOUBLE, 0.0, kReadOnly);
  install_double(gobject_class, PROP_CURRENT_GAIN, "current-gain", "Current gain (dB)",
                 "Gain in effect for the last scored frame, dB", -G_MAXDOUBLE, G_MAXDOUBLE, 0.0,
                 kReadOnly);
  install_double(gobject_class, PROP_CURRENT_SCORE, "current-score", "Current score",
                 "Metric score of the last frame", -G_MAXDOUBLE, G_MAXDOUBLE, 0.0, kReadOnly);
  g_object_class_install_property(
      gobject_class, PROP_STATE,
      g_param_spec_string("state", "State",
                          "idle, searching, converged, or analyzing (not controlling)", "idle",
                          kReadOnly));
  install_uint(gobject_class, PROP_EVALUATIONS, "evaluations", "Evaluations",
               "Trial points scored in the current search", 0, G_MAXUINT, 0, kReadOnly);
  g_object_class_install_property(
      gobject_class, PROP_ACTUATOR,
      g_param_spec_string("actuator", "Actuator",
                          "How the source is driven: v4l2, libcamera, properties, or none",
                          "none", kReadOnly));

  nae::gst::table_install(gobject_class, PROP_TABLE_BASE, kMutable);

  GstCaps* caps = gst_caps_from_string(nae::gst::supported_caps_string());
  gst_element_class_add_pad_template(
      element_class, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(
      element_class, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(
      element_class, "Noise-aware auto-exposure", "Filter/Analyzer/Video",
      "Scores frames with the noise-aware image quality metric of Shin et al. (IROS 2019) and "
      "drives the upstream camera's exposure time and gain to maximise it",
      "noiseawareae developers");

  element_class->change_state = change_state;
  trans_class->passthrough_on_same_caps = TRUE;
  trans_class->transform_ip_on_passthrough = TRUE;
  trans_class->sink_event = sink_event;
  trans_class->transform_ip = transform_ip;
  trans_class->start = start;
  trans_class->stop = stop;
  filter_class->set_info = set_info;
  filter_class->transform_frame_ip = transform_frame_ip;

  gst_type_mark_as_plugin_api(mode_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(metric_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(controller_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(time_unit_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(gain_unit_get_type(), static_cast<GstPluginAPIFlags>(0));
  GST_DEBUG_CATEGORY_INIT(nae_debug, "noiseawareae", 0, "noise-aware auto-exposure");
}

static void gst_noise_aware_ae_init(GstNoiseAwareAe* self) {
  self->settings = new Settings();
  self->status = new nae::gst::Status();
  self->generation = 1;
  self->engine = new Engine(GST_ELEMENT(self));
  // In place and never writing: the frame is mapped read-only, no copy.
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), TRUE);
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
}

gboolean nae_noiseawareae_register(GstPlugin* plugin) {
  return gst_element_register(plugin, "noiseawareae", GST_RANK_NONE, GST_TYPE_NOISE_AWARE_AE);
}
