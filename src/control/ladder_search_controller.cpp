// Ladder search (issue 15): a coarse ladder over total exposure, local bisection, re-measured
// ties, hold with a scene watch.  Every probe is a command and is scored only from frames
// tagged with that command's id, as in NelderMeadController.
#include "control/ladder_search_controller.hpp"

#include <algorithm>
#include <cmath>

namespace nae {

namespace {

// Frames the metric cannot rank score below any valid frame, ordered by how far their
// mean is from a usable brightness (the rule of NelderMeadController).
constexpr double kInvalidBase = -1000.0;
constexpr double kSameStops = 1e-6;

double clamp_mean(double mean) { return std::isfinite(mean) ? std::min(255.0, std::max(0.0, mean)) : 0.0; }

}  // namespace

std::string LadderSearchParams::validate() const {
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!pos(rung_stops) || rung_stops > 8.0) return "rung_stops must be in (0, 8]";
  if (!pos(max_jump_stops) || max_jump_stops < rung_stops) return "max_jump_stops must be >= rung_stops";
  if (!std::isfinite(usable_mean_min) || !std::isfinite(usable_mean_max) || !std::isfinite(usable_target_mean) ||
      usable_mean_min < 0.0 || usable_mean_max > 255.0 || usable_mean_min >= usable_target_mean ||
      usable_target_mean >= usable_mean_max)
    return "need 0 <= usable_mean_min < usable_target_mean < usable_mean_max <= 255";
  if (!std::isfinite(past_peak_mean_climbing) || !std::isfinite(past_peak_mean_descending) ||
      past_peak_mean_climbing < 0.0 || past_peak_mean_descending > 255.0)
    return "past_peak_mean_climbing and past_peak_mean_descending must be in [0, 255]";
  if (!pos(drop_sds) || !pos(tie_sds)) return "drop_sds and tie_sds must be > 0";
  if (!pos(min_refine_stops)) return "min_refine_stops must be > 0";
  if (max_probes < 2) return "max_probes must be >= 2";
  if (falling_rungs < 1) return "falling_rungs must be >= 1";
  if (!pos(spread_prior_sd) || !pos(spread_prior_dof)) return "the spread prior must be > 0";
  if (probe_frames < 1 || probe_frames > 64) return "probe_frames must be in 1..64";
  return watch.validate();
}

LadderSearchController::LadderSearchController(const ControlLimits& limits, const LadderSearchParams& params)
    : split_(limits) {
  if (params.validate().empty()) params_ = params;
  spread_ = ScoreSpread(params_.spread_prior_sd, params_.spread_prior_dof);
  watch_.set_params(params_.watch);
}

void LadderSearchController::set_params(const LadderSearchParams& params) {
  if (!params.validate().empty()) return;
  params_ = params;
  spread_ = ScoreSpread(params_.spread_prior_sd, params_.spread_prior_dof);
  watch_.set_params(params_.watch);
  update_spread();
}

void LadderSearchController::set_limits(const ControlLimits& limits) {
  split_ = ExposureSplit(limits);
  reset();  // the stops axis changed meaning
}

void LadderSearchController::reset() {
  state_ = ControllerState::Idle;
  phase_ = Phase::Start;
  points_.clear();
  direction_ = 1;
  reversed_ = false;
  have_prev_ = false;
  falling_ = refines_ = remeasures_ = probes_ = 0;
  camera_stops_ = -1.0;
  pending_any_ = true;
  have_previous_ = false;
  pending_frames_ = 0;
  settle_left_ = 0;
  accum_ = Point{};
  update_spread();
  // next_id_ keeps increasing: ids stay unique across resets.
}

ExposureGain LadderSearchController::best() const {
  if (state_ == ControllerState::Converged) return split_.split(held_stops_);
  if (const Point* b = best_point()) return split_.split(b->stops);
  return split_.split(std::max(0.0, camera_stops_));
}

double LadderSearchController::best_score() const {
  if (state_ == ControllerState::Converged) return held_score_;
  const Point* b = best_point();
  return b ? b->score() : 0.0;
}

double LadderSearchController::frame_score(const FrameMeasurement& frame) const {
  const double mean = clamp_mean(frame.mean);
  if (!frame.valid || !std::isfinite(frame.score))
    return kInvalidBase - std::fabs(mean - params_.usable_target_mean);
  return std::max(frame.score, kInvalidBase + 1.0);
}

