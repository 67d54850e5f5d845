// LadderSearchController and its pieces (ExposureSplit, ScoreSpread, SceneWatch) on the
// analytic FakeCamera.  The two failure shapes of issue 15 are reproduced here and the
// same fixtures are shown to defeat the paper's Nelder-Mead search.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "control/exposure_split.hpp"
#include "control/ladder_search_controller.hpp"
#include "control/make_controller.hpp"
#include "control/nelder_mead_controller.hpp"
#include "control/scene_watch.hpp"
#include "control/score_spread.hpp"
#include "fake_camera.hpp"

namespace nae {
namespace {

using test::FakeCamera;

const ControlLimits kLimits{100.0, 33000.0, 0.0, 24.0};

TEST(ExposureSplit, ExposureFirstThenGain) {
  const ExposureSplit split(kLimits);
  EXPECT_NEAR(split.exposure_cap_stops(), std::log2(330.0), 1e-12);
  EXPECT_NEAR(split.max_stops(), std::log2(330.0) + 24.0 / (20.0 * std::log10(2.0)), 1e-9);
  const ExposureGain low = split.split(2.0);
  EXPECT_NEAR(low.exposure_us, 400.0, 1e-9);
  EXPECT_DOUBLE_EQ(low.gain_db, 0.0);
  const ExposureGain high = split.split(split.exposure_cap_stops() + 1.0);
  EXPECT_DOUBLE_EQ(high.exposure_us, 33000.0);
  EXPECT_NEAR(high.gain_db, 20.0 * std::log10(2.0), 1e-9);
  // Round trip, and 1 ms / 24 dB has the total exposure of about 15.8 ms / 0 dB.
  EXPECT_NEAR(split.stops_of(split.split(5.5)), 5.5, 1e-9);
  EXPECT_NEAR(split.split(split.stops_of({1000.0, 24.0})).exposure_us, 1000.0 * std::pow(10.0, 24.0 / 20.0), 1e-6);
  // Out of range and non-finite input clamps.
  EXPECT_DOUBLE_EQ(split.stops_of({1e9, 100.0}), split.max_stops());
  EXPECT_DOUBLE_EQ(split.stops_of({NAN, NAN}), 0.0);
  EXPECT_DOUBLE_EQ(split.split(NAN).exposure_us, 100.0);
}

TEST(ExposureSplit, StopsToMeanThroughGamma) {
  EXPECT_NEAR(stops_to_mean(55.0, 110.0), 2.2, 1e-12);
  EXPECT_NEAR(stops_to_mean(110.0, 55.0), -2.2, 1e-12);
  EXPECT_TRUE(std::isfinite(stops_to_mean(0.0, 110.0)));
  EXPECT_TRUE(std::isfinite(stops_to_mean(NAN, 110.0)));
}

TEST(ScoreSpread, PriorUntilRepeatsThenPooled) {
  ScoreSpread s(0.03, 2.0);
  EXPECT_DOUBLE_EQ(s.sd(), 0.03);
  // 20 degrees of freedom at sd 0.1 outweigh the prior's 2.
  for (int i = 0; i < 10; ++i) s.add_group(3, 2.0 * 0.01);
  EXPECT_NEAR(s.sd(), std::sqrt((20 * 0.01 + 2 * 0.0009) / 22.0), 1e-12);
  EXPECT_NEAR(s.difference_sd(1, 1), s.sd() * std::sqrt(2.0), 1e-12);
  s.add_group(1, 5.0);   // one sample: no information
  s.add_group(2, NAN);   // ignored
  EXPECT_NEAR(s.sd(), std::sqrt((20 * 0.01 + 2 * 0.0009) / 22.0), 1e-12);
}

TEST(SceneWatch, IgnoresNoiseFiresOnAMeanStep) {
  SceneWatch w;
  w.start();
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 0.05);
  for (int i = 0; i < 300; ++i) ASSERT_FALSE(w.add(0.6 + g(rng), 110.0 + 2.0 * g(rng))) << i;
  EXPECT_TRUE(w.has_reference());
  int fired_after = -1;
  for (int i = 0; i < 10 && fired_after < 0; ++i)
    if (w.add(0.6 + g(rng), 160.0)) fired_after = i + 1;
  EXPECT_GT(fired_after, 0);
  EXPECT_LE(fired_after, 6);
  EXPECT_NEAR(w.window_mean(), 160.0, 1e-9);
}

// A dim static frame whose score is sometimes invalid (no pixel above the gradient
// cut on that frame's noise: analogpattern_by_Peter_Nerlich from lomiri-wallpapers at
// 160x120, 425 us / 0 dB, score about -0.6 with one frame of -341.9 among 25) must not
// restart the search: the odd frame sits in change_frames consecutive windows.  A
// change that persists still fires, within change_frames + 2 frames.
TEST(SceneWatch, OneOddFrameIsNotASceneChange) {
  SceneWatch w;
  w.start();
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 0.02);
  for (int i = 0; i < 8; ++i) ASSERT_FALSE(w.add(-0.6 + g(rng), 41.5));
  ASSERT_TRUE(w.has_reference());
  for (int i = 0; i < 200; ++i) {
    const bool odd = i % 20 == 7;  // one frame in 20, apart from each other
    ASSERT_FALSE(w.add(odd ? -341.9 : -0.6 + g(rng), 41.5)) << i;
  }
  int fired_after = -1;
  for (int i = 0; i < 10 && fired_after < 0; ++i)
    if (w.add(-1.6 + g(rng), 41.5)) fired_after = i + 1;
  EXPECT_GT(fired_after, 0);
  EXPECT_LE(fired_after, static_cast<int>(w.params().change_frames) + 2);
}

