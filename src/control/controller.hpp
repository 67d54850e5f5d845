// Interface of the online exposure controllers (Nelder-Mead noise-aware search,
// mean-brightness baseline).  Pure: fed one frame at a time, no I/O, no clocks.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "control/exposure.hpp"

namespace nae {

enum class ControllerState {
  Idle,        // not started: no frame seen yet
  Searching,   // evaluating trial points (waiting for the commanded values to land)
  Converged,   // holding the best point, watching for scene changes
};

const char* to_string(ControllerState state);

// What the controller needs from one scored frame.
struct FrameMeasurement {
  double score = 0.0;  // metric score (higher is better)
  double mean = 0.0;   // mean intensity, 0..255
  bool valid = true;   // MetricResult::valid
};

struct ControllerOutput {
  std::optional<ControlCommand> command;  // set when new values must be applied
  ControllerState state = ControllerState::Idle;
  unsigned evaluations = 0;  // trial points scored in the current search
  bool converged = false;    // this step ended a search
  bool restarted = false;    // this step started a new search (scene change)
  bool used_frame = false;   // the frame was attributed to the pending trial point (or the hold)
};

class ExposureController {
 public:
  virtual ~ExposureController() = default;

  // Feed frame k: its measurement and the controls in effect when it was taken.
  virtual ControllerOutput step(const FrameMeasurement& frame, const AppliedControls& applied) = 0;

  // Forget any search; the next step starts from the applied values.
  virtual void reset() = 0;

  virtual void set_limits(const ControlLimits& limits) = 0;
  virtual const ControlLimits& limits() const = 0;
  virtual ControllerState state() const = 0;
  // Best point found so far (the held point once converged).
  virtual ExposureGain best() const = 0;
  virtual const char* name() const = 0;
};

}  // namespace nae
