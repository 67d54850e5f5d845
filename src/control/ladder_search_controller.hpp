// Ladder search for the noise-aware exposure optimum (issue 15), split like libcamera's
// libipa: the search runs over one axis, the total exposure in stops; ExposureSplit turns a
// total into (exposure, gain), exposure first, so the search moves along the
// equal-brightness line towards the lowest gain for free and only uses gain once the
// exposure is at its cap; ScoreSpread estimates the score's frame-to-frame spread online;
// SceneWatch restarts the search when the held scene changes.
//
// Search (one frame per probe by default):
//  1. Ladder: from the start's total exposure, rungs of rung_stops in the direction that
//     moves the frame mean towards usable_target_mean (bigger steps, up to max_jump_stops,
//     while the frame is too dark or bright to rank).  The image brightness thus moves
//     monotonically.  The climb ends at the box edge, when the frame leaves the usable band,
//     or once the score has clearly fallen past the best rung (by drop_sds standard errors
//     on one rung, or by tie_sds below the best and the previous rung on falling_rungs) on a frame brighter (climbing) or darker
//     (descending) than the best rung and than past_peak_mean_climbing (darker than
//     past_peak_mean_descending): at low exposure the masked noise estimate can grow faster
//     than gradient and entropy, so the score first falls with exposure (issue 15's desk
//     scene), and near saturation clipping hides noise; a fall there says nothing.  If the best rung is the first one, the ladder continues on its other side.
//  2. Refinement: halved steps on both sides of the best point (rung_stops / 2, then / 4 around
//     the new best; past the cap this is along gain at the longest exposure), nearer side to
//     the camera first, so the brightness comes back from the ladder's far end monotonically.
//     They stay within 0.75 rung of the best smoothed rung, or of the raw best rung when that
//     lies one rung above it (an optimum right below the clipping cliff).
//  3. Ties: while the two best points differ by less than tie_sds standard errors of the
//     difference, the one with fewer frames is measured again (at most max_remeasures).
// Then the best point is held; see SceneWatch for the restart rule.
//
// Pipelining (pipeline_probes): with exact frame tagging the next probe is commanded as soon
// as the previous one is in flight, and every frame is credited by its command id to the
// probe it was taken with, so a 2-frame delay costs one frame per probe, not two.  Decisions
// that need a probe's result (the ladder's end, a refinement level, a re-measure) wait for
// it; until then the frames at the last probe are extra repeats of it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/exposure.hpp"
#include "control/exposure_split.hpp"
#include "control/scene_watch.hpp"
#include "control/score_spread.hpp"