// Issue 15's desk scene, analytically, over the total exposure b (stops above 100 us /
// 0 dB): a lamp keeps the frame usable at 200 us (b = 1), where the score has a small
// local peak; it then falls with exposure (the masked noise estimate grows faster than
// gradient and entropy) and stays low for 3 stops before it rises to the real optimum
// near b = 6.3 (8 ms / 0 dB).  Gain costs score (noise), steeply near 24 dB as in the
// issue's [-11.8, 0.68] range.  Frame-to-frame score noise 0.03 (issue: about 0.05 at
// 320x240).
double dip_score(double u, double v) {
  const double b = u * std::log2(330.0) + v * 24.0 / (20.0 * std::log10(2.0));
  const double local = 0.09 * std::exp(-std::pow((b - 1.0) / 0.8, 2.0));
  const double peak = 0.19 * std::exp(-std::pow((b - 6.3) / 1.0, 2.0));
  return 0.5 + local + peak - 12.0 * std::pow(v, 1.5);
}
constexpr double kDipBest = 0.69;  // at b = 6.3, 0 dB

FakeCamera dip_camera(ExposureGain start) {
  FakeCamera cam(kLimits, start, 2);
  cam.objective = dip_score;
  cam.noise = 0.03;
  cam.lamp_fraction = 0.2;
  return cam;
}

struct Held {
  double score = 0.0;
  long frames = -1;
};

Held run_to_hold(ExposureController& c, FakeCamera& cam) {
  const test::RunResult r = test::run(c, cam, 200, kLimits);
  Held h;
  h.frames = r.frames_to_converge;
  h.score = dip_score(cam.u(c.best()), cam.v(c.best()));
  return h;
}

TEST(LadderSearch, CrossesTheLowExposureDipFrom200us) {
  FakeCamera cam = dip_camera({200.0, 0.0});
  LadderSearchController c(kLimits);
  const Held h = run_to_hold(c, cam);
  ASSERT_GT(h.frames, 0);
  EXPECT_LE(h.frames, 30);
  EXPECT_GT(h.score, kDipBest - 0.02) << "held " << c.best().exposure_us << " us " << c.best().gain_db << " dB";
}

