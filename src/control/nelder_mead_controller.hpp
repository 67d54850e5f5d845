// Noise-aware exposure/gain search: Nelder-Mead over (exposure, gain), Shin et al.,
// IROS 2019, Algorithm 1, run online one frame at a time.  Deviations from the paper
// and the authors' code are listed in docs/algorithm.md (controller section).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/exposure.hpp"
#include "control/scene_watch.hpp"

namespace nae {

struct NelderMeadParams {
  // Initial simplex (Algorithm 1, step 1): h from the mean intensity J, epsilon = 1.7
  // (paper Sec. IV).  Vertex i multiplies the brightness contributed by parameter i by
  // (1 + h); the step is taken in normalised coordinates and is never smaller than
  // min_initial_step (the box edge flips its direction).
  double epsilon = 1.7;
  double min_initial_step = 0.08;  // normalised units (each axis is [0, 1])
  double max_initial_step = 0.35;

  // Standard coefficients (Lagarias et al. 1998; authors' MATLAB).
  double reflection = 1.0;
  double expansion = 2.0;
  double contraction = 0.5;
  double shrink = 0.5;

  // Noise and the box clamp can shrink the simplex before it reaches an optimum on a box
  // face or corner.  After the first convergence the simplex is rebuilt this many times
  // around the best vertex (steps of polish_step, in the direction the search travelled;
  // the gain vertex instead moves along the equal-brightness line towards lower gain when
  // there is room for it) and the search continues, unless both new vertices are worse than the best (then it
  // stops at once); the budget below still bounds the total.
  unsigned polish_restarts = 1;
  // Before stopping, a best vertex scored only once is measured again and the two scores
  // averaged (a lucky frame must not end the search), at most max_confirms times per search.
  unsigned max_confirms = 3;
  // A failed contraction means no trial point beat the worst vertex; if the best vertex
  // rests on one evaluation, its score may be a lucky frame, and shrinking onto it would
  // lock the search there.  So it is measured again first (at most this many times per
  // search) and the step is redone with the averaged ranking (cached points cost nothing).
  unsigned max_shrink_confirms = 4;
  double polish_step = 0.1;  // normalised units
  // The polish's step towards lower gain along the equal-brightness line is kept, and the
  // walk goes on with doubled steps (at most max_ridge_steps more), while its score stays
  // within ridge_tie (relative to max(1, |f|), about one frame-to-frame score SD at
  // 160x120) of the best seen: at equal brightness less gain is never noisier, so a tie
  // goes to the lower gain.  The walk stays within max_evaluations.
  double ridge_tie = 0.02;
  unsigned max_ridge_steps = 3;

  // Stopping: any of these ends a search.
  // Max vertex distance from the best, normalised units.  0.04 (a 26 % brightness step
  // with the default limits) is enough once the best vertex is re-measured and the polish
  // round follows; 0.02 cost about 5 more frames per search for no better gaps.
  double simplex_tolerance = 0.04;
  double score_tolerance = 0.005;   // f_best - f_worst, relative to max(1, |f_best|)
  unsigned max_evaluations = 30;    // trial points measured per search, cache reuses not counted (MATLAB: 50)

  // Frames per evaluation.
  unsigned settle_frames = 0;   // frames of the pending command discarded after it is in effect
  unsigned average_frames = 1;  // frames averaged per trial point (after settling)
  // Frames averaged for the first point of a search.  The camera is already there, so
  // each extra frame costs one frame, not a command round trip; the first vertex anchors
  // every later comparison, and one lucky frame there can stall the whole search.
  unsigned start_frames = 2;
  // A command whose frames have not arrived after this many frames is sent again with a
  // new id (0: wait forever).
  unsigned command_timeout_frames = 30;

  // Frames that carry no information (metric invalid, or mean intensity outside
  // [usable_mean_min, usable_mean_max]) cannot be ranked by the metric: before the
  // simplex is built the controller steps the brightness (exposure first, then gain)
  // towards usable_target_mean, at most max_preseek_steps times.
  double usable_mean_min = 40.0;
  double usable_mean_max = 220.0;
  double usable_target_mean = 110.0;
  unsigned max_preseek_steps = 6;

  // Clamping trial points to the box can flatten the simplex onto an edge (collinear
  // vertices: the search then only moves along that edge).  When the simplex area falls
  // below degenerate_ratio * (longest edge)^2 the worst vertex is replaced by a point
  // perpendicular to the best edge, at most max_reseeds times per search.
  double degenerate_ratio = 0.05;
  unsigned max_reseeds = 4;

  // Scene-change watch while converged.  The first reference_frames frames at the held
  // point give the reference mean, score and score spread (the vertex's own score is one
  // noisy sample, usually a lucky one).  Then the averages over the last
  // scene_change_frames frames are compared with it: a mean intensity moved by more than
  // scene_change_mean (8-bit code values), or a score moved by more than
  // max(scene_change_score x max(1, |reference|), 4 standard errors of the difference),
  // in scene_change_frames consecutive windows restarts the search from the held point.
  double scene_change_mean = 12.0;
  double scene_change_score = 0.25;
  unsigned scene_change_frames = 3;  // 1..64
  unsigned reference_frames = 8;     // 2..64

