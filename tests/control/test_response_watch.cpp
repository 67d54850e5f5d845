// ResponseWatch: learning where a camera silently stops applying exposure or gain.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "control/response_watch.hpp"

namespace {

using nae::ExposureGain;
using nae::ResponseSample;
using nae::ResponseWatch;

// A camera whose gain stops at gain_max_db and exposure at exposure_max_us whatever
// is commanded; sRGB-like output (linear signal to the power 1/2.4), 0.3 % frame noise.
struct ClampingCamera {
  double gain_max_db = 1e9;
  double exposure_max_us = 1e9;
  double scene = 0.0004;  // linear signal per us at unity gain (0..1 full scale)
  std::mt19937 rng{3};
  ResponseSample frame(double exposure_us, double gain_db) {
    const double e = std::min(exposure_us, exposure_max_us);
    const double g = std::min(gain_db, gain_max_db);
    const double linear = std::min(1.0, scene * e * std::pow(10.0, g / 20.0));
    std::normal_distribution<double> noise(1.0, 0.003);
    ResponseSample s;
    s.applied = ExposureGain{exposure_us, gain_db};  // what the element believes
    s.mean = 255.0 * std::pow(linear, 1.0 / 2.4) * noise(rng);
    s.high_clip_fraction = linear >= 0.95 ? 0.5 : 0.0;
    return s;
  }
};

void probe(ResponseWatch* w, ClampingCamera* cam, double exposure_us, double gain_db,
           int frames = 3) {
  for (int i = 0; i < frames; ++i) w->add(cam->frame(exposure_us, gain_db));
}

TEST(ResponseWatch, LearnsAGainCeilingFromFlatSteps) {
  ClampingCamera cam;
  cam.gain_max_db = 12.0;
  ResponseWatch w;
  for (double g : {0.0, 6.0, 12.0, 18.0, 24.0}) probe(&w, &cam, 200.0, g);
  probe(&w, &cam, 400.0, 0.0);  // a new setting closes the last group
  EXPECT_NEAR(w.gain_ceiling_db(), 12.0, 1e-9);
  EXPECT_TRUE(std::isinf(w.exposure_ceiling_us()));
  nae::ControlLimits box;  // 0..24 dB
  EXPECT_NEAR(w.narrow(box).gain_max_db, 12.0, 1e-9);
  EXPECT_EQ(w.narrow(box).exposure_max_us, box.exposure_max_us);
}

TEST(ResponseWatch, LearnsAnExposureCeiling) {
  ClampingCamera cam;
  cam.exposure_max_us = 1000.0;
  ResponseWatch w;
  for (double e : {250.0, 500.0, 1000.0, 2000.0, 4000.0}) probe(&w, &cam, e, 0.0);
  probe(&w, &cam, 250.0, 6.0);
  EXPECT_NEAR(w.exposure_ceiling_us(), 1000.0, 1e-9);
  EXPECT_TRUE(std::isinf(w.gain_ceiling_db()));
}

TEST(ResponseWatch, ACameraThatRespondsEverywhereGetsNoCeiling) {
  ClampingCamera cam;
  ResponseWatch w;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ge(0.0, 24.0), le(std::log(100.0), std::log(2000.0));
  for (int i = 0; i < 300; ++i) probe(&w, &cam, std::exp(le(rng)), ge(rng), 2);
  EXPECT_TRUE(std::isinf(w.gain_ceiling_db()));
  EXPECT_TRUE(std::isinf(w.exposure_ceiling_us()));
}

TEST(ResponseWatch, OneFlatStepIsNotEnough) {
  // A scene that darkens exactly as the gain goes up looks flat once.
  ClampingCamera cam;
  ResponseWatch w;
  probe(&w, &cam, 300.0, 0.0);
  cam.scene /= std::pow(10.0, 6.0 / 20.0);
  probe(&w, &cam, 300.0, 6.0);
  probe(&w, &cam, 600.0, 6.0);
  EXPECT_TRUE(std::isinf(w.gain_ceiling_db()));
}

TEST(ResponseWatch, ClippedOrBlackFramesSayNothing) {
  ClampingCamera cam;
  cam.scene = 0.01;  // saturated from 100 us on: brightness cannot rise
  ResponseWatch w;
  for (double g : {0.0, 6.0, 12.0, 18.0}) probe(&w, &cam, 500.0, g);
  cam.scene = 1e-12;  // black: nothing to see either
  for (double g : {0.0, 6.0, 12.0, 18.0}) probe(&w, &cam, 100.0, g);
  probe(&w, &cam, 200.0, 0.0);
  EXPECT_TRUE(std::isinf(w.gain_ceiling_db()));
}

TEST(ResponseWatch, CeilingNeverBelowTheBoxMinimum) {
  ClampingCamera cam;
  cam.gain_max_db = 12.0;
  ResponseWatch w;
  for (double g : {0.0, 6.0, 12.0, 18.0, 24.0}) probe(&w, &cam, 200.0, g);
  probe(&w, &cam, 400.0, 0.0);
  nae::ControlLimits box;
  box.gain_min_db = 15.0;
  box.gain_max_db = 30.0;
  EXPECT_EQ(w.narrow(box).gain_max_db, 15.0);
  w.reset();
  EXPECT_TRUE(std::isinf(w.gain_ceiling_db()));
}

TEST(ResponseWatch, InvalidParamsFallBackToDefaults) {
  nae::ResponseWatchParams bad;
  bad.flat_fraction = 2.0;
  EXPECT_FALSE(bad.valid());
  EXPECT_TRUE(nae::ResponseWatchParams{}.valid());
  ResponseWatch w(bad);  // must still work
  ClampingCamera cam;
  cam.gain_max_db = 6.0;
  for (double g : {0.0, 6.0, 12.0, 18.0}) probe(&w, &cam, 200.0, g);
  probe(&w, &cam, 400.0, 0.0);
  EXPECT_NEAR(w.gain_ceiling_db(), 6.0, 1e-9);
}

}  // namespace