TEST(LadderSearch, FindsThePeakFromMaximumGain) {
  FakeCamera cam = dip_camera({1000.0, 24.0});
  LadderSearchController c(kLimits);
  const Held h = run_to_hold(c, cam);
  ASSERT_GT(h.frames, 0);
  EXPECT_LE(h.frames, 30);
  EXPECT_GT(h.score, kDipBest - 0.02) << "held " << c.best().exposure_us << " us " << c.best().gain_db << " dB";
}

// The dip fixture is a real failure shape: the paper's search holds the start's local
// peak (as in the issue: 13 evaluations near the start).  If this ever fails, Nelder-Mead
// was improved and CrossesTheLowExposureDipFrom200us no longer discriminates.  (From
// maximum gain Nelder-Mead finds this fixture's peak; its failure from 1 ms / 24 dB is
// reproduced with the real metric in test_closed_loop.cpp.)
TEST(LadderSearch, NelderMeadHoldsTheDipsLocalPeak) {
  FakeCamera cam = dip_camera({200.0, 0.0});
  NelderMeadController c(kLimits);
  const Held h = run_to_hold(c, cam);
  EXPECT_LT(h.score, kDipBest - 0.05) << "held " << c.best().exposure_us << " us " << c.best().gain_db << " dB";
}

// A defocused page (opencv-doc's text_defocus.jpg at 160x120): its edges pass the gamma cut
// only in bright frames, so every frame darker than about mean 170 is invalid.  From
// 1 ms / 24 dB the ladder's first rung lands near mean 110 and descends through invalid
// frames only; without a rankable rung it must also try the other side instead of holding
// the invalid frame nearest the target mean.
TEST(LadderSearch, TriesTheOtherSideWhenNoRungIsRankable) {
  FakeCamera cam(kLimits, {1000.0, 24.0}, 2);
  cam.noise = 0.02;
  cam.valid_mean_min = 170.0;
  cam.valid_mean_max = 250.0;
  const double u_peak = std::log(12000.0 / 100.0) / std::log(330.0);  // 12 ms / 0 dB, mean ~200
  cam.objective = [u_peak](double u, double v) { return 0.8 - 4.0 * std::pow(u - u_peak, 2.0) - v; };
  LadderSearchController c(kLimits);
  const test::RunResult r = test::run(c, cam, 200, kLimits);
  ASSERT_GT(r.frames_to_converge, 0);
  EXPECT_LE(r.frames_to_converge, 45);
  const double held_mean = cam.mean_of(c.best());
  EXPECT_GE(held_mean, cam.valid_mean_min) << "held " << c.best().exposure_us << " us " << c.best().gain_db << " dB";
  EXPECT_LT(held_mean, cam.valid_mean_max);
  EXPECT_GT(cam.objective(cam.u(c.best()), cam.v(c.best())), 0.75);
}

TEST(LadderSearch, HoldsStill300FramesOnAStaticScene) {
  FakeCamera cam = dip_camera({3000.0, 6.0});
  LadderSearchController c(kLimits);
  ASSERT_GT(test::run(c, cam, 200, kLimits).frames_to_converge, 0);
  const test::RunResult after = test::run(c, cam, 300, kLimits, false);
  EXPECT_EQ(after.commands, 0u);
  EXPECT_EQ(c.state(), ControllerState::Converged);
}

TEST(LadderSearch, ReconvergesWithin30FramesAfterA4xIlluminationStep) {
  FakeCamera cam(kLimits, {1000.0, 6.0}, 2);
  cam.noise = 0.02;
  // The optimum follows the light: best at a fixed total light (u shifts by log(4)/log(330)).
  cam.objective = [&cam](double u, double v) {
    const double shift = std::log(cam.brightness_scale) / std::log(330.0);
    return 1.0 - std::pow((u + shift - 0.6) / 0.25, 2.0) - 3.0 * v;
  };
  LadderSearchController c(kLimits);
  ASSERT_GT(test::run(c, cam, 200, kLimits).frames_to_converge, 0);
  ASSERT_EQ(test::run(c, cam, 30, kLimits, false).commands, 0u);  // the hold's reference frames
  const double before = cam.u(c.best());
  cam.brightness_scale = 4.0;
  const test::RunResult r = test::run(c, cam, 200, kLimits);
  ASSERT_GT(r.frames_to_converge, 0);
  EXPECT_LE(r.frames_to_converge, 30);
  EXPECT_NEAR(cam.u(c.best()), before - std::log(4.0) / std::log(330.0), 0.06);
}