  // Empty when valid, else what is wrong.
  std::string validate() const;
};

class NelderMeadController : public ExposureController {
 public:
  explicit NelderMeadController(const ControlLimits& limits = {},
                                const NelderMeadParams& params = {});

  ControllerOutput step(const FrameMeasurement& frame, const AppliedControls& applied) override;
  void reset() override;
  void set_limits(const ControlLimits& limits) override;
  const ControlLimits& limits() const override { return limits_; }
  ControllerState state() const override { return state_; }
  ExposureGain best() const override;
  const char* name() const override { return "noise-aware"; }

  const NelderMeadParams& params() const { return params_; }
  void set_params(const NelderMeadParams& params);  // invalid params are ignored
  // Score of the best vertex (the held score once converged).
  double best_score() const;
  // Id of the command whose frames are awaited (0: none).
  std::uint64_t pending_command_id() const { return pending_id_; }

  // Normalised coordinates: u = log(exposure/min)/log(max/min), v = (gain - min)/(max - min).
  using Point = std::array<double, 2>;
  Point to_unit(const ExposureGain& value) const;
  ExposureGain from_unit(const Point& p) const;

 private:
  enum class Phase { Start, Preseek, Anchor, Initial, Reflect, Expand, ContractOut, ContractIn, Shrink, Reseed, Confirm, Ridge, Hold };
  struct Vertex {
    Point x{};
    double score = 0.0;
    double mean = 0.0;
    bool valid = false;
    unsigned samples = 1;  // evaluations averaged into score
  };
  struct Sample {  // one finished evaluation
    Point at{};
    double score = 0.0;
    double mean = 0.0;
    bool valid = false;
    unsigned frames = 1;  // frames averaged into score
  };

  bool accumulate(const FrameMeasurement& frame, const AppliedControls& applied, Sample* out);
  double effective_score(const FrameMeasurement& frame) const;
  void issue(const Point& target, ControllerOutput* out);
  void on_sample(const Sample& s, ControllerOutput* out);
  void begin_simplex(const Sample& s0, ControllerOutput* out);
  void iterate(ControllerOutput* out);
  void finish(ControllerOutput* out, bool allow_polish = false);
  void replace_worst(const Sample& s);
  void sort_simplex();
  bool stop_now() const;
  Point clamp_unit(const Point& p) const;
  bool preseek_target(const Sample& s, Point* target) const;
  bool reseed(ControllerOutput* out);
  bool ridge_next(ControllerOutput* out);
  void end_ridge(ControllerOutput* out);

  ControlLimits limits_;
  NelderMeadParams params_;
  ControllerState state_ = ControllerState::Idle;
  Phase phase_ = Phase::Start;

  std::array<Vertex, 3> simplex_{};
  unsigned filled_ = 0;  // vertices scored while building the initial simplex
  Point initial_[3]{};   // initial simplex targets
  Point centroid_{};
  Sample reflected_{};
  Sample anchor_{};  // first frames of the first vertex (Phase::Anchor)
  unsigned shrink_index_ = 0;
  unsigned evaluations_ = 0;
  unsigned preseek_steps_ = 0;
  unsigned reseeds_ = 0;
  unsigned polishes_ = 0;
  bool ridge_probe_ = false;  // initial_[2] of this polish is a step along the ridge
  Point ridge_step_{};        // last step along the ridge (towards lower gain)
  Vertex ridge_best_{};       // last accepted ridge point
  double ridge_top_ = 0.0;    // best score seen on the walk
  unsigned ridge_steps_ = 0;
  unsigned confirms_ = 0;
  unsigned shrink_confirms_ = 0;
  double restore_mean_ = 0.0;  // >0: first step after a scene change restores this mean
  Point search_start_{};  // x0 of the first simplex of this search  // degenerate (collinear) simplices rebuilt in this search

  std::uint64_t next_id_ = 1;
  std::uint64_t pending_id_ = 0;  // frames with another id are never used
  bool pending_any_ = true;       // no command in flight: use the applied values as they are
  Point pending_target_{};
  unsigned pending_frames_ = 0;
  unsigned settle_left_ = 0;
  unsigned averaged_ = 0;
  unsigned need_frames_ = 0;  // frames for the pending sample (0: average_frames)
  double score_sum_ = 0.0;
  double mean_sum_ = 0.0;
  bool all_valid_ = true;
  bool consumed_ = false;  // the last accumulate() used its frame
  Point applied_sum_{};

  struct Cached {
    Point target{};
    Sample sample;
  };
  std::vector<Cached> history_;  // evaluations of this search, by commanded target
  unsigned reuses_ = 0;
  bool reusing_ = false;  // on_sample() is fed a cached sample
  Point last_at_{};
  Sample best_{};
  bool have_best_ = false;

  Vertex held_{};
  SceneWatch watch_;  // the hold's scene-change rule (2.7)
};

}  // namespace nae
