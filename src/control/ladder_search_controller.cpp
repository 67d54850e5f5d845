// Ladder search (issue 15): a coarse ladder over total exposure, a local refinement on both
// sides of the best point, re-measured ties, hold with a scene watch.  Every probe is a
// command; a frame is credited by its command id to the probe it was taken with.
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
  if (!std::isfinite(min_mean_follow) || min_mean_follow < 0.0 || min_mean_follow > 1.0)
    return "min_mean_follow must be in [0, 1]";
  if (!pos(drop_sds) || !pos(tie_sds)) return "drop_sds and tie_sds must be > 0";
  if (!pos(min_refine_stops)) return "min_refine_stops must be > 0";
  if (max_probes < 2) return "max_probes must be >= 2";
  if (falling_rungs < 1 || beyond_rungs < 1) return "falling_rungs and beyond_rungs must be >= 1";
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
  probes_sent_.clear();
  refine_queue_.clear();
  start_ = Point{};
  direction_ = 1;
  reversed_ = false;
  have_prev_ = false;
  beyond_ = falling_ = refines_ = refine_level_ = remeasures_ = probes_ = leg_ = 0;
  center_ = 0.0;
  window_ = 1e9;
  refine_step_ = params_.rung_stops;
  pending_frames_ = 0;
  update_spread();
  // next_id_ keeps increasing: ids stay unique across resets.
}

void LadderSearchController::Point::add(double sc, double m, bool ok) {
  score_sum += sc;
  score_sq += sc * sc;
  mean_sum += m;
  valid = valid && ok;
  ++n;
}

