// Cheap scene-change watch for the hold state (issue 17; not in the paper, see
// docs/algorithm.md, "Hold state").  While the controller holds a converged
// point the element only has to notice that the scene changed.  A FrameSummary
// of a subsampled view (every step-th sample of every step-th row) costs about
// 1/step^2 of one pass over the frame; HoldWatch compares it with a reference
// taken at the start of the hold and asks for the full metric when it moved, and
// on every full_interval-th frame regardless, so a change the summary cannot see
// still reaches the controller's own scene-change test.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "image/image_view.hpp"

namespace nae {

constexpr int kSummaryBins = 16;  // 16 code values per bin
// summary_step() aims at about this many samples per frame (1080p: step 11,
// 17 k samples: the mean's standard error is then below 0.1 code value even
// for noise of 10 code values, and a histogram bin's below 0.4 %).
constexpr double kSummaryTargetSamples = 16384.0;

// Statistics of a subsampled view of one 8-bit plane.
struct FrameSummary {
  double mean = 0.0;    // mean of the sampled values, 0..255
  double detail = 0.0;  // mean |I(x+1, y) - I(x, y)| at the sampled positions, 8-bit units
  std::array<double, kSummaryBins> histogram{};  // fraction of the samples per bin
  std::uint64_t samples = 0;
  int step = 0;  // sampling step used; 0: nothing sampled (invalid view)
};

// The step that samples about kSummaryTargetSamples values of a width x height
// view: floor(sqrt(width * height / kSummaryTargetSamples)), at least 1.
int summary_step(int width, int height);

// Summary of every step-th sample of every step-th row of `plane` (step >= 1;
// `detail` uses the right neighbour, so the last column is not a sample origin
// unless the view is one sample wide).  An invalid view gives step 0.
FrameSummary summarize(const ImageView& plane, int step);

// L1 distance of two summary histograms, 0..2.
double histogram_distance(const FrameSummary& a, const FrameSummary& b);

struct HoldWatchParams {
  // Full metric on every n-th holding frame after the warm-up (1: every frame).
  unsigned full_interval = 8;
  // Full frames at the start of each hold: the controller collects its own
  // reference and scene-change window from them.
  unsigned warmup_frames = 11;
  // Summaries averaged into the reference (taken from the first frames of the hold).
  unsigned reference_frames = 8;
  // Full frames after the last summary that moved (a change that reverts).
  unsigned calm_frames = 3;
  // A summary that stays moved this many frames without the hold ending (the
  // controller saw no scene change) is taken as the new reference.
  unsigned rebase_frames = 32;
  // A summary moved when any statistic differs from the reference by more than
  // max(floor, z standard deviations of the reference frames' own spread):
  double mean_floor = 3.0;         // 8-bit code values (the controller restarts at 12)
  double histogram_floor = 0.1;    // L1 distance of the histograms
  double detail_floor = 0.15;      // relative to max(1, reference detail)
  double z = 4.0;

  // Empty when valid, else what is wrong.
  std::string validate() const;
};

// Automatic full_interval (the element's hold-interval=0): the full metric's cost
// spread over the hold's frames stays near kAutoHoldBudgetUs per frame, so a slower
// CPU (AVX2-only, ARM's scalar kernels) or a bigger frame gets a longer interval,
// between kAutoHoldIntervalMin (the fixed default before auto, kept on fast CPUs so
// a change the summary cannot see waits no longer than before) and
// kAutoHoldIntervalMax (about 2 s at 30 fps).  Issue 17's goal is 0.5 ms per 1080p
// holding frame; the summary (about 0.1 ms) and the hold's warm-up of full frames
// take the rest.  Not in the paper (docs/algorithm.md, "Cheap hold state").
constexpr double kAutoHoldBudgetUs = 200.0;
constexpr unsigned kAutoHoldIntervalMin = 8;
constexpr unsigned kAutoHoldIntervalMax = 64;
// ceil(metric_us / budget_us) within [kAutoHoldIntervalMin, kAutoHoldIntervalMax];
// kAutoHoldIntervalMin for a cost that is not a positive finite number.
unsigned auto_hold_interval(double metric_us, double budget_us = kAutoHoldBudgetUs);

// Median time of the last kMetricCostSamples full-metric frames of one frame size:
// the element times its own metric and feeds the automatic interval with it.  A new
// frame size starts over (the cost follows the pixel count).
class MetricCost {
 public:
  static constexpr unsigned kMetricCostSamples = 15;
  void add(double us, int width, int height);  // non-finite or negative times are dropped
  double median_us() const;                    // NaN before the first sample
  unsigned samples() const { return count_; }
  void reset();

 private:
  std::array<double, kMetricCostSamples> samples_{};
  unsigned count_ = 0;
  unsigned next_ = 0;
  int width_ = 0, height_ = 0;
};

// Decides, frame by frame while the controller holds, whether the full metric
// must run.  Pure: no clock, no I/O.
class HoldWatch {
 public:
  explicit HoldWatch(const HoldWatchParams& params = {});

  void set_params(const HoldWatchParams& params);  // invalid params are ignored
  const HoldWatchParams& params() const { return params_; }
  // Changes full_interval only (>= 1; 0 is ignored), keeping the hold's state: the
  // interval takes effect from the next frame counted towards it.
  void set_full_interval(unsigned full_interval);

  // The hold ended (or never began): the next observe() starts a new one.
  void reset();

  // One holding frame's summary; true when the full metric must run on it.
  bool observe(const FrameSummary& summary);

  // The last observed summary differed from the reference.
  bool moved() const { return moved_; }
  // Reference complete (the first reference_frames summaries of the hold seen).
  bool has_reference() const { return ref_count_ >= params_.reference_frames; }
  const FrameSummary& reference() const { return reference_; }

 private:
  void add_reference(const FrameSummary& s);
  bool differs(const FrameSummary& s) const;

  HoldWatchParams params_;
  unsigned frames_ = 0;        // frames of this hold
  unsigned since_full_ = 0;    // summary-only frames since the last full one
  unsigned calm_left_ = 0;
  unsigned moved_run_ = 0;
  bool moved_ = false;
  unsigned ref_count_ = 0;
  std::vector<FrameSummary> ref_frames_;
  FrameSummary reference_;
  double mean_threshold_ = 0.0, detail_threshold_ = 0.0, histogram_threshold_ = 0.0;
};

}  // namespace nae
