// Finding the camera upstream and choosing how to drive it.
#include "actuator.h"

#include <algorithm>
#include <cmath>

#include "actuator_libcamera.h"
#include "actuator_properties.h"
#include "actuator_v4l2.h"

namespace nae::gst {

GParamSpec* writable_property(GObject* object, const char* name) {
  if (object == nullptr || name == nullptr || *name == '\0') return nullptr;
  GParamSpec* pspec = g_object_class_find_property(G_OBJECT_GET_CLASS(object), name);
  if (pspec == nullptr || (pspec->flags & G_PARAM_WRITABLE) == 0) return nullptr;
  return pspec;
}

const char* factory_name(GstElement* element) {
  GstElementFactory* factory = element ? gst_element_get_factory(element) : nullptr;
  const char* name = factory ? gst_plugin_feature_get_name(GST_PLUGIN_FEATURE(factory)) : nullptr;
  return name ? name : "";
}

double time_to_us(double value, TimeUnit unit) {
  switch (unit) {
    case TimeUnit::Milliseconds: return value * 1e3;
    case TimeUnit::Nanoseconds: return value * 1e-3;
    case TimeUnit::Microseconds: break;
  }
  return value;
}

double us_to_time(double us, TimeUnit unit) {
  switch (unit) {
    case TimeUnit::Milliseconds: return us * 1e-3;
    case TimeUnit::Nanoseconds: return us * 1e3;
    case TimeUnit::Microseconds: break;
  }
  return us;
}

double db_to_linear(double db) { return std::pow(10.0, db / 20.0); }
double linear_to_db(double linear) { return linear > 0.0 ? 20.0 * std::log10(linear) : 0.0; }

namespace {

// The pad that really carries data on the other side of `pad`: resolves ghost
// pads (bin boundaries) to their targets.  Returns a new reference or NULL.
GstPad* resolve_peer(GstPad* pad) {
  GstPad* peer = gst_pad_get_peer(pad);
  // A bin's src ghost pad: go inside to the pad it forwards.
  for (int depth = 0; peer != nullptr && GST_IS_GHOST_PAD(peer) && depth < 64; ++depth) {
    GstPad* target = gst_ghost_pad_get_target(GST_GHOST_PAD(peer));
    gst_object_unref(peer);
    peer = target;
  }
  return peer;
}

// Number of always/sometimes sink pads an element has right now.
unsigned sink_pad_count(GstElement* element) {
  GST_OBJECT_LOCK(element);
  unsigned n = element->numsinkpads;
  GST_OBJECT_UNLOCK(element);
  return n;
}

GstPad* first_sink_pad(GstElement* element) {
  GstPad* pad = nullptr;
  GST_OBJECT_LOCK(element);
  if (element->sinkpads != nullptr) pad = GST_PAD(gst_object_ref(element->sinkpads->data));
  GST_OBJECT_UNLOCK(element);
  return pad;
}

}  // namespace

GstElement* find_upstream_source(GstPad* sinkpad, std::string* path) {
  if (sinkpad == nullptr) return nullptr;
  GstPad* pad = GST_PAD(gst_object_ref(sinkpad));
  // Bounded: a pipeline cannot be deeper than this, and a loop must not hang us.
  for (int hops = 0; hops < 256; ++hops) {
    GstPad* peer = resolve_peer(pad);
    gst_object_unref(pad);
    if (peer == nullptr) return nullptr;
    GstElement* owner = gst_pad_get_parent_element(peer);
    if (owner == nullptr && GST_IS_PROXY_PAD(peer)) {
      // We sit inside a bin: the peer is the inner pad of the bin's sink ghost
      // pad; carry on outside the bin from that ghost pad.
      GstObject* parent = gst_object_get_parent(GST_OBJECT(peer));
      gst_object_unref(peer);
      if (parent != nullptr && GST_IS_GHOST_PAD(parent)) {
        pad = GST_PAD(parent);
        continue;
      }
      if (parent != nullptr) gst_object_unref(parent);
      return nullptr;
    }
    gst_object_unref(peer);
    if (owner == nullptr) return nullptr;  // e.g. a GstHarness pad or an unparented pad
    if (path != nullptr) {
      if (!path->empty()) path->append(" <- ");
      gchar* name = gst_object_get_name(GST_OBJECT(owner));
      path->append(name ? name : "?");
      g_free(name);
    }
    unsigned sinks = sink_pad_count(owner);
    if (sinks == 0) return owner;  // produces the frames
    if (sinks > 1) {               // a mixer: no single camera
      gst_object_unref(owner);
      return nullptr;
    }
    // One input (queue, capsfilter, converter, decoder, tee): the frames come through it.
    pad = first_sink_pad(owner);
    gst_object_unref(owner);
    if (pad == nullptr) return nullptr;
  }
  return nullptr;
}

GstElement* find_element_by_name(GstElement* self, const char* name) {
  if (self == nullptr || name == nullptr || *name == '\0') return nullptr;
  GstObject* top = GST_OBJECT(gst_object_ref(self));
  for (GstObject* parent; (parent = gst_object_get_parent(top)) != nullptr;) {
    gst_object_unref(top);
    top = parent;
  }
  GstElement* found = nullptr;
  if (GST_IS_BIN(top)) found = gst_bin_get_by_name(GST_BIN(top), name);
  gst_object_unref(top);
  return found;
}

std::unique_ptr<Actuator> make_actuator(GstElement* source, const ActuatorConfig& config,
                                        std::string* why) {
  if (source == nullptr) {
    if (why) *why = "no source element";
    return nullptr;
  }
  GObject* object = G_OBJECT(source);
  const std::string factory = factory_name(source);
  gchar* name = gst_object_get_name(GST_OBJECT(source));
  const std::string who = std::string(name ? name : "?") + " (" +
                          (factory.empty() ? G_OBJECT_TYPE_NAME(object) : factory) + ")";
  g_free(name);

  // v4l2src and anything built like it: controls are ioctls on its device fd.
  if (factory == "v4l2src" ||
      (g_object_class_find_property(G_OBJECT_GET_CLASS(object), "device-fd") != nullptr &&
       config.exposure_property.empty() && config.gain_property.empty())) {
    return std::make_unique<V4l2Actuator>(source, config);
  }

  // libcamerasrc, or a source with its property names and types.
  if (factory == "libcamerasrc" || LibcameraActuator::looks_like_libcamera(object)) {
    if (!LibcameraActuator::has_controls(object)) {
      if (why) *why = "this libcamerasrc has no exposure controls; libcamera >= 0.4 needed";
      return nullptr;
    }
    return std::make_unique<LibcameraActuator>(source);
  }

  auto generic = PropertiesActuator::create(source, config);
  if (generic) return generic;
  if (why)
    *why = "source " + who +
           " has no exposure or gain control this element knows; set exposure-property and "
           "gain-property, or camera";
  return nullptr;
}

}  // namespace nae::gst

