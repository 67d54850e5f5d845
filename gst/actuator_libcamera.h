// libcamerasrc: libcamera >= 0.4 exposes camera controls as GObject properties
// (`exposure-time` gint us, `analogue-gain` gfloat linear >= 1, `ae-enable`;
// >= 0.5 also `exposure-time-mode`/`analogue-gain-mode`).  Debian 12's 0.0.3
// has none of them: make_actuator() detects that and warns.
#pragma once

#include "actuator.h"

namespace nae::gst {

class LibcameraActuator : public Actuator {
 public:
  explicit LibcameraActuator(GstElement* source);
  ~LibcameraActuator() override;

  // Has libcamerasrc's distinctive properties (any version): `camera-name`,
  // and where present `exposure-time` as gint and `analogue-gain` as gfloat.
  static bool looks_like_libcamera(GObject* object);
  // Has at least one of the >= 0.4 control properties, writable.
  static bool has_controls(GObject* object);

  const char* kind() const override { return "libcamera"; }
  GstElement* element() const override { return source_; }
  ActuatorStatus prepare() override;
  void before_source_start() override;
  bool has_exposure() const override { return exposure_ != nullptr; }
  bool has_gain() const override { return gain_ != nullptr; }
  ControlLimits range() const override;
  bool read(ExposureGain* current) override;
  ActuatorStatus apply(const ExposureGain& target, std::uint64_t command_id,
                       ExposureGain* applied) override;
  bool readback_confirms() const override { return true; }
  bool commands_may_be_dropped() const override { return true; }

 private:
  GstElement* source_;
  GParamSpec* exposure_ = nullptr;  // exposure-time, gint microseconds
  GParamSpec* gain_ = nullptr;      // analogue-gain, gfloat linear
};

}  // namespace nae::gst