// Pipelining: at a 2-frame delay the next rung is commanded while the previous one is in
// flight, so the ladder sends about one probe per frame (one per two frames without it),
// and the search still holds the dip fixture's optimum.
TEST(LadderSearch, PipelinesOneProbePerFrameAtDelay2) {
  for (const bool pipeline : {true, false}) {
    FakeCamera cam = dip_camera({200.0, 0.0});
    LadderSearchParams p;
    p.pipeline_probes = pipeline;
    LadderSearchController c(kLimits, p);
    unsigned early_commands = 0, stale = 0;
    long converged_at = -1;
    std::uint64_t last_id = 0;
    for (unsigned k = 0; k < 200 && converged_at < 0; ++k) {
      const test::FakeFrame f = cam.next();
      const ControllerOutput out = c.step(f.m, f.applied);
      if (out.used_frame && f.applied.command_id != last_id) ++stale;
      if (out.command) {
        cam.command(*out.command);
        last_id = out.command->id;
        if (k < 8) ++early_commands;
      }
      if (out.converged) converged_at = static_cast<long>(k) + 1;
    }
    if (pipeline)
      EXPECT_GE(early_commands, 6u);
    else
      EXPECT_LE(early_commands, 4u);
    ASSERT_GT(converged_at, 0) << pipeline;
    EXPECT_EQ(stale, 0u) << pipeline;
    EXPECT_GT(dip_score(cam.u(c.best()), cam.v(c.best())), kDipBest - 0.02) << pipeline;
  }
}

// Issue 15's flashing goal on the dip fixture from the four starts: from frame 10
// on, every frame's mean stays within [0.6x, 1.6x] of the converged mean (the last 10
// frames), and the search converges within 30 frames (the bound of the tests above).
TEST(LadderSearch, BrightnessSettlesWithinTheBandAfterFrame10) {
  for (const ExposureGain start : {ExposureGain{200.0, 0.0}, ExposureGain{1000.0, 24.0}, ExposureGain{33000.0, 0.0},
                                   ExposureGain{5000.0, 12.0}}) {
    FakeCamera cam = dip_camera(start);
    LadderSearchController c(kLimits);
    std::vector<double> means;
    long converged_at = -1;
    for (unsigned k = 0; k < 60; ++k) {
      const test::FakeFrame f = cam.next();
      means.push_back(f.m.mean);
      const ControllerOutput out = c.step(f.m, f.applied);
      if (out.command) cam.command(*out.command);
      if (out.converged && converged_at < 0) converged_at = static_cast<long>(k) + 1;
    }
    ASSERT_GT(converged_at, 0) << start.exposure_us;
    EXPECT_LE(converged_at, 30) << start.exposure_us;
    double ref = 0.0;
    for (std::size_t i = means.size() - 10; i < means.size(); ++i) ref += means[i] / 10.0;
    for (std::size_t i = 10; i < means.size(); ++i) {
      EXPECT_GE(means[i], 0.6 * ref) << start.exposure_us << " us, frame " << i;
      EXPECT_LE(means[i], 1.6 * ref) << start.exposure_us << " us, frame " << i;
    }
  }
}

// An optimum right below the clipping cliff (issue 15's held-out coffee, grass, gravel and
// sunrise; the development scenes astronaut.png and retina.jpg): the score rises slowly with
// exposure up to b = 6.4 (8.4 ms / 0 dB, mean about 170) and then falls by 0.8 per stop (the
// masked noise estimate falls back to its clipped-frame value).  A rung just below the cliff
// has a darker neighbour close to it and a brighter one far below it: smoothing across the
// cliff pulls the refinement a rung away from the peak.  Gain costs score as in dip_score.
double cliff_b(double u, double v) { return u * std::log2(330.0) + v * 24.0 / (20.0 * std::log10(2.0)); }
double cliff_score(double u, double v) {
  constexpr double kPeak = 6.4;
  const double b = cliff_b(u, v);
  const double side = b <= kPeak ? 0.06 * (b - kPeak) : -0.8 * (b - kPeak);
  return 0.6 + side - 2.0 * v;
}

