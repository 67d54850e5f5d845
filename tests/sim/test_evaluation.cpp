// sim/evaluation: the sweep's yardsticks (score_point's seeds, rescore_best, the median and the
// best point's neighbourhood).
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

// A hand-made 7 x 3 surface (exposures x gains), gain-major like sweep_surface's.
SweepResult surface(const std::vector<double>& scores, const std::vector<bool>& valid) {
  SweepResult r;
  r.exposures = 7;
  r.gains = 3;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    SweepPoint p;
    p.score = scores[i];
    p.valid = valid[i];
    r.points.push_back(p);
    if (p.valid && (!r.best.valid || p.score > r.best.score)) {
      r.best = p;
      r.best_index = i;
    }
  }
  return r;
}

double drop_of(const std::vector<double>& scores, const std::vector<bool>& valid) {
  const SweepResult r = surface(scores, valid);
  return best_neighbour_drop(r, median_valid_score(r));
}

TEST(Evaluation, SweepBestIndexPointsAtTheBest) {
  const CameraSimulator sim = small_sim();
  QualityMetric metric;
  const SweepResult sweep = sweep_surface(sim, metric, small_grid());
  ASSERT_LT(sweep.best_index, sweep.points.size());
  EXPECT_EQ(sweep.points[sweep.best_index].score, sweep.best.score);
  EXPECT_EQ(sweep.points[sweep.best_index].value.exposure_us, sweep.best.value.exposure_us);
  EXPECT_EQ(sweep.points[sweep.best_index].value.gain_db, sweep.best.value.gain_db);
}

TEST(Evaluation, MedianScoreSkipsInvalidPoints) {
  const std::vector<bool> all(21, true);
  std::vector<bool> some = all;
  some[0] = some[1] = false;
  std::vector<double> s{-900, -900};
  for (int i = 1; i <= 19; ++i) s.push_back(i);
  EXPECT_DOUBLE_EQ(median_valid_score(surface(s, some)), 10.0);
  EXPECT_DOUBLE_EQ(median_valid_score(surface(s, all)), 9.0);
  SweepResult none = surface(s, std::vector<bool>(21, false));
  none.min_score = -900;
  EXPECT_DOUBLE_EQ(median_valid_score(none), -900);
}

TEST(Evaluation, NeighbourDropTellsAPeakFromACliff) {
  const std::vector<bool> all(21, true);
  // A smooth hill: best 10 at (exposure 2, gain 1), neighbours 7..9, median 2.
  const std::vector<double> hill{1, 7, 8,  7, 2, 1, 1,  //
                                 2, 8, 10, 9, 3, 1, 1,  //
                                 1, 7, 8,  7, 2, 1, 1};
  const SweepResult smooth = surface(hill, all);
  ASSERT_EQ(smooth.best_index, 9u);
  ASSERT_DOUBLE_EQ(median_valid_score(smooth), 2.0);
  EXPECT_NEAR(drop_of(hill, all), (10.0 - 7.0) / (10.0 - 2.0), 1e-12);
  // The same best with a cliff one step brighter: that neighbour falls below the median.
  std::vector<double> cliff = hill;
  cliff[10] = -3;
  EXPECT_NEAR(drop_of(cliff, all), (10.0 + 3.0) / (10.0 - median_valid_score(surface(cliff, all))),
              1e-12);
  EXPECT_GT(drop_of(cliff, all), 1.0);
  // An unrankable neighbour counts as a cliff (exactly 1); one that is not adjacent does not.
  std::vector<bool> hole = all;
  hole[20] = false;
  EXPECT_LT(drop_of(hill, hole), 1.0);
  hole[3] = false;  // (exposure 3, gain 0)
  EXPECT_DOUBLE_EQ(drop_of(hill, hole), 1.0);
  // A best on the grid's edge has fewer neighbours; a flat or empty sweep gives 0.
  std::vector<double> edge = hill;
  edge[0] = 11;  // neighbours 7, 2, 8
  const SweepResult corner = surface(edge, all);
  ASSERT_EQ(corner.best_index, 0u);
  EXPECT_NEAR(drop_of(edge, all), (11.0 - 2.0) / (11.0 - median_valid_score(corner)), 1e-12);
  EXPECT_EQ(drop_of(std::vector<double>(21, 3.0), all), 0.0);
  EXPECT_EQ(best_neighbour_drop(SweepResult{}, 0.0), 0.0);
}

}  // namespace
}  // namespace nae::sim
