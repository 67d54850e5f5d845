// Online Nelder-Mead exposure/gain search (Shin et al., IROS 2019, Algorithm 1).
// The search is a state machine: every trial point is sent as a command and scored
// only from frames tagged with that command's id.
#include "control/nelder_mead_controller.hpp"

#include <algorithm>
#include <cmath>

#include "control/make_controller.hpp"

namespace nae {

namespace {

// Frames the metric cannot rank score below any valid frame, ordered by how far
// their mean is from a usable brightness, so the search still moves the right way.
constexpr double kInvalidBase = -1000.0;
constexpr double kSameTarget = 1e-6;  // normalised units

using Point = NelderMeadController::Point;

double clamp01(double v) { return std::min(1.0, std::max(0.0, v)); }

double linf(const Point& a, const Point& b) {
  return std::max(std::fabs(a[0] - b[0]), std::fabs(a[1] - b[1]));
}

Point lerp(const Point& from, const Point& to, double t) {
  return {from[0] + t * (to[0] - from[0]), from[1] + t * (to[1] - from[1])};
}

// Initial step along one axis: at least min_step, at most max_step in magnitude,
// pointing into the box (flipped at an edge, never zero unless the axis is empty).
double axis_step(double x0, double natural, double min_step, double max_step) {
  const double sign = natural < 0.0 ? -1.0 : 1.0;
  double mag = std::min(max_step, std::max(min_step, std::fabs(natural)));
  double step = sign * mag;
  if (x0 + step > 1.0 + 1e-12 || x0 + step < -1e-12) step = -step;
  if (x0 + step > 1.0 + 1e-12 || x0 + step < -1e-12) {
    // Box narrower than the step on both sides: go to the farther edge.
    step = (1.0 - x0 >= x0) ? (1.0 - x0) : -x0;
  }
  return step;
}

}  // namespace

std::string NelderMeadParams::validate() const {
  auto bad = [](double v) { return !std::isfinite(v); };
  if (bad(epsilon) || epsilon <= 0.0) return "epsilon must be > 0";
  if (bad(min_initial_step) || bad(max_initial_step) || min_initial_step <= 0.0 ||
      max_initial_step < min_initial_step || max_initial_step > 1.0)
    return "initial steps must satisfy 0 < min_initial_step <= max_initial_step <= 1";
  if (bad(reflection) || reflection <= 0.0) return "reflection must be > 0";
  if (bad(expansion) || expansion <= 1.0 || expansion <= reflection)
    return "expansion must be > 1 and > reflection";
  if (bad(contraction) || contraction <= 0.0 || contraction >= 1.0)
    return "contraction must be in (0, 1)";
  if (bad(shrink) || shrink <= 0.0 || shrink >= 1.0) return "shrink must be in (0, 1)";
  if (bad(polish_step) || polish_step <= 0.0 || polish_step > 1.0) return "polish_step must be in (0, 1]";
  if (bad(ridge_tie) || ridge_tie < 0.0) return "ridge_tie must be >= 0";
  if (bad(simplex_tolerance) || simplex_tolerance < 0.0) return "simplex_tolerance must be >= 0";
  if (bad(score_tolerance) || score_tolerance < 0.0) return "score_tolerance must be >= 0";
  if (max_evaluations < 3) return "max_evaluations must be >= 3";
  if (average_frames < 1) return "average_frames must be >= 1";
  if (start_frames < 1 || start_frames > 64) return "start_frames must be in 1..64";
  if (bad(degenerate_ratio) || degenerate_ratio < 0.0 || degenerate_ratio >= 0.5)
    return "degenerate_ratio must be in [0, 0.5)";
  if (bad(scene_change_mean) || scene_change_mean <= 0.0) return "scene_change_mean must be > 0";
  if (bad(scene_change_score) || scene_change_score <= 0.0)
    return "scene_change_score must be > 0";
  if (scene_change_frames < 1 || scene_change_frames > 64) return "scene_change_frames must be in 1..64";
  if (reference_frames < 2 || reference_frames > 64) return "reference_frames must be in 2..64";
  if (bad(usable_mean_min) || bad(usable_mean_max) || bad(usable_target_mean) ||
      usable_mean_min < 0.0 || usable_mean_max > 255.0 || usable_mean_min >= usable_mean_max ||
      usable_target_mean <= usable_mean_min || usable_target_mean >= usable_mean_max)
    return "need 0 <= usable_mean_min < usable_target_mean < usable_mean_max <= 255";
  return {};
}

namespace {
SceneWatchParams watch_params(const NelderMeadParams& p) {
  SceneWatchParams w;
  w.change_mean = p.scene_change_mean;
  w.change_score = p.scene_change_score;
  w.change_frames = p.scene_change_frames;
  w.reference_frames = p.reference_frames;
  return w;
}
}  // namespace

NelderMeadController::NelderMeadController(const ControlLimits& limits,
                                           const NelderMeadParams& params)
    : limits_(sanitize_limits(limits)) {
  if (params.validate().empty()) params_ = params;
  watch_.set_params(watch_params(params_));
}

void NelderMeadController::set_params(const NelderMeadParams& params) {
  if (params.validate().empty()) params_ = params;
  watch_.set_params(watch_params(params_));
}

void NelderMeadController::set_limits(const ControlLimits& limits) {
  limits_ = sanitize_limits(limits);
  reset();  // normalised coordinates changed meaning
}

void NelderMeadController::reset() {
  state_ = ControllerState::Idle;
  phase_ = Phase::Start;
  filled_ = 0;
  shrink_index_ = 0;
  evaluations_ = 0;
  preseek_steps_ = 0;
  reseeds_ = 0;
  polishes_ = 0;
  ridge_probe_ = false;
  ridge_steps_ = 0;
  confirms_ = 0;
  shrink_confirms_ = 0;
  restore_mean_ = 0.0;
  pending_any_ = true;
  pending_frames_ = 0;
  settle_left_ = 0;
  averaged_ = 0;
  need_frames_ = 0;
  score_sum_ = mean_sum_ = 0.0;
  applied_sum_ = {0.0, 0.0};
  all_valid_ = true;
  history_.clear();
  reuses_ = 0;
  have_best_ = false;
  watch_.start();
  // next_id_ keeps increasing: ids stay unique across resets.
}

NelderMeadController::Point NelderMeadController::to_unit(const ExposureGain& value) const {
  Point p{0.0, 0.0};
  const double span_e = std::log(limits_.exposure_max_us / limits_.exposure_min_us);
  if (span_e > 0.0 && std::isfinite(value.exposure_us) && value.exposure_us > 0.0)
    p[0] = clamp01(std::log(value.exposure_us / limits_.exposure_min_us) / span_e);
  const double span_g = limits_.gain_max_db - limits_.gain_min_db;
  if (span_g > 0.0 && std::isfinite(value.gain_db))
    p[1] = clamp01((value.gain_db - limits_.gain_min_db) / span_g);
  return p;
}

ExposureGain NelderMeadController::from_unit(const Point& p) const {
  ExposureGain v;
  const double span_e = std::log(limits_.exposure_max_us / limits_.exposure_min_us);
  v.exposure_us = limits_.exposure_min_us * std::exp(clamp01(p[0]) * span_e);
  v.exposure_us = std::min(limits_.exposure_max_us, std::max(limits_.exposure_min_us, v.exposure_us));
  v.gain_db = limits_.gain_min_db + clamp01(p[1]) * (limits_.gain_max_db - limits_.gain_min_db);
  return v;
}

NelderMeadController::Point NelderMeadController::clamp_unit(const Point& p) const {
  return {clamp01(p[0]), clamp01(p[1])};
}

ExposureGain NelderMeadController::best() const {
  if (state_ == ControllerState::Converged) return from_unit(held_.x);
  if (have_best_) return from_unit(best_.at);
  return from_unit({0.0, 0.0});
}

double NelderMeadController::best_score() const {
  if (state_ == ControllerState::Converged) return held_.score;
  return have_best_ ? best_.score : 0.0;
}

double NelderMeadController::effective_score(const FrameMeasurement& frame) const {
  const double mean = std::isfinite(frame.mean) ? std::min(255.0, std::max(0.0, frame.mean)) : 0.0;
  if (!frame.valid || !std::isfinite(frame.score))
    return kInvalidBase - std::fabs(mean - params_.usable_target_mean);
  // Keep a valid score above every penalty even for absurd metric values.
  return std::max(frame.score, kInvalidBase + 1.0);
}

bool NelderMeadController::accumulate(const FrameMeasurement& frame,
                                      const AppliedControls& applied, Sample* out) {
  if (pending_any_) {
    // No command in flight: the applied values are the trial point.
    pending_any_ = false;
    pending_id_ = applied.command_id;
    settle_left_ = 0;
  } else if (applied.command_id != pending_id_) {
    return false;  // stale: taken before the pending command landed
  }
  if (settle_left_ > 0) {
    --settle_left_;
    return false;
  }
  const Point at = to_unit(applied.value);
  consumed_ = true;
  score_sum_ += effective_score(frame);
  mean_sum_ += std::isfinite(frame.mean) ? std::min(255.0, std::max(0.0, frame.mean)) : 0.0;
  all_valid_ = all_valid_ && frame.valid && std::isfinite(frame.score);
  applied_sum_[0] += at[0];
  applied_sum_[1] += at[1];
  ++averaged_;
  if (averaged_ < (need_frames_ > 0 ? need_frames_ : params_.average_frames)) return false;
  const double n = static_cast<double>(averaged_);
  out->at = {applied_sum_[0] / n, applied_sum_[1] / n};
  out->score = score_sum_ / n;
  out->mean = mean_sum_ / n;
  out->valid = all_valid_;
  out->frames = averaged_;
  averaged_ = 0;
  need_frames_ = 0;
  score_sum_ = mean_sum_ = 0.0;
  applied_sum_ = {0.0, 0.0};
  all_valid_ = true;
  return true;
}

ControllerOutput NelderMeadController::step(const FrameMeasurement& frame,
                                            const AppliedControls& applied) {
  ControllerOutput out;
  if (state_ == ControllerState::Idle) {
    reset();
    state_ = ControllerState::Searching;
  }

  if (state_ == ControllerState::Converged) {
    if (!pending_any_ && applied.command_id != pending_id_) {
      // The hold command has not landed yet.
      if (params_.command_timeout_frames > 0 && ++pending_frames_ >= params_.command_timeout_frames)
        issue(held_.x, &out);
    } else {
      pending_any_ = false;
      pending_id_ = applied.command_id;
      const double score = effective_score(frame);
      const double mean = std::isfinite(frame.mean) ? frame.mean : 0.0;
      out.used_frame = true;
      if (watch_.add(score, mean)) {
        // Scene change: search again from the held point, scored by the window average
        // (read before reset() starts the watch afresh).
        const Point x0 = to_unit(applied.value);
        const double ref_mean = watch_.reference_mean();
        Sample s;
        s.at = x0;
        s.score = watch_.window_score();
        s.mean = std::min(255.0, std::max(0.0, watch_.window_mean()));
        s.valid = frame.valid && std::isfinite(frame.score);
        s.frames = watch_.window_size();
        reset();
        state_ = ControllerState::Searching;
        pending_any_ = false;
        pending_id_ = applied.command_id;
        out.restarted = true;
        restore_mean_ = std::min(params_.usable_mean_max, std::max(params_.usable_mean_min, ref_mean));
        evaluations_ = 0;
        last_at_ = x0;
        on_sample(s, &out);
      }
    }
    out.state = state_;
    out.evaluations = evaluations_;
    return out;
  }

  Sample s;
  consumed_ = false;
  if (!accumulate(frame, applied, &s)) {
    out.used_frame = consumed_;  // averaged into the pending trial point
    if (!pending_any_ && applied.command_id != pending_id_ && params_.command_timeout_frames > 0 &&
        ++pending_frames_ >= params_.command_timeout_frames) {
      issue(pending_target_, &out);  // lost command: send it again under a new id
    }
    out.state = state_;
    out.evaluations = evaluations_;
    return out;
  }
  out.used_frame = true;
  last_at_ = s.at;  // where the camera is now (cached samples do not move it)
  on_sample(s, &out);
  out.state = state_;
  out.evaluations = evaluations_;
  return out;
}

void NelderMeadController::issue(const Point& target_in, ControllerOutput* out) {
  const Point target = clamp_unit(target_in);
  if (phase_ != Phase::Preseek && phase_ != Phase::Hold && phase_ != Phase::Confirm) {
    for (const Cached& c : history_) {
      if (linf(c.target, target) < kSameTarget) {
        // Already scored in this search: reuse instead of spending frames.
        if (++reuses_ > 3 * params_.max_evaluations) {
          finish(out);
        } else {
          // A copy: on_sample may append to or clear history_ (begin_simplex), which
          // would leave a reference into it dangling (use after free, found by tests/fuzz).
          const Sample cached = c.sample;
          reusing_ = true;  // costs no frames, so not an evaluation of the budget
          on_sample(cached, out);
        }
        return;
      }
    }
  }
  ControlCommand cmd;
  cmd.id = next_id_++;
  cmd.value = from_unit(target);
  out->command = cmd;
  pending_id_ = cmd.id;
  pending_any_ = false;
  pending_target_ = target;
  pending_frames_ = 0;
  settle_left_ = params_.settle_frames;
  averaged_ = 0;
  need_frames_ = 0;
  score_sum_ = mean_sum_ = 0.0;
  applied_sum_ = {0.0, 0.0};
  all_valid_ = true;
}

bool NelderMeadController::preseek_target(const Sample& s, Point* target) const {
  const bool in_band = s.mean >= params_.usable_mean_min && s.mean <= params_.usable_mean_max;
  double target_mean = params_.usable_target_mean;
  if (restore_mean_ > 0.0) {
    // After a scene change: first restore the brightness the held point had.
    target_mean = restore_mean_;
    if (std::fabs(s.mean - target_mean) <= params_.scene_change_mean) return false;
  } else if (in_band) {
    return false;  // usable (or flat but not too dark/bright: nothing to seek)
  }
  // Brightness factor towards the target, through a ~2.2 gamma camera curve.
  double factor = std::pow(target_mean / std::max(1.0, s.mean), 2.2);
  factor = std::min(8.0, std::max(1.0 / 8.0, factor));
  ExposureGain v = from_unit(s.at);
  if (factor > 1.0) {  // exposure first, then gain
    const double e = std::min(limits_.exposure_max_us, v.exposure_us * factor);
    const double rest = factor * v.exposure_us / e;
    v.gain_db = std::min(limits_.gain_max_db, v.gain_db + 20.0 * std::log10(rest));
    v.exposure_us = e;
  } else {  // gain first, then exposure
    const double g = std::max(limits_.gain_min_db, v.gain_db + 20.0 * std::log10(factor));
    const double rest = factor / std::pow(10.0, (g - v.gain_db) / 20.0);
    v.exposure_us = std::max(limits_.exposure_min_us, v.exposure_us * rest);
    v.gain_db = g;
  }
  *target = to_unit(v);
  return linf(*target, s.at) > 1e-4;  // at the box limit: nothing to gain
}

void NelderMeadController::on_sample(const Sample& s, ControllerOutput* out) {
  const bool cached = reusing_;
  reusing_ = false;
  if (!have_best_ || s.score > best_.score) {
    best_ = s;
    have_best_ = true;
  }
  if (phase_ != Phase::Start && phase_ != Phase::Preseek && phase_ != Phase::Anchor) {
    // Remember by commanded target (the actuator may have moved the point).
    bool known = false;
    for (const Cached& c : history_) known = known || linf(c.target, pending_target_) < kSameTarget;
    if (!known) history_.push_back({pending_target_, s});
  }

  switch (phase_) {
    case Phase::Start:
    case Phase::Preseek: {
      Point target;
      const bool seek = preseek_steps_ < params_.max_preseek_steps && preseek_target(s, &target);
      restore_mean_ = 0.0;  // one restoring step only, then the usual band rule
      if (seek) {
        ++preseek_steps_;
        phase_ = Phase::Preseek;
        issue(target, out);
        return;
      }
      if (s.frames < params_.start_frames) {
        // Stay here for more frames of the first vertex (no command: one frame each).
        anchor_ = s;
        phase_ = Phase::Anchor;
        need_frames_ = params_.start_frames - s.frames;
        return;
      }
      evaluations_ = 1;
      begin_simplex(s, out);
      return;
    }
    case Phase::Anchor: {
      Sample a = anchor_;
      const double n0 = a.frames, n1 = s.frames;
      a.score = (a.score * n0 + s.score * n1) / (n0 + n1);
      a.mean = (a.mean * n0 + s.mean * n1) / (n0 + n1);
      a.at = lerp(a.at, s.at, n1 / (n0 + n1));
      a.valid = a.valid && s.valid;
      a.frames += s.frames;
      if (linf(best_.at, a.at) < kSameTarget || best_.score < a.score) best_ = a;
      evaluations_ = 1;
      begin_simplex(a, out);
      return;
    }
    case Phase::Hold:
      return;
    default:
      break;
  }

  if (!cached) ++evaluations_;
  switch (phase_) {
    case Phase::Initial:
      simplex_[filled_] = {s.at, s.score, s.mean, s.valid};
      ++filled_;
      if (filled_ < 3) {
        issue(initial_[filled_], out);
      } else if (polishes_ > 0 && ridge_probe_ && ridge_steps_ == 0 &&
                 simplex_[2].score >= ridge_top_ - params_.ridge_tie * std::max(1.0, std::fabs(ridge_top_))) {
        // The ridge step towards lower gain did not lose beyond the noise: walk on.  The
        // exposure vertex crosses the ridge (a brightness change, usually lucky if it wins).
        ridge_best_ = simplex_[2];
        ridge_top_ = std::max(ridge_top_, simplex_[2].score);
        ridge_steps_ = 1;
        if (!ridge_next(out)) end_ridge(out);
      } else if (polishes_ > 0 && simplex_[1].score < simplex_[0].score &&
                 simplex_[2].score < simplex_[0].score) {
        finish(out);  // polish found nothing better around the best vertex: done
      } else {
        iterate(out);
      }
      return;
    case Phase::Reflect: {
      reflected_ = s;
      const Point& xw = simplex_[2].x;
      if (s.score > simplex_[0].score) {
        phase_ = Phase::Expand;
        issue(lerp(centroid_, s.at, params_.expansion / params_.reflection), out);
      } else if (s.score > simplex_[1].score) {
        replace_worst(s);
        iterate(out);
      } else if (s.score > simplex_[2].score) {
        phase_ = Phase::ContractOut;
        issue(lerp(centroid_, s.at, params_.contraction), out);
      } else {
        phase_ = Phase::ContractIn;
        issue(lerp(centroid_, xw, params_.contraction), out);
      }
      return;
    }
    case Phase::Expand:
      replace_worst(s.score > reflected_.score ? s : reflected_);
      iterate(out);
      return;
    case Phase::ContractOut:
    case Phase::ContractIn: {
      const double bar = phase_ == Phase::ContractOut ? reflected_.score : simplex_[2].score;
      const bool accept = phase_ == Phase::ContractOut ? s.score >= bar : s.score > bar;
      if (accept) {
        replace_worst(s);
        iterate(out);
        return;
      }
      if (simplex_[0].samples < 2 && shrink_confirms_ < params_.max_shrink_confirms &&
          evaluations_ + 1 < params_.max_evaluations) {
        ++shrink_confirms_;
        phase_ = Phase::Confirm;
        issue(simplex_[0].x, out);
        return;
      }
      // Shrink towards the best vertex; the best keeps its score (not re-measured).
      phase_ = Phase::Shrink;
      shrink_index_ = 1;
      initial_[1] = lerp(simplex_[0].x, simplex_[1].x, params_.shrink);
      initial_[2] = lerp(simplex_[0].x, simplex_[2].x, params_.shrink);
      issue(initial_[1], out);
      return;
    }
    case Phase::Reseed:
      replace_worst(s);
      iterate(out);
      return;
    case Phase::Confirm: {
      Vertex& b = simplex_[0];
      const double n = b.samples;
      b.score = (b.score * n + s.score) / (n + 1.0);
      b.mean = (b.mean * n + s.mean) / (n + 1.0);
      b.valid = b.valid && s.valid;
      ++b.samples;
      for (Cached& c : history_) {
        if (linf(c.sample.at, b.x) < kSameTarget) {
          c.sample.score = b.score;
          c.sample.mean = b.mean;
        }
      }
      if (have_best_ && linf(best_.at, b.x) < kSameTarget) best_.score = b.score;
      iterate(out);
      return;
    }
    case Phase::Ridge:
      if (s.score >= ridge_top_ - params_.ridge_tie * std::max(1.0, std::fabs(ridge_top_))) {
        ridge_best_ = {s.at, s.score, s.mean, s.valid};
        ridge_top_ = std::max(ridge_top_, s.score);
        ++ridge_steps_;
        if (ridge_steps_ <= params_.max_ridge_steps && ridge_next(out)) return;
      }
      end_ridge(out);
      return;
    case Phase::Shrink:
      simplex_[shrink_index_] = {s.at, s.score, s.mean, s.valid};
      if (shrink_index_ == 1) {
        shrink_index_ = 2;
        issue(initial_[2], out);
      } else {
        iterate(out);
      }
      return;
    default:
      return;
  }
}

void NelderMeadController::begin_simplex(const Sample& s0, ControllerOutput* out) {
  // Algorithm 1, step 1(b): h from the mean intensity J of the current image.
  const double j = std::min(255.0, std::max(0.0, s0.mean));
  const double h = j >= 128.0 ? -(j / 255.0) / params_.epsilon : params_.epsilon * (1.0 - j / 255.0);
  // Step 1(c) multiplies the parameter by (1 + h); here each parameter's brightness
  // factor is (1 + h) and the step is taken in normalised units (1 + h >= 0.41 > 0).
  const double factor = 1.0 + h;
  const double span_e = std::log(limits_.exposure_max_us / limits_.exposure_min_us);
  const double span_g = limits_.gain_max_db - limits_.gain_min_db;
  const double natural_e = span_e > 0.0 ? std::log(factor) / span_e : 0.0;
  const double natural_g = span_g > 0.0 ? 20.0 * std::log10(factor) / span_g : 0.0;
  const Point x0 = s0.at;
  const double step_e = span_e > 0.0 ? axis_step(x0[0], natural_e, params_.min_initial_step,
                                                 params_.max_initial_step)
                                     : 0.0;
  const double step_g = span_g > 0.0 ? axis_step(x0[1], natural_g, params_.min_initial_step,
                                                 params_.max_initial_step)
                                     : 0.0;
  simplex_[0] = {x0, s0.score, s0.mean, s0.valid,
                 std::max(1u, s0.frames / std::max(1u, params_.average_frames))};
  search_start_ = x0;
  filled_ = 1;
  initial_[0] = x0;
  initial_[1] = {x0[0] + step_e, x0[1]};
  initial_[2] = {x0[0], x0[1] + step_g};
  history_.clear();
  history_.push_back({x0, s0});
  phase_ = Phase::Initial;
  issue(initial_[1], out);
}

void NelderMeadController::sort_simplex() {
  std::stable_sort(simplex_.begin(), simplex_.end(),
                   [](const Vertex& a, const Vertex& b) { return a.score > b.score; });
}

bool NelderMeadController::stop_now() const {
  // A single-frame best vertex keeps one evaluation of the budget for its confirmation.
  unsigned reserve = simplex_[0].samples < 2 && confirms_ < params_.max_confirms ? 1u : 0u;
  // And the polish round keeps its 3, plus 2 for its walk along the equal-brightness ridge.
  if (polishes_ < params_.polish_restarts && params_.max_evaluations > reserve + 12) reserve += 5;
  if (evaluations_ + reserve >= params_.max_evaluations) return true;
  const double size = std::max(linf(simplex_[1].x, simplex_[0].x), linf(simplex_[2].x, simplex_[0].x));
  if (size < params_.simplex_tolerance) return true;
  const double spread = simplex_[0].score - simplex_[2].score;
  // Penalised (invalid) vertices never count as "flat".
  return simplex_[0].valid && simplex_[2].valid &&
         spread <= params_.score_tolerance * std::max(1.0, std::fabs(simplex_[0].score));
}

void NelderMeadController::replace_worst(const Sample& s) {
  simplex_[2] = {s.at, s.score, s.mean, s.valid};
}

void NelderMeadController::iterate(ControllerOutput* out) {
  sort_simplex();
  if (stop_now()) {
    finish(out, evaluations_ + 2 < params_.max_evaluations);
    return;
  }
  if (reseed(out)) return;
  centroid_ = lerp(simplex_[0].x, simplex_[1].x, 0.5);
  const Point& xw = simplex_[2].x;
  const Point xr = clamp_unit({centroid_[0] + params_.reflection * (centroid_[0] - xw[0]),
                               centroid_[1] + params_.reflection * (centroid_[1] - xw[1])});
  // The box clamp can land the reflection on a vertex we already have; accepting it
  // would collapse the simplex, so treat it as a failed reflection and contract inside.
  if (linf(xr, simplex_[0].x) < kSameTarget || linf(xr, simplex_[1].x) < kSameTarget) {
    phase_ = Phase::ContractIn;
    reflected_ = {xr, simplex_[2].score, simplex_[2].mean, simplex_[2].valid};
    issue(lerp(centroid_, xw, params_.contraction), out);
    return;
  }
  phase_ = Phase::Reflect;
  issue(xr, out);
}

bool NelderMeadController::reseed(ControllerOutput* out) {
  if (reseeds_ >= params_.max_reseeds) return false;
  const Point& b = simplex_[0].x;
  const Point d1{simplex_[1].x[0] - b[0], simplex_[1].x[1] - b[1]};
  const Point d2{simplex_[2].x[0] - b[0], simplex_[2].x[1] - b[1]};
  const double l1 = std::hypot(d1[0], d1[1]);
  const double l2 = std::hypot(d2[0], d2[1]);
  const double longest = std::max({l1, l2, std::hypot(d1[0] - d2[0], d1[1] - d2[1])});
  if (longest <= 0.0) return false;
  const double area2 = std::fabs(d1[0] * d2[1] - d1[1] * d2[0]);
  if (area2 >= params_.degenerate_ratio * longest * longest) return false;
  // New vertex perpendicular to the best edge, into the box.
  const Point& d = l1 >= l2 ? d1 : d2;
  const double len = std::max(l1, l2);
  const Point n{-d[1] / len, d[0] / len};
  const double step = std::max(len, 2.0 * params_.simplex_tolerance);
  Point t{b[0] + step * n[0], b[1] + step * n[1]};
  auto inside = [](const Point& p) { return p[0] >= 0.0 && p[0] <= 1.0 && p[1] >= 0.0 && p[1] <= 1.0; };
  if (!inside(t)) t = {b[0] - step * n[0], b[1] - step * n[1]};
  t = clamp_unit(t);
  if (linf(t, b) < 0.5 * params_.simplex_tolerance) return false;
  ++reseeds_;
  phase_ = Phase::Reseed;
  issue(t, out);
  return true;
}

void NelderMeadController::finish(ControllerOutput* out, bool allow_polish) {
  sort_simplex();
  if (simplex_[0].samples < 2 && confirms_ < params_.max_confirms &&
      evaluations_ < params_.max_evaluations && reuses_ <= 3 * params_.max_evaluations) {
    ++confirms_;
    phase_ = Phase::Confirm;
    if (linf(simplex_[0].x, last_at_) < kSameTarget && !out->command) {
      // The camera is still at the best vertex: just take its next frames.
      averaged_ = 0;
      score_sum_ = mean_sum_ = 0.0;
      applied_sum_ = {0.0, 0.0};
      all_valid_ = true;
      need_frames_ = 0;
      return;
    }
    issue(simplex_[0].x, out);
    return;
  }
  if (allow_polish && polishes_ < params_.polish_restarts) {
    ++polishes_;
    const Point b = simplex_[0].x;
    Point step{0.0, 0.0};
    const double span_e = std::log(limits_.exposure_max_us / limits_.exposure_min_us);
    const double span_g = limits_.gain_max_db - limits_.gain_min_db;
    for (int i = 0; i < 2; ++i) {
      const bool axis_used = i == 0 ? span_e > 0.0 : span_g > 0.0;
      if (!axis_used) continue;
      const double travel = b[static_cast<std::size_t>(i)] - search_start_[static_cast<std::size_t>(i)];
      // No travel on this axis: Algorithm 1's sign (a bright image steps down).
      const bool down = std::fabs(travel) > 1e-9 ? travel < 0.0 : simplex_[0].mean >= 128.0;
      const double natural = down ? -params_.polish_step : params_.polish_step;
      step[static_cast<std::size_t>(i)] =
          axis_step(b[static_cast<std::size_t>(i)], natural, params_.polish_step, params_.polish_step);
    }
    simplex_[1] = simplex_[2] = simplex_[0];
    ridge_probe_ = false;
    ridge_steps_ = 0;
    filled_ = 1;
    initial_[0] = b;
    initial_[1] = {b[0] + step[0], b[1]};
    initial_[2] = {b[0], b[1] + step[1]};
    // Noise builds a ridge along lines of equal brightness (exposure x gain): across it
    // the score falls fast, along it slowly towards less gain (more light collected, less
    // amplified noise, Sec. III-C), a slope the frame-to-frame noise hides from a shrunk
    // simplex.  So the gain vertex steps along that line towards lower gain whenever the
    // exposure has room, instead of across the ridge.
    if (span_e > 0.0 && span_g > 0.0) {
      double dv = std::min(params_.polish_step, b[1]);          // gain down
      double du = dv * span_g * std::log(10.0) / 20.0 / span_e;  // same brightness
      if (b[0] + du > 1.0) {
        const double room = (1.0 - b[0]) / du;
        du *= room;
        dv *= room;
      }
      if (dv >= 0.5 * params_.polish_step) {
        initial_[2] = {b[0] + du, b[1] - dv};
        ridge_probe_ = true;
        ridge_step_ = {du, dv};
        ridge_top_ = simplex_[0].score;
      } else if (b[1] < 0.5 * params_.polish_step) {
        // On the gain floor (where the noise term puts most optima) the gain step only
        // climbs the steep side: probe the floor in both directions instead.
        const Point back = clamp_unit({b[0] - step[0], b[1]});
        if (linf(back, b) >= 0.5 * params_.polish_step) initial_[2] = back;
      } else if (b[0] > 1.0 - 1e-6) {
        // At the longest exposure (dim scenes): probe the gain in both directions.
        const Point back = clamp_unit({b[0], b[1] - step[1]});
        if (linf(back, b) >= 0.5 * params_.polish_step) initial_[1] = back;
      }
    }
    reseeds_ = 0;
    phase_ = Phase::Initial;
    issue(initial_[1], out);
    return;
  }
  held_ = simplex_[0];
  state_ = ControllerState::Converged;
  phase_ = Phase::Hold;
  watch_.start();
  out->converged = true;
  // Hold the best vertex (not the centroid, unlike the authors' live code).
  if (linf(last_at_, held_.x) > 1e-9) {
    out->command.reset();
    issue(held_.x, out);
  } else {
    out->command.reset();  // already in effect: keep accepting the current id
  }
}

bool NelderMeadController::ridge_next(ControllerOutput* out) {
  // Double the step (a line search along the ridge), stopping at the gain floor and the
  // longest exposure.
  if (evaluations_ >= params_.max_evaluations) return false;
  const Point& r = ridge_best_.x;
  double du = 2.0 * ridge_step_[0], dv = 2.0 * ridge_step_[1];
  // Less than half a polish step short of the gain floor: go all the way (the noise term
  // puts most optima there, and it saves an evaluation).
  if (dv > r[1] || r[1] - dv < 0.5 * params_.polish_step) {
    du *= r[1] / dv;
    dv = r[1];
  }
  if (r[0] + du > 1.0) {
    const double room = (1.0 - r[0]) / du;
    du *= room;
    dv *= room;
  }
  if (dv < 0.25 * params_.polish_step) return false;
  ridge_step_ = {du, dv};
  phase_ = Phase::Ridge;
  issue(clamp_unit({r[0] + du, r[1] - dv}), out);
  return true;
}

void NelderMeadController::end_ridge(ControllerOutput* out) {
  // Hold the lowest-gain point that tied (finish() ranks by score, so it gets all three).
  simplex_[0] = simplex_[1] = simplex_[2] = ridge_best_;
  ridge_probe_ = false;
  finish(out);
}

}  // namespace nae
