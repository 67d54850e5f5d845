// Controller factory used by the tools and the GStreamer element.
#pragma once

#include <memory>
#include <string>

#include "control/controller.hpp"
#include "control/exposure.hpp"
#include "control/gradient_ascent_controller.hpp"
#include "control/ladder_search_controller.hpp"
#include "control/mean_brightness_controller.hpp"
#include "control/nelder_mead_controller.hpp"

namespace nae {

// "nelder-mead" (the paper's Algorithm 1; aliases "noise-aware", "nm"), "ladder" (alias
// "ladder-search": LadderSearchController, issue 15), "mean" (alias "mean-brightness") or
// "gradient-ascent" (alias "ga"; default GradientAscentParams).
// Returns nullptr for an unknown name.
std::unique_ptr<ExposureController> make_controller(const std::string& name,
                                                    const ControlLimits& limits = {},
                                                    const NelderMeadParams& nm = {},
                                                    const MeanBrightnessParams& mean = {},
                                                    const LadderSearchParams& ladder = {});

// Clamp limits to a sane box: min > 0, max >= min, max exposure capped by frame_interval_us
// when that is > 0.  Swaps reversed bounds.
ControlLimits sanitize_limits(const ControlLimits& limits, double frame_interval_us = 0.0);

}  // namespace nae