namespace nae {

struct LadderSearchParams {
  double rung_stops = 1.0;       // ladder spacing, stops of total exposure
  double max_jump_stops = 3.0;   // largest step while the frame cannot be ranked
  // Frames with a mean outside [usable_mean_min, usable_mean_max] are stepped towards the
  // band (same meaning as NelderMeadParams' pre-seek band).
  double usable_mean_min = 40.0;
  double usable_mean_max = 220.0;
  double usable_target_mean = 110.0;
  // A falling score ends a climb only on frames brighter than past_peak_mean_climbing, and
  // a descent only on frames darker than past_peak_mean_descending: near either end of the
  // range the score can first fall before it rises to the optimum (noise estimate growing
  // faster than gradient and entropy at low exposure; clipping hiding noise when bright).
  double past_peak_mean_climbing = 128.0;  // mid-grey: clipping begins to cost gradient and entropy
  double past_peak_mean_descending = 140.0;
  // A rung counts as past the best only when the frame's mean has moved from the best
  // rung's by at least this fraction of what the exposure difference predicts through the
  // 2.2 curve (stops_to_mean).  An unclipped frame follows the curve (1); a frame whose
  // mean hardly moves is mostly clipped (white objects on black, pca_test1 from 9 ms /
  // 21 dB), and its score says nothing of how far past the best brightness it lies.  0.5:
  // half-way between following and not moving.  0 turns the test off.
  double min_mean_follow = 0.5;
  // One rung this far below the best (standard errors of the difference) ends the ladder.
  // Large, because with one frame per rung a dip of about 2 standard errors plus one
  // frame's noise must not pass for the fall after the peak.
  double drop_sds = 4.0;
  double tie_sds = 2.0;          // falling_rungs below by this much end it; closer points are ties
  // Rungs in a row below the best and the previous rung (each by tie_sds) that end the
  // ladder.  One: every further rung is a brightness overshoot on screen, and with two
  // frames per rung (reuse_previous_frames) and the measured spread one is rarely noise.
  unsigned falling_rungs = 1;
  // Rungs in a row past the best one (in the part of the range past_best() looks at) that
  // do not beat it, by any margin, that end the ladder: every such rung moves the image
  // further from the brightness the search will settle on.
  unsigned beyond_rungs = 2;
  unsigned refine_probes = 4;      // refinement probes per search (both sides, two levels)
  double min_refine_stops = 0.2;  // refinement stops when its step gets smaller
  unsigned max_remeasures = 4;
  unsigned max_probes = 30;       // probes per search (re-measures included)
  // Prior of the score spread (sd of one frame at one setting, relative to
  // max(1, |score|)) before any repeat is measured, and its weight in degrees of freedom.
  double spread_prior_sd = 0.03;
  double spread_prior_dof = 2.0;
  unsigned probe_frames = 1;      // frames averaged per probe
  unsigned settle_frames = 0;     // frames of a new command discarded after it is in effect
  // Frames still tagged with the previous probe's command (the new one has not landed) are
  // averaged into that probe's score: free repeats, and the spread estimate's data.  Only
  // for sources that tag frames exactly (the simulator, sources reporting their controls);
  // the element's settle-frames attribution may tag frames of the new values with the old
  // id, so the element turns this off.  Such frames never set ControllerOutput::used_frame
  // (which means: credited to the pending probe).
  bool reuse_previous_frames = true;
  // Command the next probe while the previous one is in flight (at most one probe without a
  // frame), crediting frames by command id.  Needs exact tagging, like reuse_previous_frames,
  // and settle_frames 0 (otherwise one probe at a time).
  bool pipeline_probes = true;
  unsigned command_timeout_frames = 30;  // resend a lost command after this many frames (0: never)
  SceneWatchParams watch;

  std::string validate() const;  // empty when valid
};

class LadderSearchController : public ExposureController {
 public:
  explicit LadderSearchController(const ControlLimits& limits = {}, const LadderSearchParams& params = {});

  ControllerOutput step(const FrameMeasurement& frame, const AppliedControls& applied) override;
  void reset() override;
  void set_limits(const ControlLimits& limits) override;
  const ControlLimits& limits() const override { return split_.limits(); }
  ControllerState state() const override { return state_; }
  ExposureGain best() const override;
  const char* name() const override { return "ladder"; }

  const LadderSearchParams& params() const { return params_; }
  void set_params(const LadderSearchParams& params);  // invalid params are ignored
  double best_score() const;
  // Current estimate of one frame's score spread (sd).
  double score_spread() const { return spread_.sd(); }
  unsigned probes() const { return probes_; }

 private:
  enum class Phase { Start, Ladder, Refine, Remeasure, Hold };
  struct Point {
    double stops = 0.0;
    double score_sum = 0.0;
    double score_sq = 0.0;
    double mean_sum = 0.0;
    unsigned n = 0;
    bool valid = true;
    double score() const { return n ? score_sum / n : 0.0; }
    double mean() const { return n ? mean_sum / n : 0.0; }
    void add(double score, double mean, bool ok);
  };
  // A command of this search (the start's applied values included): frames carrying its id
  // are credited to the point at `stops` (rung: false for a start off the lowest-gain line,
  // whose frames only predict brightness).  Complete once `frames` reaches `need`.
  struct Probe {
    std::uint64_t id = 0;
    double stops = 0.0;
    unsigned frames = 0;
    unsigned need = 1;
    unsigned settle = 0;
    bool rung = true;
    unsigned leg = 0;  // ladder leg it was sent in (a reversal starts the next)
    bool complete() const { return frames >= need; }
  };

