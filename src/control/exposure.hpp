// Exposure parameters shared by the controllers, the simulator and the element.
#pragma once

#include <cmath>
#include <cstdint>

namespace nae {

struct ExposureGain {
  double exposure_us = 10000.0;  // exposure (integration) time, microseconds
  double gain_db = 0.0;          // sensor gain, decibels (0 dB = unity)
};

// The same setting to rounding (a resend, a read-back of what was set).
inline bool same_setting(const ExposureGain& a, const ExposureGain& b) {
  return std::fabs(a.exposure_us - b.exposure_us) <= 1e-6 * std::fabs(b.exposure_us) + 1e-9 &&
         std::fabs(a.gain_db - b.gain_db) <= 1e-6;
}

struct ControlLimits {
  double exposure_min_us = 100.0;
  double exposure_max_us = 33000.0;  // callers also cap this by the frame interval
  double gain_min_db = 0.0;
  double gain_max_db = 24.0;
};

// Values that were really in effect for one frame, and which command produced
// them.  Whoever delivers frames (simulator, source report, or the element's
// settle-frames count for sources that report nothing) tags each frame with
// the id of the newest command known to be in effect; frames taken before a
// command landed keep the older id, so a controller never scores stale frames
// (the role of libcamera's DelayedControls).
struct AppliedControls {
  ExposureGain value;
  std::uint64_t command_id = 0;  // 0: initial values, not commanded by the controller
};

struct ControlCommand {
  ExposureGain value;
  std::uint64_t id = 0;  // strictly increasing, starting at 1
};

}  // namespace nae