TEST(LadderSearch, FindsAnOptimumRightBelowTheClippingCliff) {
  for (const ExposureGain start : {ExposureGain{200.0, 0.0}, ExposureGain{1000.0, 24.0}, ExposureGain{33000.0, 0.0},
                                   ExposureGain{5000.0, 12.0}}) {
    FakeCamera cam(kLimits, start, 2);
    cam.objective = cliff_score;
    cam.noise = 0.01;
    LadderSearchController c(kLimits);
    const test::RunResult r = test::run(c, cam, 200, kLimits);
    ASSERT_GT(r.frames_to_converge, 0) << start.exposure_us;
    EXPECT_LE(r.frames_to_converge, 30) << start.exposure_us;
    // 0.02 below the peak is a third of a stop on the slow side.
    EXPECT_GT(cliff_score(cam.u(c.best()), cam.v(c.best())), 0.6 - 0.02)
        << start.exposure_us << " us " << start.gain_db << " dB: held " << c.best().exposure_us << " us "
        << c.best().gain_db << " dB";
  }
}

// White objects on a black background (opencv-doc's pca_test1.jpg at 160x120 from 9 ms /
// 21 dB): 45 % of the frame is 1000x brighter than the rest and clipped for the first
// 3.7 stops below the start, so the mean falls only 135 -> 123 over 3 rungs while the score
// dips from a local bump (amplified background texture) to 0.3 before it rises to the real
// optimum where the objects are exposed (b = 5.3 stops above 100 us / 0 dB, mean about 90).
// Those dim-looking rungs must not count as "past the best": their mean hardly moved.
double clipped_objects_score(double u, double v) {
  const double b = cliff_b(u, v);
  return 0.3 + 0.17 * std::exp(-std::pow((b - 10.2) / 0.8, 2.0)) +
         0.9 * std::exp(-std::pow((b - 5.3) / 0.7, 2.0)) - 0.1 * v;
}

FakeCamera clipped_objects_camera(ExposureGain start) {
  FakeCamera cam(kLimits, start, 2);
  cam.objective = clipped_objects_score;
  cam.noise = 0.02;
  cam.lamp_fraction = 0.45;
  cam.lamp_ratio = 1000.0;
  cam.brightness_scale = 0.0028426;  // mean 135 at the start's total exposure
  return cam;
}

TEST(LadderSearch, DescendsThroughRungsWhoseMeanHardlyMoves) {
  const ExposureGain start{9009.0, 20.9};
  FakeCamera cam = clipped_objects_camera(start);
  // The fixture's shape: three rungs below the start's lowest-gain point the mean has
  // moved by under a quarter of what 3 stops predict, below mid-grey.
  const ExposureGain first{33000.0, 20.9 - 20.0 * std::log10(33000.0 / 9009.0)};
  const ExposureGain third{33000.0 / 8.0 * std::pow(10.0, first.gain_db / 20.0), 0.0};
  ASSERT_NEAR(cam.mean_of(first), 135.0, 1.0);
  ASSERT_LT(cam.mean_of(third), 140.0);
  ASSERT_LT(std::fabs(stops_to_mean(cam.mean_of(first), cam.mean_of(third))), 0.25 * 3.0);
  ASSERT_LT(clipped_objects_score(cam.u(third), cam.v(third)),
            clipped_objects_score(cam.u(first), cam.v(first)) - 0.1);

  LadderSearchController c(kLimits);
  const test::RunResult r = test::run(c, cam, 200, kLimits);
  ASSERT_GT(r.frames_to_converge, 0);
  EXPECT_LE(r.frames_to_converge, 30);
  EXPECT_GT(clipped_objects_score(cam.u(c.best()), cam.v(c.best())), 1.2 - 0.05)
      << "held " << c.best().exposure_us << " us " << c.best().gain_db << " dB";

  // Without the test (min_mean_follow 0) the ladder ends in the dip and holds the bump.
  LadderSearchParams off;
  off.min_mean_follow = 0.0;
  FakeCamera cam_off = clipped_objects_camera(start);
  LadderSearchController c_off(kLimits, off);
  test::run(c_off, cam_off, 200, kLimits);
  EXPECT_LT(clipped_objects_score(cam_off.u(c_off.best()), cam_off.v(c_off.best())), 0.6)
      << "the fixture no longer shows the failure: held " << c_off.best().exposure_us << " us";
}