ControllerOutput LadderSearchController::finish_step(ControllerOutput out) const {
  out.state = state_;
  out.evaluations = probes_;
  return out;
}

ControllerOutput LadderSearchController::step(const FrameMeasurement& frame, const AppliedControls& applied) {
  ControllerOutput out;
  if (state_ == ControllerState::Idle) {
    reset();
    state_ = ControllerState::Searching;
  }
  if (pending_any_) {  // no command in flight: the applied values are the probe
    pending_any_ = false;
    pending_id_ = applied.command_id;
    pending_stops_ = split_.stops_of(applied.value);
    settle_left_ = 0;
  } else if (applied.command_id != pending_id_) {
    // Taken before the pending command landed: still at the previous probe, whose score it
    // refines for free (and gives the spread a repeat).  Not the pending probe's frame.
    if (params_.reuse_previous_frames && have_previous_ && applied.command_id == previous_id_ &&
        state_ == ControllerState::Searching) {
      if (Point* p = find(previous_stops_)) {
        const double sc = frame_score(frame);
        p->score_sum += sc;
        p->score_sq += sc * sc;
        p->mean_sum += clamp_mean(frame.mean);
        p->valid = p->valid && frame.valid && std::isfinite(frame.score);
        ++p->n;
        update_spread();
      }
    }
    // Resend a command that got lost.
    if (params_.command_timeout_frames > 0 && ++pending_frames_ >= params_.command_timeout_frames) {
      ControlCommand cmd;
      cmd.id = next_id_++;
      cmd.value = split_.split(pending_stops_);
      out.command = cmd;
      pending_id_ = cmd.id;
      pending_frames_ = 0;
    }
    return finish_step(out);
  }
  if (settle_left_ > 0) {
    --settle_left_;
    return finish_step(out);
  }
  out.used_frame = true;
  camera_stops_ = pending_stops_;
  const double score = frame_score(frame);
  const double mean = clamp_mean(frame.mean);

  if (state_ == ControllerState::Converged) {
    if (watch_.add(score, mean)) {
      kept_sum_sq_ += watch_.reference_sum_sq_dev();
      kept_dof_ += watch_.reference_count() - 1;
      const double from = held_stops_;
      reset();
      state_ = ControllerState::Searching;
      pending_any_ = false;
      pending_id_ = applied.command_id;
      camera_stops_ = pending_stops_ = from;
      out.restarted = true;
      // Restore the held brightness first (one predicted step), then search around it.
      double jump = stops_to_mean(watch_.window_mean(), watch_.reference_mean());
      jump = std::min(params_.max_jump_stops, std::max(-params_.max_jump_stops, jump));
      if (std::fabs(jump) < 0.25 * params_.rung_stops) {
        Point here;
        here.stops = from;
        here.n = 1;
        here.score_sum = watch_.window_score();
        here.score_sq = here.score_sum * here.score_sum;
        here.mean_sum = watch_.window_mean();
        here.valid = frame.valid && std::isfinite(frame.score);
        direction_ = here.mean() < params_.usable_target_mean ? 1 : -1;
        phase_ = Phase::Ladder;
        first_stops_ = from;
        points_.push_back(here);
        ++probes_;
        next_rung(here, &out);
      } else {
        direction_ = jump > 0.0 ? 1 : -1;
        phase_ = Phase::Ladder;
        first_stops_ = std::min(split_.max_stops(), std::max(0.0, from + jump));
        measure(first_stops_, &out);
      }
    }
    return finish_step(out);
  }

  accum_.score_sum += score;
  accum_.score_sq += score * score;
  accum_.mean_sum += mean;
  accum_.valid = accum_.valid && frame.valid && std::isfinite(frame.score);
  ++accum_.n;
  if (accum_.n < params_.probe_frames) return finish_step(out);
  Point s = accum_;
  s.stops = pending_stops_;
  accum_ = Point{};

  if (phase_ == Phase::Start) {
    const ExposureGain floor = split_.split(s.stops);
    const bool on_floor = std::fabs(floor.gain_db - applied.value.gain_db) < 0.05 &&
                          std::fabs(std::log2(std::max(1e-9, applied.value.exposure_us) / floor.exposure_us)) < 0.02;
    if (!on_floor) camera_stops_ = -1.0;  // same total, but not on the lowest-gain split
    begin_search(s.stops, s.mean(), s.mean() < params_.usable_target_mean ? 1 : -1);
    if (on_floor && std::fabs(first_stops_ - s.stops) < kSameStops) {
      on_measured(s, &out);  // the start is already a rung: score it, no command spent
    } else {
      measure(first_stops_, &out);
    }
    return finish_step(out);
  }
  on_measured(s, &out);
  return finish_step(out);
}

