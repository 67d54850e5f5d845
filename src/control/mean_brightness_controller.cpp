// Mean-brightness auto-exposure baseline (libcamera AGC style).
#include "control/mean_brightness_controller.hpp"

#include <algorithm>
#include <cmath>

#include "control/make_controller.hpp"

namespace nae {

std::string MeanBrightnessParams::validate() const {
  auto bad = [](double v) { return !std::isfinite(v); };
  if (bad(target_mean) || target_mean <= 0.0 || target_mean >= 255.0)
    return "target_mean must be in (0, 255)";
  if (bad(damping) || damping <= 0.0 || damping > 1.0) return "damping must be in (0, 1]";
  if (bad(dead_band) || dead_band < 0.0 || dead_band >= 1.0) return "dead_band must be in [0, 1)";
  if (bad(response_gamma) || response_gamma <= 0.0) return "response_gamma must be > 0";
  if (bad(exposure_stage_max_us) || exposure_stage_max_us < 0.0)
    return "exposure_stage_max_us must be >= 0";
  return {};
}

MeanBrightnessController::MeanBrightnessController(const ControlLimits& limits,
                                                   const MeanBrightnessParams& params)
    : limits_(sanitize_limits(limits)) {
  if (params.validate().empty()) params_ = params;
}

void MeanBrightnessController::set_params(const MeanBrightnessParams& params) {
  if (params.validate().empty()) params_ = params;
}

void MeanBrightnessController::set_limits(const ControlLimits& limits) {
  limits_ = sanitize_limits(limits);
  reset();
}

void MeanBrightnessController::reset() {
  state_ = ControllerState::Idle;
  pending_id_ = 0;
  settle_left_ = 0;
  on_target_ = 0;
}

ControllerOutput MeanBrightnessController::step(const FrameMeasurement& frame,
                                                const AppliedControls& applied) {
  ControllerOutput out;
  if (state_ == ControllerState::Idle) {
    state_ = ControllerState::Searching;
    pending_id_ = applied.command_id;
    settle_left_ = 0;
  }
  out.state = state_;
  if (applied.command_id != pending_id_) return out;  // stale frame
  if (settle_left_ > 0) {
    --settle_left_;
    return out;
  }
  out.used_frame = true;
  // A source may report garbage (NaN, inf, exposure <= 0): start from the box corner
  // instead, so best() and the next command stay finite (found by tests/fuzz).
  ExposureGain cur = applied.value;
  if (!std::isfinite(cur.exposure_us) || cur.exposure_us <= 0.0)
    cur.exposure_us = limits_.exposure_min_us;
  if (!std::isfinite(cur.gain_db)) cur.gain_db = limits_.gain_min_db;
  best_ = cur;

  const double mean = std::isfinite(frame.mean) ? std::min(255.0, std::max(0.5, frame.mean)) : 0.5;
  const double ratio = params_.target_mean / mean;
  bool on_target = std::fabs(mean / params_.target_mean - 1.0) <= params_.dead_band;

  ExposureGain next = cur;
  if (!on_target) {
    // Correction in linear light, damped in log space, at most 16x per update.
    double factor = std::pow(ratio, params_.response_gamma * params_.damping);
    factor = std::min(16.0, std::max(1.0 / 16.0, factor));
    const double cur_gain = std::pow(10.0, cur.gain_db / 20.0);
    const double total = cur.exposure_us * cur_gain * factor;  // us x linear gain
    const double gmin = std::pow(10.0, limits_.gain_min_db / 20.0);
    const double gmax = std::pow(10.0, limits_.gain_max_db / 20.0);
    const double stage = params_.exposure_stage_max_us > 0.0
                             ? std::min(limits_.exposure_max_us,
                                        std::max(limits_.exposure_min_us, params_.exposure_stage_max_us))
                             : limits_.exposure_max_us;
    // Exposure first (up to the stage limit) at minimum gain, then gain, then the rest
    // of the exposure range.
    double e = std::min(stage, std::max(limits_.exposure_min_us, total / gmin));
    double g = std::min(gmax, std::max(gmin, total / e));
    if (g >= gmax) e = std::min(limits_.exposure_max_us, std::max(e, total / g));
    next.exposure_us = e;
    next.gain_db = 20.0 * std::log10(g);
    const bool moves = std::fabs(std::log(next.exposure_us / cur.exposure_us)) > 1e-3 ||
                       std::fabs(next.gain_db - cur.gain_db) > 1e-3;
    if (!moves) on_target = true;  // pinned at a limit: nothing more to do
  }

  if (on_target) {
    ++on_target_;
    if (state_ == ControllerState::Searching && on_target_ >= std::max(1u, params_.locked_frames)) {
      state_ = ControllerState::Converged;
      out.converged = true;
    }
  } else {
    on_target_ = 0;
    if (state_ == ControllerState::Converged) {
      state_ = ControllerState::Searching;
      out.restarted = true;
    }
    ControlCommand cmd;
    cmd.id = next_id_++;
    cmd.value = next;
    out.command = cmd;
    pending_id_ = cmd.id;
    settle_left_ = params_.settle_frames;
  }
  out.state = state_;
  return out;
}

}  // namespace nae
