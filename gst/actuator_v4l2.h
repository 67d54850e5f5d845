// v4l2src: controls set through ioctls on the element's `device-fd`
// (valid from READY).  Controls are resolved by ID with VIDIOC_QUERYCTRL,
// never by name (names differ between kernels and drivers).
#pragma once

#include "actuator.h"

namespace nae::gst {

class V4l2Actuator : public Actuator {
 public:
  V4l2Actuator(GstElement* source, const ActuatorConfig& config);
  ~V4l2Actuator() override;

  const char* kind() const override { return "v4l2"; }
  GstElement* element() const override { return source_; }
  ActuatorStatus prepare() override;
  bool gain_is_coded() const override { return has_gain(); }
  bool gain_scale_stated() const override { return config_.gain_db_per_unit_set; }
  double gain_db_per_unit() const override { return config_.gain_db_per_unit; }
  void set_gain_db_per_unit(double db) override { config_.gain_db_per_unit = db; }
  bool has_exposure() const override { return exposure_.id != 0; }
  bool has_gain() const override { return gain_.id != 0; }
  ControlLimits range() const override;
  bool read(ExposureGain* current) override;
  ActuatorStatus apply(const ExposureGain& target, std::uint64_t command_id,
                       ExposureGain* applied) override;
  // apply() reads the controls back with VIDIOC_G_EXT_CTRLS: the driver's clamped values.
  bool applied_is_read_back() const override { return true; }

  struct Control {
    unsigned id = 0;  // 0: not controlled
    long long minimum = 0, maximum = 0, step = 1;
    std::string name;
  };

 private:
  int fd() const;
  // Code -> physical units and back.
  double exposure_us(long long code) const;
  double gain_db(long long code) const;
  long long exposure_code(double us) const;
  long long gain_code(double db) const;

  GstElement* source_;
  ActuatorConfig config_;
  double exposure_unit_us_ = 100.0;  // us per code of the resolved exposure control
  Control exposure_;
  Control gain_;
};

}  // namespace nae::gst
