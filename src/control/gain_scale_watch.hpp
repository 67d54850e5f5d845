// Measures, from the frames, how many dB one step of a unitless gain control is.
//
// V4L2_CID_GAIN and V4L2_CID_ANALOGUE_GAIN have no unit (the V4L2 control reference
// leaves the scale to the driver) and neither has UVC's processing-unit gain (UVC 1.5,
// 4.2.2.3.6), so the v4l2 actuator turns a code into dB with an assumed step
// (`gain-db-per-unit`, issue 16).  Whether the assumption holds shows in the image: on a
// static scene the frame mean is a monotonic function of the signal exposure x gain
// (EMVA 1288's linear sensor, then any monotonic tone curve: every pixel is monotonic
// in the signal, so their mean is), hence two settings with the same mean have the same
// exposure x gain.  For a frame B whose mean lies between the means of two exposures
// e1 < e2 at another gain A (a bracket, at most `max_bracket_stops` wide), the exposure
// e* at A that would give B's mean is interpolated (log mean against log exposure), and
// the gain difference the camera really applied is 20 log10(e* / e_B) dB.  That over the
// difference assumed is one estimate of the correction; the median over settings is the
// result.  The search makes such brackets when it visits another gain at a brightness
// between two exposures of one gain (a start at a high gain before the ladder at the
// lowest gain; revisits at the exposure cap).  Brackets of two gains at one exposure
// are not used: their width in signal is what is unknown, and over two stops of a
// compressive tone curve the interpolation is off by 20-30 % (tried).  The model
// assumed is the actuator's: dB linear in the code.
// Pure: no I/O.
#pragma once

#include <vector>

#include "control/exposure.hpp"

namespace nae {

struct GainScaleWatchParams {
  // Frames whose mean (8-bit full-range codes) is far from black and white, and not
  // mostly clipped.  Equal means still mean equal signal with clipping (each pixel
  // stays monotonic); the clipped part only flattens the mean's curve, which a narrow
  // bracket follows.  The noise that gain adds is folded only for pixels within a
  // sigma of a clip level (mean bias about 0.4 sigma each), few of all the pixels.
  double min_mean = 20.0;
  double max_mean = 220.0;
  double max_clip_fraction = 0.25;  // each of the low and the high tail
  // Frames of one setting needed before it takes part (a search lets one settled
  // frame pass per probe; a frame mean is steady to well under 1 %), and how far
  // apart the means of a setting's frames may be (relative): a frame still in
  // transition, or the scene moving, makes the setting unusable.
  unsigned min_frames = 1;
  double steady_fraction = 0.05;
  // A bracket's two exposures at most this far apart (stops): over that the tone
  // curve is close to a power law, so the log-log interpolation is close.  Their means
  // at least this far apart (log2): a flat pair says nothing.
  double max_bracket_stops = 1.5;
  double min_bracket_log2 = 0.05;
  // The gain difference really applied between the frame and its bracket at least
  // this (dB), so that the frame-mean noise is small against the step measured.
  double min_step_db = 3.0;
  // Estimates (one per setting) needed, and the spread (relative to their median:
  // each within half of it) that many must fit in before the median is the scale.
  // One: a search makes few brackets (often only its start), and estimates made
  // together that disagree (the scene moved) still make none known.
  unsigned estimates_needed = 1;
  double agreement = 0.15;
  // Settings remembered (oldest dropped).
  unsigned history = 40;

  bool valid() const;
};

// One settled, fully measured frame.
struct GainScaleSample {
  ExposureGain applied;  // gain in the actuator's assumed dB
  double mean = 0.0;
  double low_clip_fraction = 0.0;
  double high_clip_fraction = 0.0;
};

class GainScaleWatch {
 public:
  explicit GainScaleWatch(const GainScaleWatchParams& params = {});

  // Adds a frame; true when this frame made the scale known (once until reset()).
  bool add(const GainScaleSample& sample);
  // The measured dB per assumed dB (1.0 while not known).
  double scale() const { return scale_; }
  bool known() const { return known_; }
  // Estimates made so far (one per setting that a bracket framed).
  const std::vector<double>& estimates() const { return estimates_; }
  const GainScaleWatchParams& params() const { return p_; }
  // Forgets everything (new camera, new scale).
  void reset();

 private:
  struct Setting {
    ExposureGain at;
    double mean_sum = 0.0, mean_min = 0.0, mean_max = 0.0;
    unsigned frames = 0;
    double mean() const { return mean_sum / frames; }
  };
  bool usable(const GainScaleSample& s) const;
  // The estimate for `b` from its narrowest bracket; <= 0: none.
  double estimate_for(const Setting& b) const;
  void recompute();

  GainScaleWatchParams p_;
  std::vector<Setting> settings_;
  std::vector<double> estimates_;
  double scale_ = 1.0;
  bool known_ = false;
};

}  // namespace nae
