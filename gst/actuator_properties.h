// Any source whose exposure and gain are plain GObject properties: camsimsrc
// (`exposure-time` us, `gain` dB, plus its atomic `set-controls` action
// signal), aravissrc (`exposure` us, `gain` dB, `exposure-auto`/`gain-auto`),
// or whatever `exposure-property`/`gain-property` name, in the units given by
// `exposure-property-unit`/`gain-property-unit`.
#pragma once

#include "actuator.h"

namespace nae::gst {

class PropertiesActuator : public Actuator {
 public:
  // NULL when the source has neither property.
  static std::unique_ptr<Actuator> create(GstElement* source, const ActuatorConfig& config);
  ~PropertiesActuator() override;

  const char* kind() const override { return "properties"; }
  GstElement* element() const override { return source_; }
  ActuatorStatus prepare() override;
  bool gain_is_coded() const override { return has_gain() && config_.gain_property_unit == GainUnit::Code; }
  bool gain_scale_stated() const override { return config_.gain_db_per_unit_set; }
  double gain_db_per_unit() const override { return config_.gain_db_per_unit; }
  void set_gain_db_per_unit(double db) override { config_.gain_db_per_unit = db; }
  bool has_exposure() const override { return exposure_ != nullptr; }
  bool has_gain() const override { return gain_ != nullptr; }
  ControlLimits range() const override;
  bool read(ExposureGain* current) override;
  ActuatorStatus apply(const ExposureGain& target, std::uint64_t command_id,
                       ExposureGain* applied) override;
  bool reports_applied() const override { return set_controls_signal_ != 0 || command_id_ != nullptr; }

 private:
  PropertiesActuator(GstElement* source, const ActuatorConfig& config, GParamSpec* exposure,
                     GParamSpec* gain);
  // The gain property's value <-> dB, in gain-property-unit; Code counts from the
  // property's minimum.
  double gain_code_minimum() const;
  double gain_to_db(double value) const;
  double db_to_gain(double db) const;

  GstElement* source_;
  ActuatorConfig config_;
  GParamSpec* exposure_;
  GParamSpec* gain_;
  GParamSpec* command_id_ = nullptr;  // camsimsrc's `command-id` (guint64)
  guint set_controls_signal_ = 0;     // camsimsrc's "set-controls" (double, double, guint64)
};

}  // namespace nae::gst