void LadderSearchController::begin_search(double stops, double mean, int direction) {
  // First rung: the equal-brightness point at the lowest gain, stepped into the usable band.
  direction_ = direction;
  phase_ = Phase::Ladder;
  double jump = 0.0;
  if (mean < params_.usable_mean_min)
    jump = std::min(params_.max_jump_stops, std::max(params_.rung_stops, stops_to_mean(mean, 1.5 * params_.usable_mean_min)));
  else if (mean > params_.usable_mean_max)
    jump = -std::min(params_.max_jump_stops,
                     std::max(params_.rung_stops, -stops_to_mean(mean, 0.8 * params_.usable_mean_max)));
  first_stops_ = std::min(split_.max_stops(), std::max(0.0, stops + jump));
}

void LadderSearchController::measure(double stops, ControllerOutput* out) {
  accum_ = Point{};
  pending_stops_ = stops;
  if (std::fabs(stops - camera_stops_) < kSameStops && !out->command) return;  // already there
  ControlCommand cmd;
  cmd.id = next_id_++;
  cmd.value = split_.split(stops);
  out->command = cmd;
  have_previous_ = !pending_any_ && camera_stops_ >= 0.0;
  previous_id_ = pending_id_;
  previous_stops_ = camera_stops_;
  pending_id_ = cmd.id;
  pending_any_ = false;
  pending_frames_ = 0;
  settle_left_ = params_.settle_frames;
}

LadderSearchController::Point* LadderSearchController::find(double stops) {
  for (Point& p : points_)
    if (std::fabs(p.stops - stops) < kSameStops) return &p;
  return nullptr;
}

const LadderSearchController::Point* LadderSearchController::best_point() const {
  const Point* b = nullptr;
  for (const Point& p : points_)
    if (!b || p.score() > b->score()) b = &p;
  return b;
}

void LadderSearchController::update_spread() {
  spread_.reset();
  spread_.add_group(kept_dof_ + 1, kept_sum_sq_);
  for (const Point& p : points_)
    if (p.valid && p.n > 1) spread_.add_group(p.n, p.score_sq - p.n * p.score() * p.score());
}

double LadderSearchController::margin(const Point& a, const Point& b, double sds) const {
  return sds * spread_.difference_sd(a.n, b.n);
}

void LadderSearchController::on_measured(const Point& sample, ControllerOutput* out) {
  ++probes_;
  Point* p = find(sample.stops);
  if (p) {
    p->score_sum += sample.score_sum;
    p->score_sq += sample.score_sq;
    p->mean_sum += sample.mean_sum;
    p->n += sample.n;
    p->valid = p->valid && sample.valid;
  } else {
    points_.push_back(sample);
  }
  const Point last = p ? *p : points_.back();
  update_spread();
  switch (phase_) {
    case Phase::Ladder: {
      // Falling: below the best and below the previous rung, both beyond the noise (on a
      // flat stretch of the dip one of the two fails half the time).
      const Point& b = *best_point();
      const bool below_best = last.score() < b.score() - margin(last, b, params_.tie_sds);
      const bool below_prev = have_prev_ && last.score() < prev_score_ - params_.tie_sds * spread_.difference_sd(last.n, 1);
      falling_ = (past_best(last) && below_best && below_prev) ? falling_ + 1 : 0;
      have_prev_ = true;
      prev_score_ = last.score();
      next_rung(last, out);
      return;
    }
    case Phase::Refine:
      refine(out);
      return;
    case Phase::Remeasure:
      remeasure_or_hold(out);
      return;
    default:
      return;
  }
}

