// Nelder-Mead controller on analytic objectives (no metric, no simulator).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "control/make_controller.hpp"
#include "control/nelder_mead_controller.hpp"
#include "fake_camera.hpp"

namespace nae {
namespace {

using test::FakeCamera;
using test::run;

const ControlLimits kLimits{100.0, 33000.0, 0.0, 24.0};

TEST(NelderMeadParams, DefaultsValidAndBadRejected) {
  EXPECT_EQ(NelderMeadParams{}.validate(), "");
  NelderMeadParams p;
  p.epsilon = 0.0;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.contraction = 1.0;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.average_frames = 0;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.max_evaluations = 2;
  EXPECT_NE(p.validate(), "");
  p = {};
  p.simplex_tolerance = std::nan("");
  EXPECT_NE(p.validate(), "");
}

TEST(NelderMead, NormalisedCoordinatesRoundTrip) {
  NelderMeadController c(kLimits);
  const auto p = c.to_unit({100.0, 0.0});
  EXPECT_DOUBLE_EQ(p[0], 0.0);
  EXPECT_DOUBLE_EQ(p[1], 0.0);
  const auto q = c.to_unit({33000.0, 24.0});
  EXPECT_DOUBLE_EQ(q[0], 1.0);
  EXPECT_DOUBLE_EQ(q[1], 1.0);
  const ExposureGain v = c.from_unit(c.to_unit({1817.0, 7.5}));
  EXPECT_NEAR(v.exposure_us, 1817.0, 1e-6);
  EXPECT_NEAR(v.gain_db, 7.5, 1e-9);
  // Geometric mean of the range is the middle of the log axis.
  EXPECT_NEAR(c.to_unit({std::sqrt(100.0 * 33000.0), 12.0})[0], 0.5, 1e-12);
}

struct StartCase {
  double exposure_us;
  double gain_db;
  unsigned delay;
};

class NelderMeadConverges : public ::testing::TestWithParam<StartCase> {};

TEST_P(NelderMeadConverges, ReachesBumpOptimum) {
  const StartCase s = GetParam();
  NelderMeadParams p;
  p.max_evaluations = 60;
  p.simplex_tolerance = 0.01;
  p.score_tolerance = 1e-6;
  NelderMeadController c(kLimits, p);
  FakeCamera cam(kLimits, {s.exposure_us, s.gain_db}, s.delay);
  const auto r = run(c, cam, 1000, kLimits);
  ASSERT_GT(r.frames_to_converge, 0);
  EXPECT_EQ(r.stale_used, 0u);
  EXPECT_FALSE(r.out_of_box);
  const auto best = c.to_unit(c.best());
  EXPECT_NEAR(best[0], 0.6, 0.05);
  EXPECT_NEAR(best[1], 0.2, 0.05);
  EXPECT_EQ(c.state(), ControllerState::Converged);
}

INSTANTIATE_TEST_SUITE_P(Starts, NelderMeadConverges,
                         ::testing::Values(StartCase{100.0, 0.0, 2}, StartCase{33000.0, 24.0, 2},
                                           StartCase{100.0, 24.0, 2}, StartCase{5000.0, 0.0, 0},
                                           StartCase{2000.0, 12.0, 1}, StartCase{300.0, 6.0, 4}));

TEST(NelderMead, NeverScoresStaleFramesWithSettleAndAveraging) {
  NelderMeadParams p;
  p.settle_frames = 2;
  p.average_frames = 3;
  NelderMeadController c(kLimits, p);
  FakeCamera cam(kLimits, {1000.0, 0.0}, 3);
  std::uint64_t last_id = 0;
  unsigned used_since_command = 0;
  unsigned frames_since_landing = 0;
  bool landed = true;
  for (int k = 0; k < 600; ++k) {
    const auto f = cam.next();
    if (f.applied.command_id == last_id && !landed) {
      landed = true;
      frames_since_landing = 0;
    }
    const auto out = c.step(f.m, f.applied);
    if (out.used_frame) {
      EXPECT_EQ(f.applied.command_id, last_id) << "frame " << k;
      // The first settle_frames frames of a new command are never used.
      if (last_id != 0 && c.state() == ControllerState::Searching) {
        EXPECT_GE(frames_since_landing, p.settle_frames) << "frame " << k;
      }
      ++used_since_command;
    }
    ++frames_since_landing;
    if (out.command) {
      if (c.state() == ControllerState::Searching && last_id != 0) {
        // One evaluation = average_frames used frames (cached re-evaluations use none).
        EXPECT_TRUE(used_since_command == p.average_frames || used_since_command == 0)
            << used_since_command;
      }
      cam.command(*out.command);
      last_id = out.command->id;
      used_since_command = 0;
      landed = false;
    }
  }
  EXPECT_EQ(c.state(), ControllerState::Converged);
}

TEST(NelderMead, OptimumOutsideBoxClampsToEdge) {
  FakeCamera cam(kLimits, {1000.0, 12.0}, 2);
  cam.objective = [](double u, double v) { return -(u - 1.4) * (u - 1.4) - (v + 0.3) * (v + 0.3); };
  NelderMeadParams p;
  p.max_evaluations = 60;
  NelderMeadController c(kLimits, p);
  const auto r = run(c, cam, 1000, kLimits);
  ASSERT_GT(r.frames_to_converge, 0);
  EXPECT_FALSE(r.out_of_box);
  const ExposureGain b = c.best();
  EXPECT_GT(b.exposure_us, 25000.0);
  EXPECT_LT(b.gain_db, 2.0);
}

TEST(NelderMead, VertexIsTheAppliedValueNotTheCommand) {
  // The actuator quantises exposure to 1 ms: the held point must be a value that was
  // really applied, not the controller's wish.
  FakeCamera cam(kLimits, {1500.0, 3.0}, 2);
  cam.exposure_quantum_us = 1000.0;
  NelderMeadController c(kLimits);
  const auto r = run(c, cam, 1000, kLimits);
  ASSERT_GT(r.frames_to_converge, 0);
  const double e = c.best().exposure_us;
  EXPECT_NEAR(std::fmod(e + 1e-6, 1000.0), 0.0, 1e-3) << e;
}

// The first vertex is averaged over start_frames frames (default 2) at the same applied
// values before the first command: feed the same frame until a command comes.
ControllerOutput first_command(NelderMeadController& c, const FrameMeasurement& m, const AppliedControls& a) {
  ControllerOutput out;
  for (int k = 0; k < 8 && !out.command; ++k) out = c.step(m, a);
  return out;
}

TEST(NelderMead, InitialSimplexFollowsAlgorithm1Sign) {
  // Dark image (J < 128): h > 0, the first trial raises exposure.
  {
    NelderMeadController c(kLimits);
    FrameMeasurement m{0.5, 60.0, true};
    AppliedControls a{{1000.0, 6.0}, 0};
    const auto out = first_command(c, m, a);
    ASSERT_TRUE(out.command.has_value());
    EXPECT_GT(out.command->value.exposure_us, 1000.0);
    EXPECT_DOUBLE_EQ(out.command->value.gain_db, 6.0);
    EXPECT_EQ(out.command->id, 1u);
  }
  // Bright image (J >= 128): h < 0, the first trial lowers exposure.
  {
    NelderMeadController c(kLimits);
    const auto out = first_command(c, {0.5, 200.0, true}, {{1000.0, 6.0}, 0});
    ASSERT_TRUE(out.command.has_value());
    EXPECT_LT(out.command->value.exposure_us, 1000.0);
  }
  // At the box edge the step flips instead of becoming zero.
  {
    NelderMeadController c(kLimits);
    const auto out = first_command(c, {0.5, 60.0, true}, {{33000.0, 6.0}, 0});
    ASSERT_TRUE(out.command.has_value());
    EXPECT_LT(out.command->value.exposure_us, 33000.0 * 0.9);
  }
}

TEST(NelderMead, InitialStepSizeFromMeanIntensity) {
  // h = epsilon (1 - J/255) for J < 128 (Algorithm 1): brightness factor 1 + h on exposure.
  NelderMeadParams p;
  p.min_initial_step = 0.01;
  p.max_initial_step = 1.0;
  NelderMeadController c(kLimits, p);
  const double j = 100.0;
  const auto out = first_command(c, {0.5, j, true}, {{1000.0, 6.0}, 0});
  ASSERT_TRUE(out.command.has_value());
  const double h = 1.7 * (1.0 - j / 255.0);
  EXPECT_NEAR(out.command->value.exposure_us, 1000.0 * (1.0 + h), 1e-6);
}

TEST(NelderMead, StopsOnEvaluationBudget) {
  NelderMeadParams p;
  p.max_evaluations = 5;
  p.simplex_tolerance = 0.0;
  p.score_tolerance = 0.0;
  NelderMeadController c(kLimits, p);
  FakeCamera cam(kLimits, {500.0, 0.0}, 2);
  unsigned max_evals = 0;
  bool converged = false;
  for (int k = 0; k < 200 && !converged; ++k) {
    const auto f = cam.next();
    const auto out = c.step(f.m, f.applied);
    max_evals = std::max(max_evals, out.evaluations);
    converged = out.converged;
    if (out.command) cam.command(*out.command);
  }
  EXPECT_TRUE(converged);
  EXPECT_LE(max_evals, 5u);
  EXPECT_GE(max_evals, 3u);
}

TEST(NelderMead, HoldsStillWhenStaticEvenWithNoise) {
  FakeCamera cam(kLimits, {1000.0, 10.0}, 2);
  cam.noise = 0.01;
  NelderMeadController c(kLimits);
  const auto r = run(c, cam, 400, kLimits);
  ASSERT_GT(r.frames_to_converge, 0);
  const ExposureGain held = c.best();
  unsigned commands = 0;
  for (int k = 0; k < 300; ++k) {
    const auto f = cam.next();
    const auto out = c.step(f.m, f.applied);
    if (out.command) {
      cam.command(*out.command);
      ++commands;
    }
    EXPECT_FALSE(out.restarted);
  }
  EXPECT_LE(commands, 1u);  // at most the hold command itself
  EXPECT_EQ(c.state(), ControllerState::Converged);
  EXPECT_DOUBLE_EQ(c.best().exposure_us, held.exposure_us);
  EXPECT_DOUBLE_EQ(c.best().gain_db, held.gain_db);
}

TEST(NelderMead, RestartsOnSceneChange) {
  FakeCamera cam(kLimits, {1000.0, 10.0}, 2);
  NelderMeadController c(kLimits);
  auto r = run(c, cam, 400, kLimits, false);
  ASSERT_GT(r.frames_to_converge, 0);
  // 4x more light and the optimum moves to shorter exposure.
  cam.brightness_scale = 4.0;
  cam.objective = [](double u, double v) {
    return 1.0 - ((u - 0.35) * (u - 0.35) + (v - 0.2) * (v - 0.2)) / 0.2;
  };
  bool restarted = false;
  bool reconverged = false;
  for (int k = 0; k < 300 && !reconverged; ++k) {
    const auto f = cam.next();
    const auto out = c.step(f.m, f.applied);
    restarted = restarted || out.restarted;
    reconverged = restarted && out.converged;
    if (out.command) cam.command(*out.command);
  }
  EXPECT_TRUE(restarted);
  EXPECT_TRUE(reconverged);
  EXPECT_NEAR(c.to_unit(c.best())[0], 0.35, 0.06);
}

TEST(NelderMead, DarkInvalidStartStillFindsUsableExposure) {
  // Frames darker than mean 10 carry no information (metric invalid): the controller
  // must still move out of the dark corner.
  FakeCamera cam(kLimits, {100.0, 0.0}, 2);
  cam.invalid_when_dark = true;
  cam.brightness_scale = 0.1;
  ASSERT_LT(cam.mean_of({100.0, 0.0}), 10.0);
  NelderMeadController c(kLimits);
  const auto r = run(c, cam, 600, kLimits);
  ASSERT_GT(r.frames_to_converge, 0);
  EXPECT_EQ(r.stale_used, 0u);
  EXPECT_GT(cam.mean_of(c.best()), 10.0);
  EXPECT_NEAR(c.to_unit(c.best())[0], 0.6, 0.08);
}

TEST(NelderMead, NonFiniteMeasurementsNeverLeakIntoCommands) {
  NelderMeadController c(kLimits);
  FakeCamera cam(kLimits, {1000.0, 6.0}, 1);
  for (int k = 0; k < 200; ++k) {
    auto f = cam.next();
    if (k % 3 == 0) f.m.score = std::nan("");
    if (k % 5 == 0) f.m.mean = std::numeric_limits<double>::infinity();
    const auto out = c.step(f.m, f.applied);
    if (out.command) {
      EXPECT_TRUE(std::isfinite(out.command->value.exposure_us));
      EXPECT_TRUE(std::isfinite(out.command->value.gain_db));
      cam.command(*out.command);
    }
  }
  EXPECT_TRUE(std::isfinite(c.best_score()));
}

TEST(NelderMead, LostCommandIsResentWithNewId) {
  NelderMeadParams p;
  p.command_timeout_frames = 10;
  NelderMeadController c(kLimits, p);
  FakeCamera cam(kLimits, {1000.0, 6.0}, 2);
  cam.drop_commands = true;
  std::vector<std::pair<int, std::uint64_t>> sent;  // frame, id
  for (int k = 0; k < 30; ++k) {
    const auto f = cam.next();
    const auto out = c.step(f.m, f.applied);
    // Nothing lands, so nothing is scored after the start_frames (2) frames of the start point.
    EXPECT_FALSE(out.used_frame && k > 1);
    if (out.command) sent.push_back({k, out.command->id});
  }
  ASSERT_GE(sent.size(), 2u);
  EXPECT_EQ(sent[0].second, 1u);
  EXPECT_EQ(sent[1].second, 2u);
  EXPECT_EQ(sent[1].first - sent[0].first, 10);
}

TEST(NelderMead, ResetKeepsIdsIncreasing) {
  NelderMeadController c(kLimits);
  const auto a = first_command(c, {0.5, 60.0, true}, {{1000.0, 6.0}, 0});
  c.reset();
  EXPECT_EQ(c.state(), ControllerState::Idle);
  ASSERT_TRUE(a.command.has_value());
  const auto b = first_command(c, {0.5, 60.0, true}, {{1000.0, 6.0}, a.command->id});
  ASSERT_TRUE(a.command && b.command);
  EXPECT_GT(b.command->id, a.command->id);
}

// Noise on an equal-brightness ridge: the score falls steeply across the ridge and
// slowly along it towards more gain (the metric's shape on a photo such as
// tests/data/chelsea.png).  From this bright start (the chelsea bench start) the search
// used to stop at about 2 dB of gain; the polish must follow the ridge to 0 dB.
TEST(NelderMead, FollowsEqualBrightnessRidgeToLowGain) {
  // Log light per normalised unit: ln(330) along u, 24 dB along v.
  const double lu = std::log(33000.0 / 100.0);
  const double lv = 24.0 * std::log(10.0) / 20.0;
  const double ridge = 0.7 * lu;  // optimum at u = 0.7, v = 0 (about 5800 us, 0 dB)
  const StartCase starts[] = {{5349.0, 18.7, 2}, {1700.0, 21.4, 2}, {3000.0, 12.0, 2}, {8000.0, 8.0, 2}};
  for (const StartCase& s : starts) {
    FakeCamera cam(kLimits, {s.exposure_us, s.gain_db}, s.delay);
    cam.objective = [&](double u, double v) {
      const double across = (u * lu + v * lv - ridge) / 0.8;
      return 1.0 - across * across - 0.25 * v;
    };
    cam.noise = 0.015;
    NelderMeadController c(kLimits);
    const auto r = run(c, cam, 400, kLimits);
    ASSERT_GT(r.frames_to_converge, 0);
    EXPECT_LE(r.frames_to_converge, 90);
    const auto best = c.to_unit(c.best());
    EXPECT_LT(best[1], 0.06) << "start " << s.exposure_us << " us, " << s.gain_db << " dB";  // < 1.5 dB
    EXPECT_NEAR(best[0] * lu + best[1] * lv, ridge, 0.3);  // on the ridge
  }
}

TEST(MakeController, KnownNamesAndUnknown) {
  EXPECT_STREQ(make_controller("noise-aware")->name(), "noise-aware");
  EXPECT_STREQ(make_controller("mean")->name(), "mean");
  EXPECT_EQ(make_controller("bogus"), nullptr);
  const ControlLimits l = sanitize_limits({5000.0, 100.0, 30.0, -2.0}, 2000.0);
  EXPECT_DOUBLE_EQ(l.exposure_min_us, 100.0);
  EXPECT_DOUBLE_EQ(l.exposure_max_us, 2000.0);
  EXPECT_DOUBLE_EQ(l.gain_min_db, -2.0);
  EXPECT_DOUBLE_EQ(l.gain_max_db, 30.0);
}

}  // namespace
}  // namespace nae