namespace {

TEST(ResponseWatch, AnAxisThatNeverRespondsIsNotACeiling) {
  // A source whose image ignores gain entirely: dead, not clamped.
  ClampingCamera cam;
  cam.gain_max_db = 0.0;
  ResponseWatch w;
  for (double g : {3.0, 9.0, 15.0, 21.0, 12.0, 6.0}) probe(&w, &cam, 200.0, g);
  probe(&w, &cam, 400.0, 0.0);
  EXPECT_TRUE(std::isinf(w.gain_ceiling_db()));
}

TEST(ResponseWatch, FramesOfThePreviousSettingInAGroupKeepItOut) {
  // Miscounted settling: each group starts with two frames still showing the previous
  // setting, which would make every step look flat against its predecessor.
  ClampingCamera cam;
  ResponseWatch w;
  double prev_gain = 0.0;
  for (double g : {0.0, 6.0, 12.0, 18.0, 24.0, 2.0, 8.0}) {
    for (int i = 0; i < 2; ++i) {
      ResponseSample stale = cam.frame(200.0, prev_gain);
      stale.applied.gain_db = g;
      w.add(stale);
    }
    probe(&w, &cam, 200.0, g, 2);
    prev_gain = g;
  }
  EXPECT_TRUE(std::isinf(w.gain_ceiling_db()));
}

}  // namespace

namespace {

TEST(ResponseWatch, ExposureStepsInsideOneUvcUnitAreNotJudged) {
  // libcamera's UVC handler truncates exposure to 100 us units: 110/187 us are both
  // 100 us and 221/263 us both 200 us, so these steps are flat without any clamp.
  ClampingCamera cam;
  ResponseWatch w;
  auto truncated = [&](double e) { return cam.frame(std::floor(e / 100.0) * 100.0, 0.0); };
  for (double e : {110.0, 221.0, 263.0, 111.0, 187.0, 221.0, 263.0, 110.0}) {
    for (int i = 0; i < 3; ++i) {
      ResponseSample s = truncated(e);
      s.applied.exposure_us = e;  // what the element believes
      w.add(s);
    }
  }
  probe(&w, &cam, 100.0, 6.0);
  EXPECT_TRUE(std::isinf(w.exposure_ceiling_us()));
}

}  // namespace
