// Actuators: how noiseawareae drives the exposure and gain of the element that
// produces its frames.  One interface, one file per kind of source:
//   actuator_v4l2.cpp        v4l2src, ioctls on its device-fd
//   actuator_libcamera.cpp   libcamerasrc >= 0.4 GObject properties
//   actuator_properties.cpp  any source with exposure/gain properties (camsimsrc, aravissrc, ...)
// actuator.cpp finds the source upstream and picks the kind.
//
// All methods are called from the streaming thread of noiseawareae only.
#pragma once

#include <gst/gst.h>

#include <initializer_list>
#include <memory>
#include <string>

#include "control/exposure.hpp"

namespace nae::gst {

enum class TimeUnit { Microseconds, Milliseconds, Nanoseconds };
// Code: a number without a unit; dB = (value - the property's minimum) x gain-db-per-unit.
enum class GainUnit { Decibel, Linear, Code };

// Settings of the noiseawareae element that describe the source.
struct ActuatorConfig {
  unsigned exposure_control_id = 0;   // V4L2 CID override; 0 = EXPOSURE_ABSOLUTE, then EXPOSURE
  unsigned gain_control_id = 0;       // V4L2 CID override; 0 = GAIN, then ANALOGUE_GAIN
  double exposure_unit_us = 100.0;    // us per unit of a V4L2 exposure control that is not EXPOSURE_ABSOLUTE
  double gain_db_per_unit = 0.1;      // dB per gain code above the control's minimum (V4L2, Code)
  bool gain_db_per_unit_set = false;  // stated by the user; else assumed, then measured
  std::string exposure_property;      // generic source: property name; empty = guess
  TimeUnit exposure_property_unit = TimeUnit::Microseconds;
  std::string gain_property;          // generic source: property name; empty = guess
  GainUnit gain_property_unit = GainUnit::Decibel;

  bool operator==(const ActuatorConfig& o) const {
    return exposure_control_id == o.exposure_control_id && gain_control_id == o.gain_control_id &&
           exposure_unit_us == o.exposure_unit_us && gain_db_per_unit == o.gain_db_per_unit &&
           gain_db_per_unit_set == o.gain_db_per_unit_set &&
           exposure_property == o.exposure_property &&
           exposure_property_unit == o.exposure_property_unit && gain_property == o.gain_property &&
           gain_property_unit == o.gain_property_unit;
  }
  bool operator!=(const ActuatorConfig& o) const { return !(*this == o); }
};

// Result of one call: what went wrong, for one bus warning (empty = fine).
struct ActuatorStatus {
  bool ok = true;
  std::string error;
  std::string key;  // kind of failure, stable across frames (warned about once per kind)
  static ActuatorStatus failure(std::string why, std::string kind = "") {
    return {false, std::move(why), std::move(kind)};
  }
};

class Actuator {
 public:
  virtual ~Actuator() = default;

  // "v4l2", "libcamera", "properties".
  virtual const char* kind() const = 0;
  // The element driven (borrowed; the actuator holds a reference).
  virtual GstElement* element() const = 0;

  // Switches the source's own auto-exposure/auto-gain off and learns the
  // controls' ranges.  Called once before the first apply().
  virtual ActuatorStatus prepare() = 0;
  // Called while the pipeline goes READY -> PAUSED, before the source starts
  // (downstream elements change state first).  For settings a source takes
  // only before it streams: libcamerasrc 0.7.1 on a UVC camera ignores
  // exposure-time-mode set while PLAYING (tests/vm/run-libcamera.sh).
  virtual void before_source_start() {}

  virtual bool has_exposure() const = 0;
  virtual bool has_gain() const = 0;
  // What the source can do, in us and dB; only the controlled axes are meaningful.
  virtual ControlLimits range() const = 0;

  // Values the source reports now (read-back); false when it cannot tell.
  virtual bool read(ExposureGain* current) = 0;

