// sim/evaluation: the sweep's yardsticks (score_point's seeds, rescore_best).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "metric/quality_metric.hpp"
#include "sim/camera_simulator.hpp"
#include "sim/evaluation.hpp"

namespace nae::sim {
namespace {

CameraSimulator small_sim() {
  SimParams sp;
  sp.seed = 11;
  return CameraSimulator(make_procedural_scene({160, 120, 1, 3, 8.0}), sp);
}

SweepGrid small_grid() {
  SweepGrid g;
  g.exposures = 9;
  g.gains = 3;
  g.seeds = 3;
  return g;
}

TEST(Evaluation, ScorePointSeedsAreTheSweepsAndAnOffsetGivesOthers) {
  const CameraSimulator sim = small_sim();
  QualityMetric metric;
  const ExposureGain at{4000.0, 6.0};
  const SweepPoint sweep_like = score_point(sim, metric, at, 3);
  EXPECT_DOUBLE_EQ(score_point(sim, metric, at, 3, PixelFormat::GRAY8, 0).score, sweep_like.score);
  // Other noise seeds give another (noisy) mean of the same setting.
  const SweepPoint other = score_point(sim, metric, at, 3, PixelFormat::GRAY8, rescore_first_seed);
  EXPECT_NE(other.score, sweep_like.score);
  EXPECT_NEAR(other.score, sweep_like.score, 0.1 * std::max(1.0, std::fabs(sweep_like.score)));
}

TEST(Evaluation, RescoreBestIsTheBestOfTheTopCandidatesOnUnusedSeeds) {
  const CameraSimulator sim = small_sim();
  QualityMetric metric;
  const SweepResult sweep = sweep_surface(sim, metric, small_grid());
  constexpr unsigned kCandidates = 4, kSeeds = 6;
  const SweepPoint best = rescore_best(sim, metric, sweep, kCandidates, kSeeds);

  std::vector<SweepPoint> valid;
  for (const SweepPoint& p : sweep.points)
    if (p.valid) valid.push_back(p);
  ASSERT_GE(valid.size(), kCandidates);
  std::sort(valid.begin(), valid.end(), [](const SweepPoint& a, const SweepPoint& b) { return a.score > b.score; });
  double expected = -1e300;
  bool among_top = false;
  for (unsigned i = 0; i < kCandidates; ++i) {
    const SweepPoint r = score_point(sim, metric, valid[i].value, kSeeds, PixelFormat::GRAY8, rescore_first_seed);
    expected = std::max(expected, r.score);
    among_top = among_top || (r.value.exposure_us == best.value.exposure_us && r.value.gain_db == best.value.gain_db);
  }
  EXPECT_TRUE(among_top);
  EXPECT_DOUBLE_EQ(best.score, expected);
  EXPECT_TRUE(best.valid);
}

TEST(Evaluation, RescoreBestOfAnEmptySweepIsAnEmptyPoint) {
  const CameraSimulator sim = small_sim();
  QualityMetric metric;
  const SweepPoint p = rescore_best(sim, metric, SweepResult{}, 8, 4);
  EXPECT_FALSE(p.valid);
  EXPECT_EQ(p.score, 0.0);
}

}  // namespace
}  // namespace nae::sim