ExposureGain LadderSearchController::best() const {
  if (state_ == ControllerState::Converged) return split_.split(held_stops_);
  if (const Point* b = best_point()) return split_.split(b->stops);
  return split_.split(probes_sent_.empty() ? 0.0 : probes_sent_.back().stops);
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

LadderSearchController::Probe* LadderSearchController::find_probe(std::uint64_t id) {
  for (Probe& p : probes_sent_)
    if (p.id == id) return &p;
  return nullptr;
}

unsigned LadderSearchController::incomplete() const {
  unsigned n = 0;
  for (const Probe& p : probes_sent_) n += p.complete() ? 0u : 1u;
  return n;
}

double LadderSearchController::final_radius() const {
  return 1.5 * refine_step_;
}

bool LadderSearchController::can_issue() const { return incomplete() < (pipelined() ? 2u : 1u); }

ControllerOutput LadderSearchController::step(const FrameMeasurement& frame, const AppliedControls& applied) {
  ControllerOutput out;
  if (state_ == ControllerState::Idle) {
    reset();
    state_ = ControllerState::Searching;
  }
  if (probes_sent_.empty()) {  // first frame of a search: the applied values are the start probe
    Probe start;
    start.id = applied.command_id;
    start.stops = split_.stops_of(applied.value);
    const ExposureGain floor = split_.split(start.stops);
    start.rung = std::fabs(floor.gain_db - applied.value.gain_db) < 0.05 &&
                 std::fabs(std::log2(std::max(1e-9, applied.value.exposure_us) / floor.exposure_us)) < 0.02;
    start.need = params_.probe_frames;
    probes_sent_.push_back(start);
  }
  const double score = frame_score(frame);
  const double mean = clamp_mean(frame.mean);
  const bool ok = frame.valid && std::isfinite(frame.score);
  drop_superseded(applied.command_id);
  Probe* probe = find_probe(applied.command_id);
  const bool latest = probe && probe == &probes_sent_.back();
  if (!latest) {
    // Resend a command that got lost.
    if (params_.command_timeout_frames > 0 && ++pending_frames_ >= params_.command_timeout_frames) {
      ControlCommand cmd;
      cmd.id = next_id_++;
      cmd.value = split_.split(probes_sent_.back().stops);
      out.command = cmd;
      probes_sent_.back().id = cmd.id;
      pending_frames_ = 0;
    }
  } else {
    pending_frames_ = 0;
  }
  if (state_ == ControllerState::Converged) {
    if (latest) step_converged(score, mean, ok, applied.command_id, &out);
    return finish_step(out);
  }
  // Frames of an earlier probe are credited to it only with exact tagging (pipelining, or
  // frames taken before the latest command landed: free repeats).
  const bool credit = latest || (probe && (pipelined() || params_.reuse_previous_frames));
  if (!credit) return finish_step(out);
  if (probe->settle > 0) {
    --probe->settle;
    return finish_step(out);
  }
  out.used_frame = latest;
  if (probe->rung) {
    Point* p = find(probe->stops);
    if (!p) {
      points_.push_back(Point{});
      p = &points_.back();
      p->stops = probe->stops;
    }
    p->add(score, mean, ok);
  } else {
    start_.stops = probe->stops;
    start_.add(score, mean, ok);
  }
  ++probe->frames;
  update_spread();
  if (probe->frames == probe->need) {
    const Probe done = *probe;
    on_complete(done, &out);
  }
  if (state_ == ControllerState::Searching) plan(&out);
  return finish_step(out);
}

void LadderSearchController::step_converged(double score, double mean, bool ok, std::uint64_t id,
                                            ControllerOutput* out) {
  out->used_frame = true;
  if (watch_.add(score, mean)) {
    kept_sum_sq_ += watch_.reference_sum_sq_dev();
    kept_dof_ += watch_.reference_count() - 1;
    restart_from_hold(id, ok, out);
  }
}

void LadderSearchController::drop_superseded(std::uint64_t id) {
  // The camera applies commands in order: once a frame of a command arrives, an earlier
  // probe gets no more frames (superseded on the same frame, or lost): one without frames
  // is forgotten, one with frames is complete as it is.
  std::size_t at = probes_sent_.size();
  for (std::size_t i = 0; i < probes_sent_.size(); ++i)
    if (probes_sent_[i].id == id) at = i;
  if (at == probes_sent_.size() || at == 0) return;
  std::vector<Probe> kept;
  for (std::size_t i = 0; i < probes_sent_.size(); ++i) {
    Probe p = probes_sent_[i];
    if (i < at) {
      if (p.frames == 0) continue;
      p.need = std::min(p.need, p.frames);
    }
    kept.push_back(p);
  }
  probes_sent_.swap(kept);
}

void LadderSearchController::restart_from_hold(std::uint64_t held_id, bool ok, ControllerOutput* out) {
  const double from = held_stops_;
  reset();
  state_ = ControllerState::Searching;
  out->restarted = true;
  Probe here_probe;
  here_probe.id = held_id;
  here_probe.stops = from;
  here_probe.need = params_.probe_frames;
  // Restore the held brightness first (one predicted step), then search around it.
  double jump = stops_to_mean(watch_.window_mean(), watch_.reference_mean());
  jump = std::min(params_.max_jump_stops, std::max(-params_.max_jump_stops, jump));
  phase_ = Phase::Ladder;
  if (std::fabs(jump) < 0.25 * params_.rung_stops) {
    Point here;
    here.stops = from;
    here.n = 1;
    here.score_sum = watch_.window_score();
    here.score_sq = here.score_sum * here.score_sum;
    here.mean_sum = watch_.window_mean();
    here.valid = ok;
    here_probe.frames = here_probe.need;
    probes_sent_.push_back(here_probe);
    points_.push_back(here);
    direction_ = here.mean() < params_.usable_target_mean ? 1 : -1;
    first_stops_ = last_rung_stops_ = from;
    ++probes_;
    rung_measured(here, out);
  } else {
    // The held point's frames until the jump lands are frames of the new scene there.
    probes_sent_.push_back(here_probe);
    direction_ = jump > 0.0 ? 1 : -1;
    first_stops_ = last_rung_stops_ = std::min(split_.max_stops(), std::max(0.0, from + jump));
    measure(first_stops_, out);
  }
  if (state_ == ControllerState::Searching) plan(out);
}

void LadderSearchController::on_complete(const Probe& probe, ControllerOutput* out) {
  ++probes_;
  if (phase_ == Phase::Start) {
    start_search(probe, out);
    return;
  }
  if (phase_ == Phase::Ladder && probe.rung && probe.leg == leg_) {
    if (const Point* p = find(probe.stops)) rung_measured(*p, out);
  }
}

void LadderSearchController::start_search(const Probe& start, ControllerOutput* out) {
  const Point& s = start.rung ? *find(start.stops) : start_;
  begin_search(start.stops, s.mean(), s.mean() < params_.usable_target_mean ? 1 : -1);
  last_rung_stops_ = first_stops_;
  if (start.rung && std::fabs(first_stops_ - start.stops) < kSameStops) {
    rung_measured(s, out);  // the start is already a rung: score it, no command spent
  } else {
    measure(first_stops_, out);
  }
}

double LadderSearchController::darken_stops(double mean) const {
  // Past half-way from the band's top to white most of the frame is clipped and its mean no
  // longer measures the light: the curve's step is only a lower bound, take the largest.
  if (mean > 0.5 * (params_.usable_mean_max + 255.0)) return params_.max_jump_stops;
  return std::min(params_.max_jump_stops, std::max(params_.rung_stops, -stops_to_mean(mean, 0.8 * params_.usable_mean_max)));
}

void LadderSearchController::begin_search(double stops, double mean, int direction) {
  // First rung: the equal-brightness point at the lowest gain, stepped into the usable band.
  direction_ = direction;
  phase_ = Phase::Ladder;
  double jump = 0.0;
  if (mean < params_.usable_mean_min)
    jump = std::min(params_.max_jump_stops, std::max(params_.rung_stops, stops_to_mean(mean, 1.5 * params_.usable_mean_min)));
  else if (mean > params_.usable_mean_max)
    jump = -darken_stops(mean);
  first_stops_ = std::min(split_.max_stops(), std::max(0.0, stops + jump));
}

void LadderSearchController::measure(double stops, ControllerOutput* out) {
  Probe& last = probes_sent_.back();
  if (last.rung && std::fabs(stops - last.stops) < kSameStops && !out->command) {
    last.need = last.frames + params_.probe_frames;  // already there: its next frames
    return;
  }
  ControlCommand cmd;
  cmd.id = next_id_++;
  cmd.value = split_.split(stops);
  out->command = cmd;
  Probe p;
  p.id = cmd.id;
  p.stops = stops;
  p.need = params_.probe_frames;
  p.settle = params_.settle_frames;
  p.leg = leg_;
  probes_sent_.push_back(p);
  pending_frames_ = 0;
}

void LadderSearchController::plan(ControllerOutput* out) {
  if (out->command || !can_issue()) return;
  switch (phase_) {
    case Phase::Ladder:
      next_rung(out);
      return;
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

LadderSearchController::Point* LadderSearchController::find(double stops) {
  for (Point& p : points_)
    if (std::fabs(p.stops - stops) < kSameStops) return &p;
  return nullptr;
}

bool LadderSearchController::committed(double stops, double within) const {
  for (const Probe& p : probes_sent_)
    if (p.rung && std::fabs(p.stops - stops) < within) return true;
  return false;
}

const LadderSearchController::Point* LadderSearchController::nearest_measured(double stops) const {
  const Point* near = nullptr;
  auto consider = [&](const Point& p) {
    if (p.n == 0) return;
    if (!near || std::fabs(p.stops - stops) < std::fabs(near->stops - stops)) near = &p;
  };
  for (const Point& p : points_) consider(p);
  consider(start_);
  return near;
}

double LadderSearchController::mean_basis(double stops) const {
  const Point* near = nearest_measured(stops);
  return near ? near->mean() : params_.usable_target_mean;
}

double LadderSearchController::mean_at(double stops) const {
  const Point* near = nearest_measured(stops);
  if (!near) return params_.usable_target_mean;
  // Mean ~ light^(1/2.2) (the curve stops_to_mean() inverts); clipped to the code range.
  return std::min(255.0, near->mean() * std::exp2((stops - near->stops) / 2.2));
}

const LadderSearchController::Point* LadderSearchController::best_point() const {
  const Point* b = nullptr;
  for (const Point& p : points_)
    if (!b || p.score() > b->score()) b = &p;
  return b;
}

double LadderSearchController::smoothed(const Point& p, double radius) const {
  // Triangular kernel over the axis, each point weighted by its frames: the score is smooth
  // in the total exposure, the frame noise is not.  Unrankable neighbours do not count.
  double sum = 0.0, weight = 0.0;
  for (const Point& q : points_) {
    if (&q != &p && q.score() < 0.5 * kInvalidBase) continue;
    const double w = std::max(0.0, 1.0 - std::fabs(q.stops - p.stops) / radius) * q.n;
    sum += w * q.score();
    weight += w;
  }
  return weight > 0.0 ? sum / weight : p.score();
}

const LadderSearchController::Point* LadderSearchController::best_in_window(double radius,
                                                                            const Point* other_than) const {
  const Point* b = nullptr;
  double best = 0.0;
  for (const Point& p : points_) {
    if (&p == other_than || std::fabs(p.stops - center_) > window_ + kSameStops) continue;
    const double v = smoothed(p, radius);
    if (!b || v > best || (v == best && p.score() > b->score())) {
      b = &p;
      best = v;
    }
  }
  return b;
}

void LadderSearchController::update_spread() {
  spread_.reset();
  spread_.add_group(kept_dof_ + 1, kept_sum_sq_);
  // Only frames the search ranks: near saturation or black the noise estimate jumps between
  // its masked and fallback values, a spread the usable band never sees.
  for (const Point& p : points_)
    if (p.valid && p.n > 1 && p.mean() >= params_.usable_mean_min && p.mean() <= params_.usable_mean_max)
      spread_.add_group(p.n, p.score_sq - p.n * p.score() * p.score());
}

double LadderSearchController::margin(const Point& a, const Point& b, double sds) const {
  return sds * spread_.difference_sd(a.n, b.n);
}

void LadderSearchController::rung_measured(const Point& last, ControllerOutput* out) {
  // Falling: below the best and below the previous rung, both beyond the noise (on a flat
  // stretch of the dip one of the two fails half the time).
  const Point& b = *best_point();
  const bool below_best = last.score() < b.score() - margin(last, b, params_.tie_sds);
  const bool below_prev = have_prev_ && last.score() < prev_score_ - params_.tie_sds * spread_.difference_sd(last.n, 1);
  falling_ = (past_best(last) && below_best && below_prev) ? falling_ + 1 : 0;
  beyond_ = (past_best(last) && last.score() < b.score()) ? beyond_ + 1 : 0;
  have_prev_ = true;
  prev_score_ = last.score();
  if (ladder_done(last)) end_ladder(out);
}

bool LadderSearchController::ladder_done(const Point& last) const {
  if (probes_ >= params_.max_probes) return true;
  if (direction_ > 0 && (last.stops >= split_.max_stops() - kSameStops || last.mean() > params_.usable_mean_max))
    return true;
  if (direction_ < 0 && (last.stops <= kSameStops || last.mean() < params_.usable_mean_min)) return true;
  const Point& b = *best_point();
  if (past_best(last) && last.score() < b.score() - margin(last, b, params_.drop_sds)) return true;
  return falling_ >= params_.falling_rungs || beyond_ >= params_.beyond_rungs;
}

bool LadderSearchController::past_best(const Point& last) const {
  const Point& b = *best_point();
  const bool beyond = direction_ > 0
                          ? last.mean() > std::max(params_.past_peak_mean_climbing, b.mean())
                          : last.mean() < std::min(params_.past_peak_mean_descending, b.mean());
  if (!beyond) return false;
  const double exposure_stops = std::fabs(last.stops - b.stops);
  const double mean_stops = std::fabs(stops_to_mean(b.mean(), last.mean()));
  return mean_stops >= params_.min_mean_follow * exposure_stops;
}

void LadderSearchController::end_ladder(ControllerOutput* out) {
  const Point& b = *best_point();
  const double other = first_stops_ - direction_ * params_.rung_stops;
  // The peak may lie on the side the ladder did not visit when the best rung is the
  // first, or when no rung could be ranked (a low-contrast scene whose edges pass the
  // gamma cut only when bright): invalid rungs are ordered only by how near the target
  // mean they are.
  const bool first_is_best = std::fabs(b.stops - first_stops_) < kSameStops;
  if (!reversed_ && (first_is_best || !b.valid) && other >= -kSameStops &&
      other <= split_.max_stops() + kSameStops && probes_ < params_.max_probes) {
    reversed_ = true;
    ++leg_;
    direction_ = -direction_;
    falling_ = beyond_ = 0;
    prev_score_ = b.score();
    last_rung_stops_ = std::min(split_.max_stops(), std::max(0.0, other));
    if (can_issue()) measure(last_rung_stops_, out);
    else last_rung_stops_ = first_stops_;  // next_rung() steps there once a probe lands
    return;
  }
  // The refinement and the hold stay near the best smoothed rung (a lucky frame on a flat
  // stretch must not pull them across it), so the brightness settles after the ladder.
  // Exception: a raw best rung right above the smoothed one.  The score falls steeply past
  // an optimum just below the clipping cliff (the noise estimate loses its mask), so the
  // kernel favours the darker rung whose brighter neighbour is not yet clipped; centred
  // there, the window would stop the refinement short of the peak.
  window_ = 1e9;
  center_ = 0.0;
  center_ = best_in_window(1.5 * params_.rung_stops)->stops;
  const double raw_above = b.stops - center_;
  if (raw_above > kSameStops && raw_above <= params_.rung_stops + kSameStops) center_ = b.stops;
  window_ = 0.75 * params_.rung_stops;
  phase_ = Phase::Refine;
  next_refine_level();
}

void LadderSearchController::next_rung(ControllerOutput* out) {
  // Plan from the last rung commanded; while it is in flight its brightness is predicted.
  const double from = last_rung_stops_;
  if (!committed(from, kSameStops)) {  // a reversal waiting for a free slot
    measure(from, out);
    return;
  }
  const double mean = mean_at(from);
  // A rung in flight whose brightness is predicted from a frame too bright to rank: the
  // clipped mean says little about how far down the light is; wait for the rung's frame.
  if (!find(from) && mean_basis(from) > params_.usable_mean_max) return;
  if (direction_ > 0 && (from >= split_.max_stops() - kSameStops || mean > params_.usable_mean_max)) return;
  if (direction_ < 0 && (from <= kSameStops || mean < params_.usable_mean_min)) return;
  if (probes_ + incomplete() >= params_.max_probes) return;
  double step = params_.rung_stops;
  if (direction_ > 0 && mean < params_.usable_mean_min)
    step = std::max(step, std::min(params_.max_jump_stops, stops_to_mean(mean, 1.5 * params_.usable_mean_min)));
  if (direction_ < 0 && mean > params_.usable_mean_max) step = std::max(step, darken_stops(mean));
  last_rung_stops_ = std::min(split_.max_stops(), std::max(0.0, from + direction_ * step));
  measure(last_rung_stops_, out);
}

void LadderSearchController::next_refine_level() {
  // Halved steps on both sides of the best point; the side nearer the camera first.
  refine_queue_.clear();
  while (refine_queue_.empty() && refines_ < params_.refine_probes) {
    const double h = params_.rung_stops / std::exp2(static_cast<double>(++refine_level_));
    if (h < params_.min_refine_stops) break;
    const Point* b = best_in_window(3.0 * h);
    if (!b) break;
    refine_step_ = h;
    for (int side : {-1, 1}) {
      const double c = std::min(split_.max_stops(), std::max(0.0, b->stops + side * h));
      if (!committed(c, 0.5 * h)) refine_queue_.push_back(c);
    }
    const double camera = probes_sent_.back().stops;
    std::sort(refine_queue_.begin(), refine_queue_.end(),
              [camera](double x, double y) { return std::fabs(x - camera) > std::fabs(y - camera); });
    while (refine_queue_.size() > params_.refine_probes - refines_) refine_queue_.erase(refine_queue_.begin());
  }
}

void LadderSearchController::refine(ControllerOutput* out) {
  if (refine_queue_.empty()) {
    if (incomplete() > 0) return;  // the level's results decide the next one
    next_refine_level();
    if (refine_queue_.empty()) {
      phase_ = Phase::Remeasure;
      remeasure_or_hold(out);
      return;
    }
  }
  if (probes_ + incomplete() >= params_.max_probes) {
    refine_queue_.clear();
    if (incomplete() == 0) {
      phase_ = Phase::Remeasure;
      remeasure_or_hold(out);
    }
    return;
  }
  ++refines_;
  const double c = refine_queue_.back();  // nearest to the camera (sorted farthest first)
  refine_queue_.pop_back();
  measure(c, out);
}

void LadderSearchController::remeasure_or_hold(ControllerOutput* out) {
  phase_ = Phase::Remeasure;
  if (incomplete() > 0) return;  // a re-measure in flight
  const double radius = final_radius();
  const Point* a = best_in_window(radius);
  const Point* second = a ? best_in_window(radius, a) : nullptr;
  if (!a || !second || remeasures_ >= params_.max_remeasures || probes_ >= params_.max_probes ||
      smoothed(*a, radius) - smoothed(*second, radius) >= margin(*a, *second, params_.tie_sds)) {
    hold(out);
    return;
  }
  // A near-tie: measure again the point resting on fewer frames (the one under the camera
  // when equal: it costs no command).
  const double camera = probes_sent_.back().stops;
  const Point* pick = a->n < second->n ? a : second->n < a->n ? second
                      : std::fabs(second->stops - camera) < kSameStops ? second : a;
  ++remeasures_;
  measure(pick->stops, out);
}

void LadderSearchController::hold(ControllerOutput* out) {
  const Point* b = phase_ == Phase::Remeasure ? best_in_window(final_radius()) : best_point();  // null: guarded
  held_stops_ = b ? b->stops : probes_sent_.back().stops;
  held_score_ = b ? b->score() : 0.0;
  state_ = ControllerState::Converged;
  phase_ = Phase::Hold;
  out->converged = true;
  watch_.start();
  measure(held_stops_, out);
}

}  // namespace nae