TEST(LadderSearch, NeverUsesStaleFramesAndStaysInTheBox) {
  for (const unsigned delay : {1u, 2u, 4u}) {
    FakeCamera cam(kLimits, {150.0, 20.0}, delay);
    cam.noise = 0.02;
    LadderSearchController c(kLimits);
    const test::RunResult r = test::run(c, cam, 300, kLimits);
    EXPECT_GT(r.frames_to_converge, 0) << delay;
    EXPECT_EQ(r.stale_used, 0u) << delay;
    EXPECT_FALSE(r.out_of_box) << delay;
  }
}

TEST(LadderSearch, ResendsALostCommand) {
  FakeCamera cam(kLimits, {150.0, 0.0}, 2);
  cam.drop_commands = true;
  LadderSearchParams p;
  p.command_timeout_frames = 5;
  LadderSearchController c(kLimits, p);
  const test::RunResult r = test::run(c, cam, 40, kLimits);
  EXPECT_GE(r.commands, 4u);  // the first probe, then a resend every 5 frames
  EXPECT_EQ(c.state(), ControllerState::Searching);
}

TEST(LadderSearch, DegenerateBoxAndBadFramesNeverLeaveTheBox) {
  const ControlLimits flat{1000.0, 1000.0, 6.0, 6.0};
  LadderSearchController c(flat);
  AppliedControls a;
  a.value = {1000.0, 6.0};
  for (int k = 0; k < 100; ++k) {
    FrameMeasurement m;
    m.score = k % 3 == 0 ? NAN : 0.5;
    m.mean = k % 5 == 0 ? INFINITY : 100.0;
    m.valid = k % 7 != 0;
    const ControllerOutput out = c.step(m, a);
    if (out.command) {
      EXPECT_DOUBLE_EQ(out.command->value.exposure_us, 1000.0);
      EXPECT_DOUBLE_EQ(out.command->value.gain_db, 6.0);
      a.value = out.command->value;
      a.command_id = out.command->id;
    }
  }
  EXPECT_TRUE(std::isfinite(c.best().exposure_us));
  EXPECT_TRUE(std::isfinite(c.best_score()));
  EXPECT_TRUE(std::isfinite(c.score_spread()));
}

TEST(LadderSearch, ValidatesParamsAndSelectsByName) {
  LadderSearchParams p;
  EXPECT_EQ(p.validate(), "");
  p.rung_stops = 0.0;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.usable_mean_min = 200.0;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.watch.change_frames = 0;
  EXPECT_NE(p.validate(), "");
  for (const double follow : {-0.1, 1.1, std::nan("")}) {
    p = {};
    p.min_mean_follow = follow;
    EXPECT_NE(p.validate(), "") << follow;
  }
  p.min_mean_follow = 0.0;
  EXPECT_EQ(p.validate(), "");
  ASSERT_NE(make_controller("ladder"), nullptr);
  EXPECT_STREQ(make_controller("ladder")->name(), "ladder");
  EXPECT_STREQ(make_controller("ladder-search")->name(), "ladder");
  EXPECT_STREQ(make_controller("nelder-mead")->name(), make_controller("noise-aware")->name());
}

}  // namespace
}  // namespace nae
