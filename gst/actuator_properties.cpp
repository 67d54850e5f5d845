// Generic property actuator (camsimsrc, aravissrc, ...).
#include "actuator_properties.h"

#include <algorithm>
#include <cmath>

namespace nae::gst {

namespace {

GParamSpec* numeric_property(GObject* object, const std::string& configured,
                             std::initializer_list<const char*> guesses) {
  double lo, hi;
  if (!configured.empty()) {
    GParamSpec* p = writable_property(object, configured.c_str());
    return numeric_range(p, &lo, &hi) ? p : nullptr;
  }
  for (const char* name : guesses) {
    GParamSpec* p = writable_property(object, name);
    if (numeric_range(p, &lo, &hi)) return p;
  }
  return nullptr;
}

// The set-controls action signal with camsimsrc's signature, or 0.
guint find_set_controls(GObject* object) {
  guint id = g_signal_lookup("set-controls", G_OBJECT_TYPE(object));
  if (id == 0) return 0;
  GSignalQuery q;
  g_signal_query(id, &q);
  if ((q.signal_flags & G_SIGNAL_ACTION) == 0 || q.n_params != 3) return 0;
  const GType want[3] = {G_TYPE_DOUBLE, G_TYPE_DOUBLE, G_TYPE_UINT64};
  for (guint i = 0; i < 3; ++i)
    if ((q.param_types[i] & ~G_SIGNAL_TYPE_STATIC_SCOPE) != want[i]) return 0;
  return id;
}

}  // namespace

std::unique_ptr<Actuator> PropertiesActuator::create(GstElement* source,
                                                     const ActuatorConfig& config) {
  GObject* object = G_OBJECT(source);
  GParamSpec* exposure =
      numeric_property(object, config.exposure_property, {"exposure-time", "exposure"});
  GParamSpec* gain = numeric_property(object, config.gain_property, {"gain"});
  if (exposure == nullptr && gain == nullptr) return nullptr;
  return std::unique_ptr<Actuator>(new PropertiesActuator(source, config, exposure, gain));
}

PropertiesActuator::PropertiesActuator(GstElement* source, const ActuatorConfig& config,
                                       GParamSpec* exposure, GParamSpec* gain)
    : source_(GST_ELEMENT(gst_object_ref(source))),
      config_(config),
      exposure_(exposure),
      gain_(gain) {
  GObject* object = G_OBJECT(source_);
  // camsimsrc's conventions, only with its default property names and units.
  const bool defaults = config.exposure_property.empty() && config.gain_property.empty() &&
                        config.exposure_property_unit == TimeUnit::Microseconds &&
                        config.gain_property_unit == GainUnit::Decibel;
  if (defaults) {
    set_controls_signal_ = find_set_controls(object);
    GParamSpec* id = writable_property(object, "command-id");
    if (id != nullptr && G_PARAM_SPEC_VALUE_TYPE(id) == G_TYPE_UINT64) command_id_ = id;
  }
}

PropertiesActuator::~PropertiesActuator() { gst_object_unref(source_); }

double PropertiesActuator::gain_code_minimum() const {
  double lo = 0.0, hi = 0.0;
  return numeric_range(gain_, &lo, &hi) ? lo : 0.0;
}

double PropertiesActuator::gain_to_db(double value) const {
  switch (config_.gain_property_unit) {
    case GainUnit::Linear: return linear_to_db(std::max(value, 1e-6));
    case GainUnit::Code: return (value - gain_code_minimum()) * config_.gain_db_per_unit;
    case GainUnit::Decibel: break;
  }
  return value;
}

double PropertiesActuator::db_to_gain(double db) const {
  switch (config_.gain_property_unit) {
    case GainUnit::Linear: return db_to_linear(db);
    case GainUnit::Code:
      return gain_code_minimum() + (config_.gain_db_per_unit > 0.0 ? db / config_.gain_db_per_unit : 0.0);
    case GainUnit::Decibel: break;
  }
  return db;
}

ActuatorStatus PropertiesActuator::prepare() {
  GObject* object = G_OBJECT(source_);
  // aravissrc: exposure-auto / gain-auto enums with an "off" value.
  if (has_exposure()) set_off(object, "exposure-auto", {"off", "manual"});
  if (has_gain()) set_off(object, "gain-auto", {"off", "manual"});
  return {};
}

ControlLimits PropertiesActuator::range() const {
  ControlLimits r;
  double lo, hi;
  if (numeric_range(exposure_, &lo, &hi)) {
    r.exposure_min_us = time_to_us(lo, config_.exposure_property_unit);
    r.exposure_max_us = time_to_us(hi, config_.exposure_property_unit);
  }
  if (numeric_range(gain_, &lo, &hi)) {
    r.gain_min_db = gain_to_db(lo);
    r.gain_max_db = gain_to_db(hi);
  }
  return r;
}

bool PropertiesActuator::read(ExposureGain* current) {
  double v;
  bool any = false;
  if (has_exposure() && get_numeric(G_OBJECT(source_), exposure_, &v)) {
    current->exposure_us = time_to_us(v, config_.exposure_property_unit);
    any = true;
  }
  if (has_gain() && get_numeric(G_OBJECT(source_), gain_, &v)) {
    current->gain_db = gain_to_db(v);
    any = true;
  }
  return any;
}

ActuatorStatus PropertiesActuator::apply(const ExposureGain& target, std::uint64_t command_id,
                                         ExposureGain* applied) {
  const ControlLimits r = range();
  *applied = target;
  if (has_exposure())
    applied->exposure_us = std::clamp(target.exposure_us, r.exposure_min_us, r.exposure_max_us);
  if (has_gain()) applied->gain_db = std::clamp(target.gain_db, r.gain_min_db, r.gain_max_db);

  GObject* object = G_OBJECT(source_);
  if (set_controls_signal_ != 0 && has_exposure() && has_gain()) {
    // One atomic command: every frame tagged with command_id has both values.
    g_signal_emit(object, set_controls_signal_, 0, applied->exposure_us, applied->gain_db,
                  static_cast<guint64>(command_id));
    return {};
  }
  bool ok = true;
  double exposure_written = 0.0, gain_written = 0.0;
  if (has_exposure())
    ok = set_numeric(object, exposure_, us_to_time(applied->exposure_us, config_.exposure_property_unit),
                     &exposure_written) && ok;
  if (has_gain()) {
    const double g = db_to_gain(applied->gain_db);
    ok = set_numeric(object, gain_, g, &gain_written) && ok;
  }
  // Written last, so frames tagged with the id have both new values.
  if (command_id_ != nullptr) g_object_set(object, "command-id", static_cast<guint64>(command_id), nullptr);
  read(applied);
  if (!ok) return ActuatorStatus::failure("setting the exposure/gain properties failed", "set");
  // A source may refuse a value silently (GObject setters cannot fail): say
  // so once; the frames are attributed to what it reports, so nothing is
  // scored under a wrong label.
  std::string refused;
  auto check = [&](GParamSpec* p, double written, const char* what) {
    double now = 0.0;
    if (p == nullptr || !get_numeric(object, p, &now)) return;
    if (std::fabs(now - written) <= 1e-6 * std::max(1.0, std::fabs(written))) return;
    if (!refused.empty()) refused += ", ";
    refused += std::string(what) + " '" + p->name + "' = " + std::to_string(written) +
               " (reads back " + std::to_string(now) + ")";
  };
  check(exposure_, exposure_written, "exposure");
  check(gain_, gain_written, "gain");
  if (!refused.empty()) {
    gchar* name = gst_object_get_name(GST_OBJECT(source_));
    const std::string who = name ? name : "?";
    g_free(name);
    return ActuatorStatus::failure("source " + who + " did not take " + refused +
                                       "; frames are attributed to the values it reports",
                                   "refused");
  }
  return {};
}

}  // namespace nae::gst
