// Learns where a camera stops responding to exposure or gain commands.
//
// Some sources accept any value and clamp it silently: libcamerasrc's property ranges
// are the C type limits, not the camera's, and libcamera's UVC handler maps
// AnalogueGain to the webcam's gain code, whose range may end at 4x (12 dB) while the
// search box goes to 24 dB (issue 16).  Their read-back returns the requested value, so
// only the frames tell: image brightness rises with exposure x gain (the response is
// monotonic whatever the tone curve; EMVA 1288 linear sensor model before it), so a
// step up of one axis, the other held, that leaves the frame mean unchanged on a
// frame that is neither black nor clipped means the camera did not apply the higher
// value.  After `confirmations` such steps, the axis's ceiling is the highest value
// below which every flat step started.  Only ceilings are learned: a flat step
// cannot tell "above the maximum" from "below the minimum", and only the upper end
// is known to be wrong in practice.  Pure: no I/O.
#pragma once

#include <limits>
#include <vector>

#include "control/exposure.hpp"

namespace nae {

struct ResponseWatchParams {
  // Smallest step of one axis (in dB of signal: 20 log10 of the exposure ratio, or the
  // gain difference) that must change the image.  1.5 dB is 19 % more signal: after an
  // sRGB curve still about 7 % in mid-tones, far above the frame mean's noise.
  double min_step_db = 1.5;
  // A step "did nothing" when the frame mean changed by less than this fraction.
  double flat_fraction = 0.015;
  // Frames that can show a change: mean within [min_mean, max_mean] (8-bit codes) and at
  // most max_clip_fraction of pixels above the metric's tau_high (saturated pixels cannot
  // get brighter).  Dark pixels can: gain and exposure scale the signal above black, so
  // the metric's low-clip fraction is not a reason to ignore a frame.
  double min_mean = 5.0;
  double max_mean = 200.0;
  double max_clip_fraction = 0.02;
  // Exposure steps smaller than this can land on the same control value: UVC counts
  // exposure time in 100 us units (UVC 1.5, 4.2.2.1.4) and libcamera's UVC handler
  // truncates to them, so 221 -> 263 us is the same 200 us and looks flat.
  double exposure_quantum_us = 100.0;
  // Flat steps needed before a ceiling is set (one could be a scene change).
  unsigned confirmations = 2;
  // Frames of one setting needed before it can show a flat step against the setting
  // right before it; they must agree within flat_fraction (a frame of the previous
  // setting attributed to this one, as a miscounted settle gives, would otherwise
  // make a real step look flat).
  unsigned min_frames = 2;

  bool valid() const;
};

// One settled frame: the setting it was attributed to and what it showed.
struct ResponseSample {
  ExposureGain applied;
  double mean = 0.0;
  double high_clip_fraction = 0.0;
};

class ResponseWatch {
 public:
  explicit ResponseWatch(const ResponseWatchParams& params = {});

  // Adds a frame; returns true when a ceiling was lowered by it.
  bool add(const ResponseSample& sample);
  // Learned ceilings; +infinity while none is known.
  double exposure_ceiling_us() const { return exposure_ceiling_us_; }
  double gain_ceiling_db() const { return gain_ceiling_db_; }
  // The flat step that set the last ceiling (for the warning): from -> to.
  double last_flat_from() const { return last_from_; }
  double last_flat_to() const { return last_to_; }
  // Narrows `limits` to the learned ceilings (never below their minimums).
  ControlLimits narrow(ControlLimits limits) const;
  // Forgets everything (new camera).
  void reset();

 private:
  struct Group {  // consecutive frames of one setting
    ExposureGain at;
    double mean_sum = 0.0;
    double mean_min = 0.0, mean_max = 0.0;
    unsigned frames = 0;
    bool informative = true;
    double mean() const { return frames ? mean_sum / frames : 0.0; }
  };
  bool informative(const ResponseSample& s) const;
  bool compare(const Group& a, const Group& b, bool adjacent);
  bool flat_step(double lower, double upper, bool gain_axis);

  ResponseWatchParams p_;
  std::vector<Group> groups_;  // the last few settings, newest last
  double exposure_ceiling_us_ = std::numeric_limits<double>::infinity();
  double gain_ceiling_db_ = std::numeric_limits<double>::infinity();
  // Lowest lower end of a step that did change the image, per axis: a ceiling needs
  // evidence that the axis responds below it (an axis that never responds is dead,
  // which is not a ceiling).
  double exposure_responds_from_ = std::numeric_limits<double>::infinity();
  double gain_responds_from_ = std::numeric_limits<double>::infinity();
  // Flat steps seen per axis and the highest lower end among them.
  unsigned exposure_flat_ = 0, gain_flat_ = 0;
  double exposure_flat_top_ = 0.0, gain_flat_top_ = -std::numeric_limits<double>::infinity();
  double last_from_ = 0.0, last_to_ = 0.0;
};

}  // namespace nae