  // Commands `target` (clamped to range()); `applied` receives what the
  // source accepted (read back where possible).  `command_id` is passed to
  // sources that tag frames with it (camsimsrc).
  virtual ActuatorStatus apply(const ExposureGain& target, std::uint64_t command_id,
                               ExposureGain* applied) = 0;

  // True when the source attaches NaeAppliedControlsMeta carrying our
  // command ids, so settle-frames counting is not needed.
  virtual bool reports_applied() const { return false; }

  // True when read() returns what the camera really used (libcamerasrc: the
  // values of its latest completed request), so a command can be confirmed
  // by reading back instead of trusting settle-frames alone.
  virtual bool readback_confirms() const { return false; }

  // True when apply() reads back what the device really stored (V4L2 drivers
  // clamp a control on VIDIOC_S_EXT_CTRLS), so a silent clamp cannot happen.
  // Otherwise the engine watches the frames for commands that change nothing.
  virtual bool applied_is_read_back() const { return false; }

  // True when a command can be lost after apply() succeeded.  libcamerasrc
  // (0.4.0 to 0.7.1 at least, gstlibcamerasrc.cpp queueRequest) moves its
  // pending controls into a new request before it has a buffer for it, and
  // drops that request when its pool is empty: the first command of every
  // run in tests/vm/run-libcamera.sh never reached the camera.  The engine
  // sets such a command once more on the next frame and waits from there.
  virtual bool commands_may_be_dropped() const { return false; }

  // True when the gain control has no unit of its own (V4L2 gain codes, a property
  // in codes), so its dB are (code - minimum) x gain_db_per_unit().  Stated: the user
  // set gain-db-per-unit; otherwise it is an assumption the engine checks against the
  // frames (GainScaleWatch) and corrects with set_gain_db_per_unit().
  virtual bool gain_is_coded() const { return false; }
  virtual bool gain_scale_stated() const { return false; }
  virtual double gain_db_per_unit() const { return 0.0; }
  virtual void set_gain_db_per_unit(double /*db*/) {}
};

// The element upstream of `sinkpad` that makes the frames: follows pad peers
// through ghost pads and bins, and through any element with exactly one sink
// and one src pad (queues, capsfilters, converters).  Returns a new reference
// or NULL.  `path` receives the names walked, for the log.
GstElement* find_upstream_source(GstPad* sinkpad, std::string* path);

// The element called `name` in the pipeline containing `self` (searched from
// the top-level bin), new reference or NULL.
GstElement* find_element_by_name(GstElement* self, const char* name);

// Picks the actuator for `source`.  NULL with `why` set when the source has
// no exposure/gain control this element knows how to drive.
std::unique_ptr<Actuator> make_actuator(GstElement* source, const ActuatorConfig& config,
                                        std::string* why);

// Helpers shared by the kinds.
// The writable property `name` of `object`, or NULL.
GParamSpec* writable_property(GObject* object, const char* name);
const char* factory_name(GstElement* element);
double time_to_us(double value, TimeUnit unit);
double us_to_time(double us, TimeUnit unit);
double db_to_linear(double db);
// Numeric GObject properties of any fundamental type (int, uint, long, int64,
// float, double, ...) through doubles: the range the GParamSpec allows, a
// set clamped to it (rounded for integers), and a get.
bool numeric_range(GParamSpec* pspec, double* minimum, double* maximum);
// `written` (optional) receives the value really passed to the property
// (clamped, rounded for integer types).
bool set_numeric(GObject* object, GParamSpec* pspec, double value, double* written = nullptr);
bool get_numeric(GObject* object, GParamSpec* pspec, double* value);
// Turns a source's own auto mode off: a boolean property is set FALSE, an
// enum property to the first of `nicks` it has.  False when absent/impossible.
bool set_off(GObject* object, const char* property, std::initializer_list<const char*> nicks);
double linear_to_db(double linear);

}  // namespace nae::gst