  bool pipelined() const { return params_.pipeline_probes && params_.settle_frames == 0; }
  double frame_score(const FrameMeasurement& frame) const;
  void step_converged(double score, double mean, bool ok, std::uint64_t id, ControllerOutput* out);
  // Forgets probes before the one with this id that never got a frame.
  void drop_superseded(std::uint64_t id);
  void restart_from_hold(std::uint64_t held_id, bool ok, ControllerOutput* out);
  // A probe got its frames: advance the search.
  void on_complete(const Probe& probe, ControllerOutput* out);
  void start_search(const Probe& start, ControllerOutput* out);
  // Sets direction_ and first_stops_ (the first rung) from the start's total and mean.
  void begin_search(double stops, double mean, int direction);
  // Commands the next probe if the search may (pipelining) and knows what to measure.
  void plan(ControllerOutput* out);
  bool can_issue() const;
  unsigned incomplete() const;
  void measure(double stops, ControllerOutput* out);
  void rung_measured(const Point& last, ControllerOutput* out);
  void end_ladder(ControllerOutput* out);
  void next_rung(ControllerOutput* out);
  bool ladder_done(const Point& last) const;
  // The last rung lies beyond the best one in the ladder's direction, in the part of the
  // range where a falling score means the peak was passed.
  bool past_best(const Point& last) const;
  void next_refine_level();
  void refine(ControllerOutput* out);
  void remeasure_or_hold(ControllerOutput* out);
  void hold(ControllerOutput* out);
  Point* find(double stops);
  Probe* find_probe(std::uint64_t id);
  bool committed(double stops, double within) const;
  // Mean brightness at `stops`: measured there, else predicted from the nearest measured
  // point through the camera curve.
  double mean_at(double stops) const;
  const Point* best_point() const;
  const Point* nearest_measured(double stops) const;
  double mean_basis(double stops) const;  // mean of the point mean_at() predicts from
  // Score averaged with its neighbours within `radius` stops (triangular kernel, by frames).
  double smoothed(const Point& p, double radius) const;
  // Best smoothed point within window_ of center_ (other_than excluded).
  const Point* best_in_window(double radius, const Point* other_than = nullptr) const;
  double final_radius() const;  // smoothing radius of the hold's choice
  double darken_stops(double mean) const;  // step down from a frame above the usable band
  void update_spread();
  double margin(const Point& a, const Point& b, double sds) const;
  ControllerOutput finish_step(ControllerOutput out) const;

  ExposureSplit split_;
  LadderSearchParams params_;
  ControllerState state_ = ControllerState::Idle;
  Phase phase_ = Phase::Start;
  ScoreSpread spread_;
  double kept_sum_sq_ = 0.0;  // spread evidence kept from earlier holds
  unsigned kept_dof_ = 0;
  SceneWatch watch_;

  std::vector<Point> points_;  // measured points of this search
  std::vector<Probe> probes_sent_;  // this search's commands, oldest first
  Point start_;                // frames of a start off the lowest-gain line
  int direction_ = 1;
  bool reversed_ = false;
  unsigned leg_ = 0;
  double first_stops_ = 0.0;  // first rung of the ladder
  double last_rung_stops_ = 0.0;  // last rung commanded
  unsigned falling_ = 0;
  unsigned beyond_ = 0;       // consecutive rungs past the best that do not beat it      // consecutive rungs below the best and the previous rung
  bool have_prev_ = false;
  double prev_score_ = 0.0;   // score of the previous rung
  double center_ = 0.0;  // best smoothed rung of the ladder: refinement and hold stay near it
  double window_ = 1e9;
  double refine_step_ = 1.0;  // step of the last refinement level
  unsigned refines_ = 0;
  unsigned refine_level_ = 0;
  std::vector<double> refine_queue_;  // refinement probes of the current level not yet sent
  unsigned remeasures_ = 0;
  unsigned probes_ = 0;
  double held_stops_ = 0.0;
  double held_score_ = 0.0;

  std::uint64_t next_id_ = 1;
  unsigned pending_frames_ = 0;  // frames since the last command without one of its frames
};

}  // namespace nae
