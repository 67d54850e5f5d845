// libcamerasrc actuator.  Properties set while PLAYING go into the next queued
// request; reading `exposure-time`/`analogue-gain` returns what the camera
// last reported.  No libcamerasrc attaches per-frame metadata, so frames are
// attributed with settle-frames (see NaeEngine in nae-engine.cpp).
#include "actuator_libcamera.h"

#include <algorithm>
#include <cmath>

namespace nae::gst {

namespace {

GParamSpec* typed(GObject* object, const char* name, GType type) {
  GParamSpec* pspec = writable_property(object, name);
  return pspec != nullptr && G_PARAM_SPEC_VALUE_TYPE(pspec) == type ? pspec : nullptr;
}

}  // namespace

bool LibcameraActuator::looks_like_libcamera(GObject* object) {
  if (g_object_class_find_property(G_OBJECT_GET_CLASS(object), "camera-name") == nullptr)
    return false;
  if (g_strcmp0(G_OBJECT_TYPE_NAME(object), "GstLibcameraSrc") == 0) return true;
  return typed(object, "exposure-time", G_TYPE_INT) != nullptr ||
         typed(object, "analogue-gain", G_TYPE_FLOAT) != nullptr;
}

bool LibcameraActuator::has_controls(GObject* object) {
  return typed(object, "exposure-time", G_TYPE_INT) != nullptr ||
         typed(object, "analogue-gain", G_TYPE_FLOAT) != nullptr;
}

LibcameraActuator::LibcameraActuator(GstElement* source)
    : source_(GST_ELEMENT(gst_object_ref(source))) {
  exposure_ = typed(G_OBJECT(source_), "exposure-time", G_TYPE_INT);
  gain_ = typed(G_OBJECT(source_), "analogue-gain", G_TYPE_FLOAT);
}

LibcameraActuator::~LibcameraActuator() { gst_object_unref(source_); }

ActuatorStatus LibcameraActuator::prepare() {
  GObject* object = G_OBJECT(source_);
  if (!has_exposure() && !has_gain())
    return ActuatorStatus::failure(
        "this libcamerasrc has no exposure controls; libcamera >= 0.4 needed");
  // >= 0.5 has a mode per control.  0.4 has only ae-enable, and libcamerasrc
  // 0.4.0 stores boolean properties as 32-bit integers: once set, its next read
  // aborts the process (fixed in 0.5.0).  So 0.4's AE is left as it is, and the
  // exposure is not driven: with a UVC camera's AE on (its default) a request
  // carrying ExposureTime fails (EACCES), libcamera drops the whole request, and
  // libcamerasrc 0.4.0 then aborts (std::queue::front() on an empty queue; seen
  // in tests/vm/run-libcamera.sh).  The gain alone applies.
  const bool has_modes = writable_property(object, "exposure-time-mode") != nullptr ||
                         writable_property(object, "analogue-gain-mode") != nullptr;
  if (!has_modes) {
    const bool drove_exposure = has_exposure();
    if (has_gain()) exposure_ = nullptr;
    return ActuatorStatus::failure(
        std::string("libcamerasrc without exposure-time-mode/analogue-gain-mode (libcamera < 0.5): "
                    "its auto-exposure is left as it is (setting ae-enable aborts libcamera 0.4)") +
        (drove_exposure && has_gain()
             ? "; driving analogue-gain only: with the camera's AE on, a request with an "
               "exposure-time fails and libcamerasrc 0.4 can abort (libcamera >= 0.5 switches "
               "the AE off and drives both)"
             : "; where the camera's AE is on it may reject or override the commanded values "
               "(libcamera >= 0.5 switches it off)"));
  }
  const bool exposure_manual = !has_exposure() || set_off(object, "exposure-time-mode", {"manual"});
  const bool gain_manual = !has_gain() || set_off(object, "analogue-gain-mode", {"manual"});
  if (!exposure_manual || !gain_manual)
    return ActuatorStatus::failure(
        "libcamerasrc: could not set exposure-time-mode/analogue-gain-mode to manual; "
        "its AE may override the commanded values");
  return {};
}

void LibcameraActuator::before_source_start() {
  // The same modes prepare() sets (and reports on): set here they reach the
  // camera with its start controls; libcamerasrc 0.7.1 drops a mode set later.
  GObject* object = G_OBJECT(source_);
  const ExposureGain start;  // what the engine takes as in effect before its first command
  if (has_exposure() && writable_property(object, "exposure-time-mode") != nullptr) {
    set_off(object, "exposure-time-mode", {"manual"});
    // With manual mode and no value, libcamera 0.7.1 started the UVC camera at its
    // minimum (ExposureTime 0 -> 100 us) some frames in, after frames at the
    // camera's own setting: start from the value the engine assumes instead.
    set_numeric(object, exposure_, start.exposure_us);
  }
  if (has_gain() && writable_property(object, "analogue-gain-mode") != nullptr) {
    set_off(object, "analogue-gain-mode", {"manual"});
    set_numeric(object, gain_, db_to_linear(start.gain_db));
  }
}

ControlLimits LibcameraActuator::range() const {
  ControlLimits r;
  double lo, hi;
  if (numeric_range(exposure_, &lo, &hi)) {
    r.exposure_min_us = std::max(lo, 1.0);
    r.exposure_max_us = std::max(hi, r.exposure_min_us);
  }
  if (numeric_range(gain_, &lo, &hi)) {
    // Analogue gain is linear and >= 1 (0 dB).
    r.gain_min_db = linear_to_db(std::max(lo, 1.0));
    r.gain_max_db = linear_to_db(std::max(hi, 1.0));
  }
  return r;
}

bool LibcameraActuator::read(ExposureGain* current) {
  double v;
  bool any = false;
  if (has_exposure() && get_numeric(G_OBJECT(source_), exposure_, &v) && v > 0.0) {
    current->exposure_us = v;
    any = true;
  }
  if (has_gain() && get_numeric(G_OBJECT(source_), gain_, &v) && v >= 1.0) {
    current->gain_db = linear_to_db(v);
    any = true;
  }
  return any;
}

ActuatorStatus LibcameraActuator::apply(const ExposureGain& target, std::uint64_t /*command_id*/,
                                        ExposureGain* applied) {
  *applied = target;
  bool ok = true;
  if (has_exposure()) ok = set_numeric(G_OBJECT(source_), exposure_, std::round(target.exposure_us)) && ok;
  if (has_gain()) ok = set_numeric(G_OBJECT(source_), gain_, db_to_linear(target.gain_db)) && ok;
  // What the properties hold after their own clamping; the camera reports
  // the values it really used only later, so frames are settled by count.
  const ControlLimits r = range();
  if (has_exposure())
    applied->exposure_us = std::clamp(std::round(target.exposure_us), r.exposure_min_us, r.exposure_max_us);
  if (has_gain()) applied->gain_db = std::clamp(target.gain_db, r.gain_min_db, r.gain_max_db);
  if (!ok) return ActuatorStatus::failure("libcamerasrc: setting exposure-time/analogue-gain failed");
  return {};
}

}  // namespace nae::gst
