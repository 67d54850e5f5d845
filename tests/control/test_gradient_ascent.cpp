// GradientAscentController (zhang2017-style baseline, issue 8) on the analytic fake camera:
// finds the peak of a score along its exposure-then-gain path, ignores stale frames,
// and stops at the end of the path for a monotone score.
#include <gtest/gtest.h>

#include <cmath>

#include "control/gradient_ascent_controller.hpp"
#include "control/make_controller.hpp"
#include "fake_camera.hpp"

namespace nae {
namespace {

struct GaRun {
  bool converged = false;
  unsigned frames = 0;
  unsigned stale_used = 0;
};

GaRun run(GradientAscentController& c, test::FakeCamera& cam, unsigned max_frames) {
  GaRun r;
  std::uint64_t last_id = 0;
  for (unsigned k = 0; k < max_frames; ++k) {
    const test::FakeFrame f = cam.next();
    const ControllerOutput out = c.step(f.m, f.applied);
    if (out.used_frame && f.applied.command_id != last_id) ++r.stale_used;
    if (out.command) {
      cam.command(*out.command);
      last_id = out.command->id;
    }
    r.frames = k + 1;
    if (out.converged) {
      r.converged = true;
      break;
    }
  }
  return r;
}

TEST(GradientAscent, PathCoordinateRoundTrips) {
  const GradientAscentController c;
  for (double t : {0.0, 0.3, 1.0, 1.5, 2.0}) EXPECT_NEAR(c.to_t(c.from_t(t)), t, 1e-12) << t;
  EXPECT_EQ(c.from_t(0.5).gain_db, 0.0);
  EXPECT_EQ(c.from_t(1.5).exposure_us, ControlLimits{}.exposure_max_us);
  EXPECT_NEAR(c.from_t(1.5).gain_db, 12.0, 1e-12);
  const ExposureGain junk = c.from_t(std::nan(""));
  EXPECT_TRUE(std::isfinite(junk.exposure_us) && std::isfinite(junk.gain_db));
  EXPECT_NE(make_controller("gradient-ascent"), nullptr);
}

TEST(GradientAscent, FindsThePeakInExposureAndInGain) {
  for (double peak : {0.6, 1.4}) {
    SCOPED_TRACE(peak);
    const ControlLimits limits;
    test::FakeCamera cam(limits, {limits.exposure_min_us, 0.0}, 2);
    cam.objective = [peak](double u, double v) {
      const double t = u + v;  // on the exposure-then-gain path
      return 1.0 - (t - peak) * (t - peak);
    };
    GradientAscentController c(limits);
    const GaRun r = run(c, cam, 400);
    ASSERT_TRUE(r.converged);
    EXPECT_EQ(r.stale_used, 0u);
    EXPECT_NEAR(c.to_t(c.best()), peak, 0.05);
    EXPECT_LE(r.frames, 200u);
  }
}

TEST(GradientAscent, MonotoneScoreEndsAtTheBrightEnd) {
  const ControlLimits limits;
  test::FakeCamera cam(limits, {1000.0, 0.0}, 2);
  cam.objective = [](double u, double v) { return u + v; };
  GradientAscentController c(limits);
  const GaRun r = run(c, cam, 400);
  ASSERT_TRUE(r.converged);
  EXPECT_GT(c.to_t(c.best()), 1.9);
}

}  // namespace
}  // namespace nae
