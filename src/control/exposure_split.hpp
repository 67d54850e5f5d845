// Exposure/gain split: one "total exposure" axis in stops, realised exposure first up to
// its cap, then gain (libcamera libipa's ExposureModeHelper::splitExposure does the same
// with one stage).  Brightness of a linear sensor is proportional to exposure x gain
// (EMVA 1288), and at equal brightness less gain collects more light and amplifies less
// noise (Shin et al., IROS 2019, Sec. III-C), so the lowest gain that reaches a brightness
// is the point of the equal-brightness line to use.
#pragma once

#include "control/exposure.hpp"

namespace nae {

class ExposureSplit {
 public:
  explicit ExposureSplit(const ControlLimits& limits = {});

  // Total exposure of a setting in stops (log2) above (exposure_min_us, gain_min_db),
  // clamped to [0, max_stops()].  Non-finite values count as the minimum.
  double stops_of(const ExposureGain& value) const;
  // The lowest-gain setting with this total exposure: exposure first, then gain.
  ExposureGain split(double stops) const;
  // Total exposure of (exposure_max_us, gain_max_db).
  double max_stops() const { return max_stops_; }
  // Total exposure where the exposure reaches its cap (gain starts above it).
  double exposure_cap_stops() const { return cap_stops_; }
  const ControlLimits& limits() const { return limits_; }

 private:
  ControlLimits limits_;
  double cap_stops_ = 0.0;
  double max_stops_ = 0.0;
};

// Stops of brightness change that move an 8-bit frame mean from `mean` to `target` through
// a camera curve of exponent 1/gamma (sRGB-like: gamma 2.2); `mean` is floored at 1.
double stops_to_mean(double mean, double target, double gamma = 2.2);

// Change of total exposure from `from` to `to` in stops: log2 of the exposure ratio plus
// the gain difference (20 log10 2 = 6.02 dB per stop).  NaN unless both exposures are > 0.
double stops_between(const ExposureGain& from, const ExposureGain& to);

}  // namespace nae
