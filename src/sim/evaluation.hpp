// Closed-loop runs (simulator -> metric -> controller -> simulator) and metric surfaces
// over an exposure x gain grid: shared by nae-sim and the closed-loop tests.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "control/controller.hpp"
#include "metric/quality_metric.hpp"
#include "sim/camera_simulator.hpp"

namespace nae::sim {

// Metric of one rendered frame (GRAY8: luma plane; RGB: evaluate_rgb).
MetricResult evaluate_frame(QualityMetric& metric, const std::uint8_t* data, int width, int height,
                            std::ptrdiff_t stride, PixelFormat fmt);

struct LoopFrame {
  FrameInfo info;
  MetricResult metric;
  ControllerOutput output;
  bool stale_used = false;  // the controller used a frame of an older command (a bug)
};

struct LoopOptions {
  unsigned frames = 300;
  PixelFormat format = PixelFormat::GRAY8;
  // Called before frame `index` is rendered (e.g. to change the illumination).
  std::function<void(std::uint64_t index, CameraSimulator& sim)> before_frame;
  // Called after each frame was scored and stepped.
  std::function<void(const LoopFrame& frame)> on_frame;
  // Stop this many frames after the first convergence (0: run all frames).
  unsigned stop_after_converged = 0;
};

struct LoopSummary {
  bool converged = false;
  long frames_to_converge = -1;  // frames rendered until the first convergence (inclusive)
  unsigned frames = 0;
  unsigned commands = 0;
  unsigned restarts = 0;
  unsigned stale_used = 0;        // frames attributed although taken under an older command
  unsigned commands_after_converged = 0;  // commands after the last convergence
  ExposureGain final_value;       // controller's best() at the end
  AppliedControls last_applied;
  MetricResult last_metric;
  std::vector<double> step_ns;    // controller time per step
};

LoopSummary run_closed_loop(CameraSimulator& sim, QualityMetric& metric,
                            ExposureController& controller, const LoopOptions& options);

struct SweepGrid {
  unsigned exposures = 41;  // log-spaced over [exposure_min_us, max usable exposure]
  unsigned gains = 25;      // linear over [gain_min_db, gain_max_db]
  unsigned seeds = 3;       // noise seeds averaged per point
};

struct SweepPoint {
  ExposureGain value;
  double score = 0.0;     // mean over seeds
  double gradient = 0.0;
  double entropy = 0.0;
  double noise = 0.0;
  double mean = 0.0;
  bool valid = false;     // every seed's frame valid
};

struct SweepResult {
  std::vector<SweepPoint> points;  // gain-major: index = gi * exposures + ei
  unsigned exposures = 0;
  unsigned gains = 0;
  SweepPoint best;
  std::size_t best_index = 0;  // of best in points
  double min_score = 0.0;  // over valid points (all points if none is valid)
  double max_score = 0.0;
};

// Stateless: renders every grid point with sim.render() (current illumination).
SweepResult sweep_surface(const CameraSimulator& sim, QualityMetric& metric, const SweepGrid& grid,
                          PixelFormat format = PixelFormat::GRAY8);

// Score of one point averaged over `seeds` noise seeds, as sweep_surface() computes it
// (noise seeds first_seed .. first_seed + seeds - 1; the sweep uses 0 ..).
SweepPoint score_point(const CameraSimulator& sim, QualityMetric& metric, const ExposureGain& value,
                       unsigned seeds, PixelFormat format = PixelFormat::GRAY8, unsigned first_seed = 0);

// The sweep's best point is the largest of many noisy means, so its score is biased upwards
// (the winner's curse): at 160x120 by several percent of the range.  This re-scores the
// `candidates` valid points with the highest sweep scores on `seeds` noise seeds that the
// sweep did not use (from rescore_first_seed) and returns the best of them as re-scored.
// A held setting compared with it must be scored on the same seeds.
constexpr unsigned rescore_first_seed = 1000;
SweepPoint rescore_best(const CameraSimulator& sim, QualityMetric& metric, const SweepResult& sweep,
                        unsigned candidates, unsigned seeds, PixelFormat format = PixelFormat::GRAY8);

// Median score of the valid points (min_score when none is valid): the second yardstick of
// issue 15, gap / (best - median).
double median_valid_score(const SweepResult& sweep);

// How the sweep's best sits on its surface: the largest score drop from it to one of its (up
// to 8) grid neighbours, as a fraction of (best - median), an invalid neighbour counting as
// below the median.  At 1 or more a setting one grid step away (16 % of exposure or 1 dB on
// the default grid) is no better than a typical one: the best is a spike or stands at a
// cliff of the surface, and a controller that keeps any margin from it misses the gap bounds.
// Reporting only (docs/benchmarks.md, issue 15's miss analysis); 0 for a flat or empty sweep.
double best_neighbour_drop(const SweepResult& sweep, double median_score);

}  // namespace nae::sim
