#include "control/exposure_split.hpp"

#include <algorithm>
#include <cmath>

#include "control/make_controller.hpp"

namespace nae {

ExposureSplit::ExposureSplit(const ControlLimits& limits) : limits_(sanitize_limits(limits)) {
  cap_stops_ = std::log2(limits_.exposure_max_us / limits_.exposure_min_us);
  max_stops_ = cap_stops_ + (limits_.gain_max_db - limits_.gain_min_db) / (20.0 * std::log10(2.0));
}

double ExposureSplit::stops_of(const ExposureGain& v) const {
  const double e = std::isfinite(v.exposure_us) && v.exposure_us > 0.0 ? v.exposure_us : limits_.exposure_min_us;
  const double g = std::isfinite(v.gain_db) ? v.gain_db : limits_.gain_min_db;
  const double stops = std::log2(std::max(e, limits_.exposure_min_us) / limits_.exposure_min_us) +
                       (std::max(g, limits_.gain_min_db) - limits_.gain_min_db) / (20.0 * std::log10(2.0));
  return std::min(max_stops_, std::max(0.0, stops));
}

ExposureGain ExposureSplit::split(double stops) const {
  const double s = std::isfinite(stops) ? std::min(max_stops_, std::max(0.0, stops)) : 0.0;
  ExposureGain v;
  const double e_stops = std::min(s, cap_stops_);
  v.exposure_us = std::min(limits_.exposure_max_us, limits_.exposure_min_us * std::exp2(e_stops));
  v.gain_db = std::min(limits_.gain_max_db, limits_.gain_min_db + (s - e_stops) * 20.0 * std::log10(2.0));
  return v;
}

double stops_to_mean(double mean, double target, double gamma) {
  const double m = std::isfinite(mean) ? std::min(255.0, std::max(1.0, mean)) : 1.0;
  return gamma * std::log2(std::max(1.0, target) / m);
}

double stops_between(const ExposureGain& from, const ExposureGain& to) {
  if (!(from.exposure_us > 0.0) || !(to.exposure_us > 0.0)) return std::nan("");
  return std::log2(to.exposure_us / from.exposure_us) +
         (to.gain_db - from.gain_db) / (20.0 * std::log10(2.0));
}

}  // namespace nae
