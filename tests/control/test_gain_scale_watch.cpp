// GainScaleWatch: the dB a unitless gain code really is, measured from frame means.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "control/gain_scale_watch.hpp"

namespace {

using nae::ExposureGain;
using nae::GainScaleSample;
using nae::GainScaleWatch;
using nae::GainScaleWatchParams;

// A camera whose gain code is `true_db_per_assumed_db` times what the actuator assumes:
// frame mean after a compressive tone curve with a knee and a black offset (not a power
// law, so the interpolation is really tested), 0.3 % frame-to-frame noise.
struct Camera {
  double true_db_per_assumed_db = 1.0;
  double light = 1.0;
  std::mt19937 rng{3};
  double mean(const ExposureGain& at) {
    const double signal = light * at.exposure_us * std::pow(10.0, true_db_per_assumed_db * at.gain_db / 20.0) / 8000.0;
    std::normal_distribution<double> noise(1.0, 0.003);
    return (10.0 + 235.0 * std::pow(signal / (signal + 0.6), 0.7)) * noise(rng);
  }
};

// Feeds `frames` frames of each setting; returns whether the scale became known.
bool feed(GainScaleWatch* w, Camera* cam, std::initializer_list<ExposureGain> settings,
          unsigned frames = 3) {
  bool known = false;
  for (const ExposureGain& at : settings)
    for (unsigned k = 0; k < frames; ++k) known = w->add(GainScaleSample{at, cam->mean(at), 0.0, 0.0}) || known;
  return known;
}

// A search that starts at a high gain and then climbs a ladder at the lowest gain.
void high_gain_start_then_ladder(GainScaleWatch* w, Camera* cam) {
  feed(w, cam, {{600, 12.0}, {1000, 9.0}});
  feed(w, cam, {{1000, 0.0}, {2000, 0.0}, {4000, 0.0}, {8000, 0.0}, {16000, 0.0}});
}

TEST(GainScaleWatch, MeasuresACodeTwiceAsBigAsAssumed) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  high_gain_start_then_ladder(&w, &cam);
  ASSERT_TRUE(w.known());
  EXPECT_NEAR(w.scale(), 2.0, 0.06);
}

TEST(GainScaleWatch, MeasuresACodeSmallerThanAssumed) {
  Camera cam;
  cam.true_db_per_assumed_db = 0.5;
  GainScaleWatch w;
  // At half the assumed step, 12 and 18 "dB" are 6 and 9 dB: brackets at 2 and 3x.
  feed(&w, &cam, {{1500, 12.0}, {1000, 18.0}});
  feed(&w, &cam, {{1000, 0.0}, {2000, 0.0}, {4000, 0.0}, {8000, 0.0}});
  ASSERT_TRUE(w.known());
  EXPECT_NEAR(w.scale(), 0.5, 0.02);
}

TEST(GainScaleWatch, ConfirmsARightAssumption) {
  Camera cam;
  GainScaleWatch w;
  high_gain_start_then_ladder(&w, &cam);
  ASSERT_TRUE(w.known());
  EXPECT_NEAR(w.scale(), 1.0, 0.03);
}

TEST(GainScaleWatch, AddReportsTheFrameThatMadeItKnownOnce) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  unsigned became_known = 0;
  for (const ExposureGain& at : {ExposureGain{2000, 12.0}, ExposureGain{1500, 9.0}, ExposureGain{1000, 0.0},
                                 ExposureGain{2000, 0.0}, ExposureGain{4000, 0.0}, ExposureGain{8000, 0.0},
                                 ExposureGain{16000, 0.0}, ExposureGain{4000, 6.0}})
    for (int k = 0; k < 3; ++k) became_known += w.add(GainScaleSample{at, cam.mean(at), 0.0, 0.0});
  EXPECT_EQ(became_known, 1u);
}

TEST(GainScaleWatch, OneGainOnlyTellsNothing) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  EXPECT_FALSE(feed(&w, &cam, {{500, 0.0}, {1000, 0.0}, {2000, 0.0}, {4000, 0.0}, {8000, 0.0}, {16000, 0.0}}));
  EXPECT_TRUE(w.estimates().empty());
  EXPECT_DOUBLE_EQ(w.scale(), 1.0);
}

