#include "control/gradient_ascent_controller.hpp"

#include <algorithm>
#include <cmath>

#include "control/make_controller.hpp"

namespace nae {

std::string GradientAscentParams::validate() const {
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!pos(probe) || probe > 0.5) return "probe must be in (0, 0.5]";
  if (!pos(min_step) || !pos(initial_step) || !pos(max_step) || min_step > initial_step ||
      initial_step > max_step || max_step > 2.0)
    return "need 0 < min_step <= initial_step <= max_step <= 2";
  if (!std::isfinite(grow) || grow < 1.0 || grow > 4.0) return "grow must be in [1, 4]";
  if (!pos(shrink) || shrink >= 1.0) return "shrink must be in (0, 1)";
  if (max_evaluations < 2) return "max_evaluations must be >= 2";
  return {};
}

GradientAscentController::GradientAscentController(const ControlLimits& limits,
                                                   const GradientAscentParams& params)
    : limits_(sanitize_limits(limits)) {
  if (params.validate().empty()) params_ = params;
}

void GradientAscentController::set_limits(const ControlLimits& limits) {
  limits_ = sanitize_limits(limits);
  reset();
}

void GradientAscentController::reset() {
  state_ = ControllerState::Idle;
  probing_ = false;
  have_best_ = false;
  evaluations_ = 0;
  pending_id_ = 0;
  settle_left_ = 0;
  waited_ = 0;
  last_sign_ = 0;
}

double GradientAscentController::to_t(const ExposureGain& v) const {
  const double emin = limits_.exposure_min_us, emax = limits_.exposure_max_us;
  const double e = std::isfinite(v.exposure_us) ? std::clamp(v.exposure_us, emin, emax) : emin;
  const double g = std::isfinite(v.gain_db) ? std::clamp(v.gain_db, limits_.gain_min_db, limits_.gain_max_db)
                                            : limits_.gain_min_db;
  const double te = emax > emin ? std::log(e / emin) / std::log(emax / emin) : 1.0;
  const double gr = limits_.gain_max_db - limits_.gain_min_db;
  const double tg = gr > 0.0 ? (g - limits_.gain_min_db) / gr : 0.0;
  // A setting off the exposure-then-gain path maps by its total brightness stage.
  return tg > 0.0 ? 1.0 + tg : te;
}

ExposureGain GradientAscentController::from_t(double t) const {
  t = std::isfinite(t) ? std::clamp(t, 0.0, 2.0) : 0.0;
  const double emin = limits_.exposure_min_us, emax = limits_.exposure_max_us;
  if (t <= 1.0) return {emin * std::pow(emax / emin, t), limits_.gain_min_db};
  return {emax, limits_.gain_min_db + (t - 1.0) * (limits_.gain_max_db - limits_.gain_min_db)};
}

void GradientAscentController::issue(double t, ControllerOutput* out) {
  ControlCommand cmd;
  cmd.id = next_id_++;
  cmd.value = from_t(t);
  out->command = cmd;
  pending_id_ = cmd.id;
  pending_t_ = t;
  settle_left_ = params_.settle_frames;
  waited_ = 0;
}

ControllerOutput GradientAscentController::step(const FrameMeasurement& frame,
                                                const AppliedControls& applied) {
  ControllerOutput out;
  if (state_ == ControllerState::Idle) {
    // Start on the exposure-then-gain path at the applied brightness stage.
    state_ = ControllerState::Searching;
    step_ = params_.initial_step;
    evaluations_ = 0;
    last_sign_ = 0;
    have_best_ = false;
    issue(to_t(applied.value), &out);
    out.state = state_;
    return out;
  }
  out.state = state_;
  if (state_ == ControllerState::Converged) return out;
  if (applied.command_id != pending_id_) {
    if (params_.command_timeout_frames > 0 && ++waited_ > params_.command_timeout_frames) issue(pending_t_, &out);
    return out;  // stale frame
  }
  if (settle_left_ > 0) {
    --settle_left_;
    return out;
  }
  out.used_frame = true;
  const double f = std::isfinite(frame.score) ? frame.score : -1e300;
  ++evaluations_;
  out.evaluations = evaluations_;
  if (!have_best_ || f > best_f_) {
    best_f_ = f;
    best_t_ = pending_t_;
    have_best_ = true;
  }
  if (!probing_) {
    t_ = pending_t_;
    f_ = f;
    dt_ = t_ + params_.probe <= 2.0 ? params_.probe : -params_.probe;
    probing_ = true;
    issue(t_ + dt_, &out);
    return out;
  }
  probing_ = false;
  const double slope = (f - f_) / dt_;
  int sign = slope > 0.0 ? 1 : slope < 0.0 ? -1 : 0;
  if (last_sign_ != 0 && sign != 0 && sign != last_sign_) step_ *= params_.shrink;
  else if (last_sign_ == sign && sign != 0) step_ = std::min(params_.max_step, step_ * params_.grow);
  if (sign != 0) last_sign_ = sign;
  // Flat score (e.g. both frames without gradient information): no derivative, so
  // step towards mid-grey instead of stopping on a black or white frame.
  if (sign == 0) sign = (std::isfinite(frame.mean) && frame.mean > 128.0) ? -1 : 1;
  const double next = std::clamp(t_ + sign * step_, 0.0, 2.0);
  const bool pinned = std::abs(next - t_) < 1e-9;  // at a bound, pushing outward
  if (pinned || step_ < params_.min_step || evaluations_ + 2 > params_.max_evaluations) {
    state_ = ControllerState::Converged;
    out.state = state_;
    out.converged = true;
    issue(best_t_, &out);  // hold the best setting measured
    return out;
  }
  issue(next, &out);
  return out;
}

}  // namespace nae