namespace nae::gst {

bool numeric_range(GParamSpec* pspec, double* minimum, double* maximum) {
  if (pspec == nullptr) return false;
#define NAE_RANGE(TYPE, CTYPE)                                   \
  if (G_IS_PARAM_SPEC_##TYPE(pspec)) {                          \
    *minimum = static_cast<double>(G_PARAM_SPEC_##TYPE(pspec)->minimum); \
    *maximum = static_cast<double>(G_PARAM_SPEC_##TYPE(pspec)->maximum); \
    return true;                                                \
  }
  NAE_RANGE(INT, gint)
  NAE_RANGE(UINT, guint)
  NAE_RANGE(LONG, glong)
  NAE_RANGE(ULONG, gulong)
  NAE_RANGE(INT64, gint64)
  NAE_RANGE(UINT64, guint64)
  NAE_RANGE(FLOAT, gfloat)
  NAE_RANGE(DOUBLE, gdouble)
#undef NAE_RANGE
  return false;
}

bool set_numeric(GObject* object, GParamSpec* pspec, double value, double* written) {
  double lo = 0.0, hi = 0.0;
  if (object == nullptr || !numeric_range(pspec, &lo, &hi) || !std::isfinite(value)) return false;
  value = std::clamp(value, lo, hi);
  GValue v = G_VALUE_INIT;
  g_value_init(&v, G_PARAM_SPEC_VALUE_TYPE(pspec));
  const double r = std::round(value);
  double out = r;
  switch (G_TYPE_FUNDAMENTAL(G_PARAM_SPEC_VALUE_TYPE(pspec))) {
    case G_TYPE_INT: g_value_set_int(&v, static_cast<gint>(r)); break;
    case G_TYPE_UINT: g_value_set_uint(&v, static_cast<guint>(r)); break;
    case G_TYPE_LONG: g_value_set_long(&v, static_cast<glong>(r)); break;
    case G_TYPE_ULONG: g_value_set_ulong(&v, static_cast<gulong>(r)); break;
    case G_TYPE_INT64: g_value_set_int64(&v, static_cast<gint64>(r)); break;
    case G_TYPE_UINT64: g_value_set_uint64(&v, static_cast<guint64>(r)); break;
    case G_TYPE_FLOAT:
      g_value_set_float(&v, static_cast<gfloat>(value));
      out = static_cast<gfloat>(value);
      break;
    case G_TYPE_DOUBLE: g_value_set_double(&v, value); out = value; break;
    default: g_value_unset(&v); return false;
  }
  g_object_set_property(object, pspec->name, &v);
  g_value_unset(&v);
  if (written != nullptr) *written = out;
  return true;
}

bool get_numeric(GObject* object, GParamSpec* pspec, double* value) {
  if (object == nullptr || pspec == nullptr || (pspec->flags & G_PARAM_READABLE) == 0) return false;
  GValue v = G_VALUE_INIT;
  g_value_init(&v, G_PARAM_SPEC_VALUE_TYPE(pspec));
  g_object_get_property(object, pspec->name, &v);
  bool ok = true;
  switch (G_TYPE_FUNDAMENTAL(G_PARAM_SPEC_VALUE_TYPE(pspec))) {
    case G_TYPE_INT: *value = g_value_get_int(&v); break;
    case G_TYPE_UINT: *value = g_value_get_uint(&v); break;
    case G_TYPE_LONG: *value = static_cast<double>(g_value_get_long(&v)); break;
    case G_TYPE_ULONG: *value = static_cast<double>(g_value_get_ulong(&v)); break;
    case G_TYPE_INT64: *value = static_cast<double>(g_value_get_int64(&v)); break;
    case G_TYPE_UINT64: *value = static_cast<double>(g_value_get_uint64(&v)); break;
    case G_TYPE_FLOAT: *value = g_value_get_float(&v); break;
    case G_TYPE_DOUBLE: *value = g_value_get_double(&v); break;
    default: ok = false;
  }
  g_value_unset(&v);
  return ok && std::isfinite(*value);
}

bool set_off(GObject* object, const char* property, std::initializer_list<const char*> nicks) {
  GParamSpec* pspec = writable_property(object, property);
  if (pspec == nullptr) return false;
  if (G_IS_PARAM_SPEC_BOOLEAN(pspec)) {
    g_object_set(object, property, FALSE, nullptr);
    return true;
  }
  if (G_IS_PARAM_SPEC_ENUM(pspec)) {
    GEnumClass* klass = G_PARAM_SPEC_ENUM(pspec)->enum_class;
    for (const char* nick : nicks) {
      if (GEnumValue* ev = g_enum_get_value_by_nick(klass, nick)) {
        g_object_set(object, property, ev->value, nullptr);
        return true;
      }
    }
  }
  return false;
}

}  // namespace nae::gst
