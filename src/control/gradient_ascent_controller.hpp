// Gradient-ascent exposure control in the style of Zhang, Forster and Scaramuzza,
// ICRA 2017 (baseline of the paper's comparison): climb the metric score along one
// brightness coordinate by its (here finite-difference) derivative.  Zhang et al.
// control exposure only and differentiate the metric through the camera response;
// we have no response model in the controller, so the derivative is a forward
// difference of two measured frames, the step adapts Rprop-style (grow while the
// sign holds, halve on a sign change), and the coordinate continues into gain once
// exposure is at its limit (t in [0, 2]: t <= 1 exposure, log-spaced, at minimum gain;
// t > 1 maximum exposure and gain).  See docs/algorithm.md (gradient-ascent controller).
#pragma once

#include <cstdint>
#include <string>

#include "control/controller.hpp"
#include "control/exposure.hpp"

namespace nae {

struct GradientAscentParams {
  double probe = 0.03;          // forward-difference offset in t units
  double initial_step = 0.15;   // first move, t units
  double max_step = 0.4;
  double min_step = 0.01;       // converged when the step falls below this
  double grow = 1.3;            // step factor while the derivative keeps its sign
  double shrink = 0.5;          // ... when it flips
  unsigned max_evaluations = 40;  // frames scored per search (two per iteration)
  unsigned settle_frames = 0;   // frames of a new command discarded before use
  unsigned command_timeout_frames = 30;  // resend a command whose frames never come

  std::string validate() const;
};

class GradientAscentController : public ExposureController {
 public:
  explicit GradientAscentController(const ControlLimits& limits = {},
                                    const GradientAscentParams& params = {});

  ControllerOutput step(const FrameMeasurement& frame, const AppliedControls& applied) override;
  void reset() override;
  void set_limits(const ControlLimits& limits) override;
  const ControlLimits& limits() const override { return limits_; }
  ControllerState state() const override { return state_; }
  ExposureGain best() const override { return from_t(best_t_); }
  const char* name() const override { return "gradient-ascent"; }

  // Brightness coordinate of a setting and back (clamped to [0, 2]).
  double to_t(const ExposureGain& value) const;
  ExposureGain from_t(double t) const;

 private:
  void issue(double t, ControllerOutput* out);

  ControlLimits limits_;
  GradientAscentParams params_;
  ControllerState state_ = ControllerState::Idle;
  bool probing_ = false;   // the awaited frame is the probe at t_ + dt_
  double t_ = 0.0, f_ = 0.0;  // current point and its score
  double dt_ = 0.0;        // probe offset in use (sign flips at the upper end)
  double step_ = 0.0;
  int last_sign_ = 0;
  double best_t_ = 0.0, best_f_ = 0.0;
  bool have_best_ = false;
  unsigned evaluations_ = 0;
  std::uint64_t next_id_ = 1;
  std::uint64_t pending_id_ = 0;
  double pending_t_ = 0.0;
  unsigned settle_left_ = 0;
  unsigned waited_ = 0;
};

}  // namespace nae
