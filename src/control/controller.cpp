#include "control/controller.hpp"

#include <algorithm>
#include <cmath>

#include "control/make_controller.hpp"

namespace nae {

const char* to_string(ControllerState state) {
  switch (state) {
    case ControllerState::Idle: return "idle";
    case ControllerState::Searching: return "searching";
    case ControllerState::Converged: return "converged";
  }
  return "unknown";
}

ControlLimits sanitize_limits(const ControlLimits& in, double frame_interval_us) {
  const ControlLimits def;
  ControlLimits l = in;
  auto fin = [](double v, double fallback) { return std::isfinite(v) ? v : fallback; };
  l.exposure_min_us = fin(l.exposure_min_us, def.exposure_min_us);
  l.exposure_max_us = fin(l.exposure_max_us, def.exposure_max_us);
  l.gain_min_db = fin(l.gain_min_db, def.gain_min_db);
  l.gain_max_db = fin(l.gain_max_db, def.gain_max_db);
  if (l.exposure_min_us > l.exposure_max_us) std::swap(l.exposure_min_us, l.exposure_max_us);
  if (l.gain_min_db > l.gain_max_db) std::swap(l.gain_min_db, l.gain_max_db);
  // Exposure is searched in log space: it must stay positive.
  l.exposure_min_us = std::max(l.exposure_min_us, 1.0);
  l.exposure_max_us = std::max(l.exposure_max_us, l.exposure_min_us);
  if (frame_interval_us > 0.0 && std::isfinite(frame_interval_us)) {
    l.exposure_max_us = std::max(l.exposure_min_us, std::min(l.exposure_max_us, frame_interval_us));
  }
  return l;
}

std::unique_ptr<ExposureController> make_controller(const std::string& name,
                                                    const ControlLimits& limits,
                                                    const NelderMeadParams& nm,
                                                    const MeanBrightnessParams& mean,
                                                    const LadderSearchParams& ladder) {
  if (name == "noise-aware" || name == "nelder-mead" || name == "nm") {
    return std::make_unique<NelderMeadController>(limits, nm);
  }
  if (name == "ladder" || name == "ladder-search") {
    return std::make_unique<LadderSearchController>(limits, ladder);
  }
  if (name == "mean" || name == "mean-brightness") {
    return std::make_unique<MeanBrightnessController>(limits, mean);
  }
  if (name == "gradient-ascent" || name == "ga") {  // zhang2017-style baseline (issue 8)
    return std::make_unique<GradientAscentController>(limits);
  }
  return nullptr;
}

}  // namespace nae