TEST(GainScaleWatch, AFrameOutsideEveryBracketTellsNothing) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  // 8 ms at 12 "dB" (24 dB true) is brighter than anything the ladder saw.
  feed(&w, &cam, {{8000, 12.0}, {16000, 12.0}});
  feed(&w, &cam, {{250, 0.0}, {500, 0.0}, {1000, 0.0}});
  EXPECT_FALSE(w.known());
  EXPECT_TRUE(w.estimates().empty());
}

TEST(GainScaleWatch, ClippedOrDarkFramesAreNotUsed) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  for (const ExposureGain& at : {ExposureGain{2000, 12.0}, ExposureGain{1500, 9.0}})
    for (int k = 0; k < 3; ++k) w.add(GainScaleSample{at, cam.mean(at), 0.0, 0.3});  // 30 % white
  feed(&w, &cam, {{1000, 0.0}, {2000, 0.0}, {4000, 0.0}, {8000, 0.0}, {16000, 0.0}});
  EXPECT_FALSE(w.known());
  EXPECT_FALSE(w.add(GainScaleSample{{1000, 0.0}, 5.0, 0.0, 0.0}));  // near black
  EXPECT_FALSE(w.add(GainScaleSample{{1000, 0.0}, NAN, 0.0, 0.0}));
}

TEST(GainScaleWatch, EstimatesThatDisagreeAreNotTakenForTheScale) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  feed(&w, &cam, {{600, 12.0}});
  cam.light = 2.0;  // the room light doubled between the two high-gain frames
  feed(&w, &cam, {{1000, 9.0}});
  cam.light = 1.0;
  feed(&w, &cam, {{1000, 0.0}, {2000, 0.0}, {4000, 0.0}, {8000, 0.0}, {16000, 0.0}, {32000, 0.0}});
  EXPECT_EQ(w.estimates().size(), 2u);
  EXPECT_FALSE(w.known());
}

TEST(GainScaleWatch, ASettingWhoseFramesDisagreeTakesNoPart) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  // The high-gain settings' second frames are 10 % brighter (still in transition).
  for (const ExposureGain& at : {ExposureGain{600, 12.0}, ExposureGain{1000, 9.0}}) {
    const double m = cam.mean(at);
    w.add(GainScaleSample{at, m, 0.0, 0.0});
    w.add(GainScaleSample{at, 1.1 * m, 0.0, 0.0});
  }
  feed(&w, &cam, {{1000, 0.0}, {2000, 0.0}, {4000, 0.0}, {8000, 0.0}, {16000, 0.0}});
  EXPECT_FALSE(w.known());
  EXPECT_TRUE(w.estimates().empty());
}

TEST(GainScaleWatch, WideBracketsAreNotInterpolated) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  feed(&w, &cam, {{600, 12.0}, {1000, 9.0}});
  feed(&w, &cam, {{1000, 0.0}, {8000, 0.0}, {64000, 0.0}});  // 3 stops apart
  EXPECT_FALSE(w.known());
}

TEST(GainScaleWatch, ResetForgets) {
  Camera cam;
  cam.true_db_per_assumed_db = 2.0;
  GainScaleWatch w;
  high_gain_start_then_ladder(&w, &cam);
  ASSERT_TRUE(w.known());
  w.reset();
  EXPECT_FALSE(w.known());
  EXPECT_DOUBLE_EQ(w.scale(), 1.0);
  EXPECT_TRUE(w.estimates().empty());
}

TEST(GainScaleWatch, DefaultParamsAreValid) {
  EXPECT_TRUE(GainScaleWatchParams{}.valid());
  GainScaleWatchParams p;
  p.min_mean = 250.0;
  EXPECT_FALSE(p.valid());
  // Invalid parameters are replaced by the defaults.
  EXPECT_DOUBLE_EQ(GainScaleWatch(p).params().min_mean, GainScaleWatchParams{}.min_mean);
}

}  // namespace