bool LadderSearchController::ladder_done(const Point& last) const {
  if (probes_ >= params_.max_probes) return true;
  if (direction_ > 0 && (last.stops >= split_.max_stops() - kSameStops || last.mean() > params_.usable_mean_max))
    return true;
  if (direction_ < 0 && (last.stops <= kSameStops || last.mean() < params_.usable_mean_min)) return true;
  const Point& b = *best_point();
  if (past_best(last) && last.score() < b.score() - margin(last, b, params_.drop_sds)) return true;
  return falling_ >= params_.falling_rungs;
}

bool LadderSearchController::past_best(const Point& last) const {
  const Point& b = *best_point();
  return direction_ > 0 ? last.mean() > std::max(params_.past_peak_mean_climbing, b.mean())
                        : last.mean() < std::min(params_.past_peak_mean_descending, b.mean());
}

void LadderSearchController::next_rung(const Point& last, ControllerOutput* out) {
  if (ladder_done(last)) {
    const Point& b = *best_point();
    const double other = first_stops_ - direction_ * params_.rung_stops;
    if (!reversed_ && std::fabs(b.stops - first_stops_) < kSameStops && other >= -kSameStops &&
        other <= split_.max_stops() + kSameStops && probes_ < params_.max_probes) {
      // The best rung is the first: the peak may lie on the side the ladder did not visit.
      reversed_ = true;
      direction_ = -direction_;
      falling_ = 0;
      prev_score_ = b.score();
      measure(std::min(split_.max_stops(), std::max(0.0, other)), out);
      return;
    }
    refine(out);
    return;
  }
  double step = params_.rung_stops;
  if (direction_ > 0 && last.mean() < params_.usable_mean_min)
    step = std::max(step, std::min(params_.max_jump_stops, stops_to_mean(last.mean(), 1.5 * params_.usable_mean_min)));
  if (direction_ < 0 && last.mean() > params_.usable_mean_max)
    step = std::max(step, std::min(params_.max_jump_stops, -stops_to_mean(last.mean(), 0.8 * params_.usable_mean_max)));
  measure(std::min(split_.max_stops(), std::max(0.0, last.stops + direction_ * step)), out);
}

void LadderSearchController::refine(ControllerOutput* out) {
  phase_ = Phase::Refine;
  if (refines_ >= params_.refine_probes || probes_ >= params_.max_probes) {
    remeasure_or_hold(out);
    return;
  }
  const Point& b = *best_point();
  const Point* lower = nullptr;
  const Point* upper = nullptr;
  for (const Point& p : points_) {
    if (p.stops < b.stops - kSameStops && (!lower || p.stops > lower->stops)) lower = &p;
    if (p.stops > b.stops + kSameStops && (!upper || p.stops < upper->stops)) upper = &p;
  }
  const Point* toward = !lower ? upper : !upper ? lower : (upper->score() > lower->score() ? upper : lower);
  if (!toward || std::fabs(toward->stops - b.stops) < 2.0 * params_.min_refine_stops) {
    remeasure_or_hold(out);
    return;
  }
  ++refines_;
  measure(0.5 * (b.stops + toward->stops), out);
}

void LadderSearchController::remeasure_or_hold(ControllerOutput* out) {
  phase_ = Phase::Remeasure;
  const Point* a = best_point();
  const Point* second = nullptr;
  for (const Point& p : points_)
    if (&p != a && (!second || p.score() > second->score())) second = &p;
  if (!a || !second || remeasures_ >= params_.max_remeasures || probes_ >= params_.max_probes ||
      a->score() - second->score() >= margin(*a, *second, params_.tie_sds)) {
    hold(out);
    return;
  }
  // A near-tie: measure again the point resting on fewer frames (the one under the camera
  // when equal: it costs no command).
  const Point* pick = a->n < second->n ? a : second->n < a->n ? second
                      : std::fabs(second->stops - camera_stops_) < kSameStops ? second : a;
  ++remeasures_;
  measure(pick->stops, out);
}

void LadderSearchController::hold(ControllerOutput* out) {
  const Point* b = best_point();  // never null here (a probe was measured); guarded anyway
  held_stops_ = b ? b->stops : std::max(0.0, camera_stops_);
  held_score_ = b ? b->score() : 0.0;
  state_ = ControllerState::Converged;
  phase_ = Phase::Hold;
  out->converged = true;
  watch_.start();
  measure(held_stops_, out);
}

}  // namespace nae
