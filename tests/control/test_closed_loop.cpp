// Closed loop: simulator -> real metric -> Nelder-Mead controller -> simulator.
// Ground truth is the metric surface swept over the same scene (averaged noise seeds).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "control/make_controller.hpp"
#include "metric/quality_metric.hpp"
#include "sim/camera_simulator.hpp"
#include "sim/evaluation.hpp"
#include "sim/random.hpp"

namespace nae::sim {
namespace {

constexpr int kW = 160;
constexpr int kH = 120;
const SweepGrid kGrid{21, 13, 2};  // coarse grid keeps the suite fast

Scene procedural(std::uint64_t seed, double brightness) {
  return make_procedural_scene({kW, kH, 1, seed, brightness});
}

SimParams sim_params(ExposureGain start, std::uint64_t seed, unsigned delay = 2) {
  SimParams p;
  p.initial = start;
  p.seed = seed;
  p.delay_frames = delay;
  return p;
}

struct Outcome {
  LoopSummary loop;
  SweepResult truth;
  SweepPoint held;
  double gap = 0.0;  // (best - held) / (max - min) of the swept surface
};

Outcome run_and_compare(const Scene& scene, const SimParams& sp, MetricKind kind = MetricKind::NoiseAware,
                        unsigned frames = 200, const NelderMeadParams& nm = {},
                        const SweepGrid& grid = kGrid) {
  MetricParams mp;
  mp.kind = kind;
  QualityMetric metric(mp);
  Outcome o;
  CameraSimulator sim(scene, sp);
  NelderMeadController ctrl(sp.limits, nm);
  LoopOptions lo;
  lo.frames = frames;
  o.loop = run_closed_loop(sim, metric, ctrl, lo);
  const CameraSimulator probe(scene, sp);
  o.truth = sweep_surface(probe, metric, grid);
  o.held = score_point(probe, metric, o.loop.final_value, grid.seeds);
  o.gap = (o.truth.best.score - o.held.score) / std::max(1e-9, o.truth.max_score - o.truth.min_score);
  return o;
}

struct Case {
  std::uint64_t seed;
  double brightness;  // e-/us for a white surface
  double start_exposure_us;
  double start_gain_db;
};

class ClosedLoopConverges : public ::testing::TestWithParam<Case> {};

TEST_P(ClosedLoopConverges, NearSweepOptimumWithoutStaleFrames) {
  const Case c = GetParam();
  const Outcome o = run_and_compare(procedural(c.seed, c.brightness),
                                    sim_params({c.start_exposure_us, c.start_gain_db}, c.seed * 31 + 1));
  EXPECT_TRUE(o.loop.converged);
  EXPECT_EQ(o.loop.stale_used, 0u);
  EXPECT_LT(o.gap, 0.02) << "held " << o.loop.final_value.exposure_us << " us " << o.loop.final_value.gain_db
                         << " dB score " << o.held.score << ", optimum " << o.truth.best.value.exposure_us << " us "
                         << o.truth.best.value.gain_db << " dB score " << o.truth.best.score;
  EXPECT_GT(o.loop.frames_to_converge, 0);
  EXPECT_LE(o.loop.frames_to_converge, 120);
}

INSTANTIATE_TEST_SUITE_P(
    Scenes, ClosedLoopConverges,
    ::testing::Values(Case{1, 0.5, 2000.0, 12.0},   // dim
                      Case{2, 4.0, 200.0, 3.0},     // mid, short exposure
                      Case{3, 4.0, 30000.0, 20.0},  // mid, overexposed
                      Case{4, 20.0, 5000.0, 0.0},   // bright, overexposed
                      Case{5, 1.5, 100.0, 24.0},    // the demo's poor start: dark, high gain
                      Case{6, 1.5, 100.0, 0.0}));   // nearly black start

// After convergence on a static scene: 300 more frames without a command, a
// restart or a move of the held setting.
template <class Controller>
void expect_static_hold(CameraSimulator& sim, QualityMetric& metric, Controller& ctrl) {
  const ExposureGain held = ctrl.best();
  LoopOptions lo;
  lo.frames = 300;
  const LoopSummary after = run_closed_loop(sim, metric, ctrl, lo);
  EXPECT_EQ(after.commands, 0u);
  EXPECT_EQ(after.restarts, 0u);
  EXPECT_EQ(ctrl.state(), ControllerState::Converged);
  EXPECT_DOUBLE_EQ(after.last_applied.value.exposure_us, held.exposure_us);
  EXPECT_DOUBLE_EQ(after.last_applied.value.gain_db, held.gain_db);
}

TEST(ClosedLoop, AllBlackStartRecovers) {
  // So dark at the start that the metric has nothing to rank (invalid frames).
  const Scene scene = procedural(7, 1.0);
  SimParams sp = sim_params({100.0, 0.0}, 99);
  sp.illumination = 0.02;
  const Outcome o = run_and_compare(scene, sp, MetricKind::NoiseAware, 300);
  EXPECT_TRUE(o.loop.converged);
  EXPECT_EQ(o.loop.stale_used, 0u);
  EXPECT_LT(o.gap, 0.02);
  EXPECT_TRUE(o.held.valid);
}

TEST(ClosedLoop, LongerDelaySettleAndAveragingNeverUseStaleFrames) {
  SimParams sp = sim_params({500.0, 10.0}, 5, 4);
  NelderMeadParams nm;
  nm.settle_frames = 1;
  nm.average_frames = 2;
  const Outcome o = run_and_compare(procedural(8, 3.0), sp, MetricKind::NoiseAware, 400, nm);
  EXPECT_TRUE(o.loop.converged);
  EXPECT_EQ(o.loop.stale_used, 0u);
  EXPECT_LT(o.gap, 0.02);
}

TEST(ClosedLoop, StaysPutFor300StaticFrames) {
  QualityMetric metric;
  CameraSimulator sim(procedural(9, 6.0), sim_params({1000.0, 6.0}, 3));
  NelderMeadController ctrl(sim.params().limits);
  LoopOptions lo;
  lo.frames = 200;
  const LoopSummary first = run_closed_loop(sim, metric, ctrl, lo);
  ASSERT_TRUE(first.converged);
  expect_static_hold(sim, metric, ctrl);
}

TEST(ClosedLoop, ReconvergesAfter4xIlluminationStep) {
  QualityMetric metric;
  const Scene scene = procedural(10, 2.0);
  CameraSimulator sim(scene, sim_params({1000.0, 6.0}, 4));
  NelderMeadController ctrl(sim.params().limits);
  LoopOptions lo;
  lo.frames = 200;
  const LoopSummary first = run_closed_loop(sim, metric, ctrl, lo);
  ASSERT_TRUE(first.converged);
  const ExposureGain before = ctrl.best();

  sim.set_illumination(4.0);
  lo.frames = 250;
  const LoopSummary after = run_closed_loop(sim, metric, ctrl, lo);
  EXPECT_GE(after.restarts, 1u);
  EXPECT_EQ(after.stale_used, 0u);
  EXPECT_EQ(ctrl.state(), ControllerState::Converged);
  // 4x the light: the new optimum needs less exposure x gain.
  const ExposureGain now = ctrl.best();
  EXPECT_LT(now.exposure_us * std::pow(10.0, now.gain_db / 20.0),
            0.6 * before.exposure_us * std::pow(10.0, before.gain_db / 20.0));
  // And it is near the optimum of the brighter scene.
  const SweepResult truth = sweep_surface(sim, metric, kGrid);
  const SweepPoint held = score_point(sim, metric, now, kGrid.seeds);
  EXPECT_LT((truth.best.score - held.score) / (truth.max_score - truth.min_score), 0.02);
}

TEST(ClosedLoop, NoiseAwarePicksLowerGainThanGradientOnlyOnDimScene) {
  // The paper's ablation (Fig. 5): gradient-only favours high gain on a dim scene.
  const Scene scene = procedural(11, 0.5);
  const SimParams sp = sim_params({2000.0, 6.0}, 12);
  const Outcome aware = run_and_compare(scene, sp, MetricKind::NoiseAware);
  const Outcome gradient = run_and_compare(scene, sp, MetricKind::GradientOnly);
  ASSERT_TRUE(aware.loop.converged);
  ASSERT_TRUE(gradient.loop.converged);
  EXPECT_LT(aware.loop.final_value.gain_db + 3.0, gradient.loop.final_value.gain_db);
  // Same ordering on the swept ground truth.
  EXPECT_LT(aware.truth.best.value.gain_db, gradient.truth.best.value.gain_db);
}

// With the paper's noise threshold alone (N_S >= H W 1e-4, 2 pixels at 160x120) bright frames
// of chelsea.png got noise estimates from 2-3 pixels and wildly varying scores, and this test
// failed on it; the metric's 64-sample floor fixed that (docs/algorithm.md, controller
// section 5).  The bound is the issue's.
TEST(ClosedLoop, RealPhotosFromTestData) {
  if (!scene_files_supported()) GTEST_SKIP() << "built without OpenCV: no scene files";
  const std::filesystem::path dir(NAE_TEST_DATA_DIR);
  std::vector<std::string> photos;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") photos.push_back(entry.path().string());
  }
  std::sort(photos.begin(), photos.end());
  if (photos.size() > 3) photos.resize(3);
  if (photos.empty()) GTEST_SKIP() << "no photos in " << dir;
  unsigned i = 0;
  for (const std::string& path : photos) {
    SceneLoadOptions so;
    so.width = kW;
    so.height = kH;
    so.brightness_e_per_us = 3.0 + 4.0 * i;
    const SceneLoadResult loaded = load_scene(path, so);
    ASSERT_TRUE(loaded.ok()) << loaded.error;
    const Outcome o = run_and_compare(loaded.scene, sim_params({i % 2 ? 300.0 : 8000.0, i % 2 ? 18.0 : 2.0}, 40 + i));
    EXPECT_TRUE(o.loop.converged) << path;
    EXPECT_EQ(o.loop.stale_used, 0u) << path;
    EXPECT_LT(o.gap, 0.02) << path;
    ++i;
  }
}

// Regression: procedural scene seed 10 at 30 e-/us, the nae-sim --bench run that held
// 1959 us / 0 dB (gap 4.2 %).  The score falls only slowly from the optimum (about 240 us,
// mean 64) over a plateau where one setting's score varies with sd 0.05-0.07 from frame to
// frame; a lucky first frame anchored the search.  Fixed by measuring the first vertex
// over 2 frames and a single-frame best vertex again before a shrink.
TEST(ClosedLoop, BrightPlateauSceneFromBenchStarts) {
  const Scene scene = procedural(10, 30.0);
  const ExposureGain starts[] = {{4202.34, 8.39144}, {633.995, 14.4404}};
  // The bench's exposure resolution, and 6 seeds: the scores of bright frames are heavy
  // tailed (sd up to 0.6), and with 2 or 3 seeds a lucky average at 1359 us / 6 dB posed
  // as the swept optimum.
  const SweepGrid grid{41, 9, 6};
  for (unsigned s = 0; s < 2; ++s) {
    const Outcome o = run_and_compare(scene, sim_params(starts[s], mix_seed(10, s)), MetricKind::NoiseAware,
                                      200, {}, grid);
    EXPECT_TRUE(o.loop.converged);
    EXPECT_EQ(o.loop.stale_used, 0u);
    EXPECT_LE(o.loop.frames_to_converge, 90);
    EXPECT_LT(o.gap, 0.02) << "start " << s << ": held " << o.loop.final_value.exposure_us << " us "
                           << o.loop.final_value.gain_db << " dB, optimum " << o.truth.best.value.exposure_us
                           << " us " << o.truth.best.value.gain_db << " dB";
  }
}

// Regression: the nae-sim --bench chelsea run (start 1701 us / 21.4 dB) crept along the
// equal-brightness ridge, cached trial points used up the polish's budget reserve, and it
// held 2893 us / 8.1 dB (gap 9.2 %, optimum about 7700 us / 0 dB).  Fixed by not counting
// reuses and by walking the polish's ridge step on while it ties.
TEST(ClosedLoop, ChelseaRidgeStartFromBench) {
  if (!scene_files_supported()) GTEST_SKIP() << "built without OpenCV: no scene files";
  SceneLoadOptions so;
  so.width = 160;
  so.height = 120;
  so.brightness_e_per_us = 8.0;
  const SceneLoadResult loaded = load_or_make_scene(std::string(NAE_TEST_DATA_DIR) + "/chelsea.png", so, 102);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const SweepGrid grid{41, 9, 3};
  const Outcome o = run_and_compare(loaded.scene, sim_params({1700.55, 21.4174}, mix_seed(102, 1)),
                                    MetricKind::NoiseAware, 200, {}, grid);
  EXPECT_TRUE(o.loop.converged);
  EXPECT_EQ(o.loop.stale_used, 0u);
  EXPECT_LE(o.loop.frames_to_converge, 90);
  EXPECT_LT(o.loop.final_value.gain_db, 4.0);
  EXPECT_LT(o.gap, 0.02) << "held " << o.loop.final_value.exposure_us << " us " << o.loop.final_value.gain_db
                         << " dB, optimum " << o.truth.best.value.exposure_us << " us "
                         << o.truth.best.value.gain_db << " dB";
}

// Issue 15's second failure shape with the real metric: from maximum gain (1 ms / 24 dB)
// on camera.png (the nae-sim --bench scene seed 101, start seed 1) the paper's search
// holds 33 ms / about 13 dB, gap about 55 % of the score range; the ladder search must
// find the optimum (about 5 ms / 0 dB).  The Nelder-Mead half documents that the case
// still discriminates.
Outcome run_named(const std::string& controller, const Scene& scene, const SimParams& sp, const SweepGrid& grid) {
  QualityMetric metric;
  Outcome o;
  CameraSimulator sim(scene, sp);
  auto ctrl = make_controller(controller, sp.limits);
  LoopOptions lo;
  lo.frames = 200;
  o.loop = run_closed_loop(sim, metric, *ctrl, lo);
  const CameraSimulator probe(scene, sp);
  o.truth = sweep_surface(probe, metric, grid);
  o.held = score_point(probe, metric, o.loop.final_value, grid.seeds);
  o.gap = (o.truth.best.score - o.held.score) / std::max(1e-9, o.truth.max_score - o.truth.min_score);
  return o;
}

TEST(ClosedLoop, LadderFindsTheOptimumFromMaximumGain) {
  if (!scene_files_supported()) GTEST_SKIP() << "built without OpenCV: no scene files";
  SceneLoadOptions so;
  so.width = 160;
  so.height = 120;
  so.brightness_e_per_us = 8.0;
  const SceneLoadResult loaded = load_or_make_scene(std::string(NAE_TEST_DATA_DIR) + "/camera.png", so, 101);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const SweepGrid grid{41, 9, 3};
  const SimParams sp = sim_params({1000.0, 24.0}, mix_seed(101, 1));
  const Outcome ladder = run_named("ladder", loaded.scene, sp, grid);
  EXPECT_TRUE(ladder.loop.converged);
  EXPECT_EQ(ladder.loop.stale_used, 0u);
  EXPECT_LE(ladder.loop.frames_to_converge, 45);
  EXPECT_LT(ladder.gap, 0.02) << "held " << ladder.loop.final_value.exposure_us << " us "
                              << ladder.loop.final_value.gain_db << " dB, optimum " << ladder.truth.best.value.exposure_us
                              << " us " << ladder.truth.best.value.gain_db << " dB";
  const Outcome nm = run_named("nelder-mead", loaded.scene, sp, grid);
  EXPECT_GT(nm.gap, 0.02) << "Nelder-Mead now finds this optimum: the case no longer discriminates";
}

TEST(ClosedLoop, LadderHoldsStill300StaticFrames) {
  QualityMetric metric;
  CameraSimulator sim(procedural(9, 6.0), sim_params({1000.0, 6.0}, 3));
  LadderSearchController ctrl(sim.params().limits);
  LoopOptions lo;
  lo.frames = 100;
  ASSERT_TRUE(run_closed_loop(sim, metric, ctrl, lo).converged);
  expect_static_hold(sim, metric, ctrl);
}

TEST(ClosedLoop, LadderReconvergesWithin30FramesAfter4xIlluminationStep) {
  QualityMetric metric;
  const Scene scene = procedural(10, 2.0);
  CameraSimulator sim(scene, sim_params({1000.0, 6.0}, 4));
  LadderSearchController ctrl(sim.params().limits);
  LoopOptions lo;
  lo.frames = 100;
  ASSERT_TRUE(run_closed_loop(sim, metric, ctrl, lo).converged);
  const ExposureGain before = ctrl.best();
  sim.set_illumination(4.0);
  long step_frame = -1, reconverged = -1;
  long k = 0;
  lo.frames = 100;
  lo.on_frame = [&](const LoopFrame& f) {
    if (f.output.restarted && step_frame < 0) step_frame = 0;
    if (f.output.converged && step_frame >= 0 && reconverged < 0) reconverged = k + 1;
    ++k;
  };
  const LoopSummary after = run_closed_loop(sim, metric, ctrl, lo);
  EXPECT_GE(after.restarts, 1u);
  EXPECT_EQ(after.stale_used, 0u);
  ASSERT_GT(reconverged, 0) << "never reconverged";
  EXPECT_LE(reconverged, 30) << "frames from the illumination step to convergence";
  const ExposureGain now = ctrl.best();
  EXPECT_LT(now.exposure_us * std::pow(10.0, now.gain_db / 20.0),
            0.6 * before.exposure_us * std::pow(10.0, before.gain_db / 20.0));
  const SweepResult truth = sweep_surface(sim, metric, kGrid);
  const SweepPoint held = score_point(sim, metric, now, kGrid.seeds);
  EXPECT_LT((truth.best.score - held.score) / (truth.max_score - truth.min_score), 0.02);
}

TEST(ClosedLoop, MeanBaselineReachesTargetMean) {
  QualityMetric metric;
  CameraSimulator sim(procedural(12, 2.0), sim_params({200.0, 0.0}, 6));
  MeanBrightnessController ctrl(sim.params().limits);
  LoopOptions lo;
  lo.frames = 150;
  const LoopSummary s = run_closed_loop(sim, metric, ctrl, lo);
  EXPECT_TRUE(s.converged);
  EXPECT_EQ(s.stale_used, 0u);
  EXPECT_NEAR(s.last_metric.mean, 110.0, 110.0 * 0.08);
}

}  // namespace
}  // namespace nae::sim
