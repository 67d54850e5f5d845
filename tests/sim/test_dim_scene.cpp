// Issue 9: the paper metric in dim scenes, and the NoiseAwareRobust option.
// The first tests DOCUMENT the paper-faithful default (they are not wishes): if a
// change to the metric moves these optima, the change is visible here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "metric/quality_metric.hpp"
#include "sim/camera_simulator.hpp"
#include "sim/evaluation.hpp"

namespace nae::sim {
namespace {

constexpr double kMaxExposureUs = 67000.0;

CameraSimulator dim_sim(double white_e_per_us, const SensorParams& sensor = {}, int width = 160,
                        int height = 120) {
  SimParams sp;
  sp.sensor = sensor;
  sp.frame_interval_us = kMaxExposureUs;
  sp.limits.exposure_min_us = 1000.0;
  sp.limits.exposure_max_us = kMaxExposureUs;
  return CameraSimulator(make_procedural_scene({width, height, 1, 1, white_e_per_us}), sp);
}

SweepResult sweep(double white_e_per_us, MetricKind kind, const SensorParams& sensor = {},
                  int width = 160, int height = 120) {
  MetricParams mp;
  mp.kind = kind;
  QualityMetric metric(mp);
  SweepGrid grid;
  grid.exposures = 9;
  grid.gains = 9;  // 0, 3, ..., 24 dB
  grid.seeds = 2;
  return sweep_surface(dim_sim(white_e_per_us, sensor, width, height), metric, grid);
}

// The condition under which the failure reproduces here (docs/algorithm.md):
// a pedestal the ISP does not remove completely (16 of 64 DN left, black at code 20)
// and a pure power-law response (unbounded slope at 0, unlike sRGB's linear toe).
SensorParams residual_black_gamma_sensor() {
  SensorParams s;
  s.black_level_dn = 64.0;
  s.black_residual_dn = 16.0;
  s.response = ResponseCurve::Gamma;
  s.gamma = 2.2;
  return s;
}

// 3e-4 e-/us: a white pixel collects 20 e- in 67 ms, 2.5 DN of 12 bits at 0 dB.
TEST(DimScene, PaperMetricPicksMaxGainInVeryDimScene) {
  const SweepResult r = sweep(3e-4, MetricKind::NoiseAware);
  EXPECT_DOUBLE_EQ(r.best.value.gain_db, 24.0);
  EXPECT_NEAR(r.best.value.exposure_us, kMaxExposureUs, 1.0);
}

// Between that and bright scenes the paper's choice climbs with falling light
// (measured: 12 dB at 1e-3, 18 dB at 5e-4) while the exposure stays at its maximum.
TEST(DimScene, PaperMetricGainRisesAsLightFalls) {
  const SweepResult mid = sweep(1e-3, MetricKind::NoiseAware);
  EXPECT_NEAR(mid.best.value.exposure_us, kMaxExposureUs, 1.0);
  EXPECT_GT(mid.best.value.gain_db, 0.0);
  EXPECT_LT(mid.best.value.gain_db, 24.0);
}

TEST(DimScene, PaperMetricPicksLowGainOnBrightScene) {
  for (double b : {1.0, 8.0}) {
    const SweepResult r = sweep(b, MetricKind::NoiseAware);
    EXPECT_LE(r.best.value.gain_db, 3.0) << "white " << b << " e-/us";
    EXPECT_LT(r.best.value.exposure_us, kMaxExposureUs) << "white " << b << " e-/us";
  }
}

// Bright scenes: the selected frames have sigma well below the 4.75 DN where the
// noise threshold starts to exceed gamma, so the robust choice is the paper's.
TEST(DimScene, RobustMatchesPaperOnBrightScenes) {
  for (double b : {1.0, 8.0}) {
    const SweepResult paper = sweep(b, MetricKind::NoiseAware);
    const SweepResult robust = sweep(b, MetricKind::NoiseAwareRobust);
    EXPECT_DOUBLE_EQ(robust.best.value.gain_db, paper.best.value.gain_db) << b;
    EXPECT_DOUBLE_EQ(robust.best.value.exposure_us, paper.best.value.exposure_us) << b;
    EXPECT_DOUBLE_EQ(robust.best.score, paper.best.score) << b;
  }
}

// Dim scenes: never more gain than the paper, exposure at its maximum.
TEST(DimScene, RobustNeverPicksMoreGainThanPaperWhenDim) {
  for (double b : {3e-4, 1e-3}) {
    const SweepResult paper = sweep(b, MetricKind::NoiseAware);
    const SweepResult robust = sweep(b, MetricKind::NoiseAwareRobust);
    EXPECT_LE(robust.best.value.gain_db, paper.best.value.gain_db) << b;
    EXPECT_NEAR(robust.best.value.exposure_us, kMaxExposureUs, 1.0) << b;
  }
}

// 67 e- per white pixel at 67 ms, 320x240 (photos at their own size fail up to ~700 e-,
// docs/benchmarks.md).  With the residual black and gamma 2.2 the long, low-gain
// frames are dark (mean ~22 of 255) and their edges stay below gamma = 0.06, so eq. 1
// gives them no gradient at all (invalid); only noise lifts pixels over gamma, and the
// paper metric picks max gain at the shortest exposure.
TEST(DimScene, PaperMetricPicksMaxGainShortExposureWithResidualBlack) {
  const SensorParams sensor = residual_black_gamma_sensor();
  const SweepResult r = sweep(0.001, MetricKind::NoiseAware, sensor, 320, 240);
  EXPECT_DOUBLE_EQ(r.best.value.gain_db, 24.0);
  EXPECT_LT(r.best.value.exposure_us, kMaxExposureUs / 4.0);
  QualityMetric paper{MetricParams{}};
  const CameraSimulator sim = dim_sim(0.001, sensor, 320, 240);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(sim.width() * sim.height()));
  sim.render({kMaxExposureUs, 0.0}, 1, img.data(), sim.width(), PixelFormat::GRAY8);
  const MetricResult clean = paper.evaluate(ImageView{img.data(), sim.width(), sim.height(), sim.width(), 1});
  EXPECT_FALSE(clean.valid);
  EXPECT_EQ(clean.gradient, 0.0);
}

// Same light and size with the plain sensor (no pedestal, sRGB): the longest exposure.
TEST(DimScene, PaperMetricKeepsLongExposureWithPlainSensorAtSameLight) {
  const SweepResult r = sweep(0.001, MetricKind::NoiseAware, SensorParams{}, 320, 240);
  EXPECT_NEAR(r.best.value.exposure_us, kMaxExposureUs, 1.0);
  EXPECT_LT(r.best.value.gain_db, 24.0);
}

// The robust threshold removes the noise-driven gradient of those frames: the longest
// exposure is kept and the gain stays below the maximum (measured: 67 ms, 18 dB).
TEST(DimScene, RobustKeepsLongExposureWithResidualBlack) {
  const SweepResult r =
      sweep(0.001, MetricKind::NoiseAwareRobust, residual_black_gamma_sensor(), 320, 240);
  EXPECT_NEAR(r.best.value.exposure_us, kMaxExposureUs, 1.0);
  EXPECT_LT(r.best.value.gain_db, 24.0);
}

// The first version of the variant (z = 3.72, 1 in 1000) is not enough there: the
// masked sigma reads ~0.75x the true rms and the noise has a heavy upper tail.
TEST(DimScene, RobustWithZ372StillPicksMaxGainWithResidualBlack) {
  MetricParams mp;
  mp.kind = MetricKind::NoiseAwareRobust;
  mp.robust_noise_z = 3.7169221888498383;
  QualityMetric metric(mp);
  SweepGrid grid;
  grid.exposures = 9;
  grid.gains = 9;
  grid.seeds = 2;
  const SweepResult r =
      sweep_surface(dim_sim(0.001, residual_black_gamma_sensor(), 320, 240), metric, grid);
  EXPECT_DOUBLE_EQ(r.best.value.gain_db, 24.0);
  EXPECT_LT(r.best.value.exposure_us, kMaxExposureUs);
}

// Simulator: a fully subtracted pedestal is the plain model up to the rescale
// (black 64 of 4095: at most 1.6% in linear light).
TEST(DimScene, BlackLevelFullySubtractedIsThePlainModel) {
  SensorParams ped;
  ped.black_level_dn = 64.0;
  const CameraSimulator plain = dim_sim(1.0);
  const CameraSimulator sub = dim_sim(1.0, ped);
  const std::size_t n = static_cast<std::size_t>(plain.width() * plain.height());
  std::vector<std::uint8_t> a(n), b(n);
  plain.render_noiseless({20000.0, 0.0}, a.data(), plain.width(), PixelFormat::GRAY8);
  sub.render_noiseless({20000.0, 0.0}, b.data(), sub.width(), PixelFormat::GRAY8);
  int max_diff = 0;
  for (std::size_t i = 0; i < n; ++i) max_diff = std::max(max_diff, std::abs(int(a[i]) - int(b[i])));
  EXPECT_LE(max_diff, 2);
}

// A residual leaves black above 0 with its read noise on both sides; without one,
// black is code 0 and the negative half of the noise is clipped.
TEST(DimScene, BlackResidualKeepsTwoSidedNoiseAtBlack) {
  Scene dark;
  dark.width = 64;
  dark.height = 64;
  dark.radiance.assign(64 * 64, 0.0f);
  SimParams sp;
  sp.sensor.black_level_dn = 64.0;
  sp.sensor.black_residual_dn = 16.0;
  sp.sensor.dark_current_e_per_s = 0.0;
  const CameraSimulator sim(dark, sp);
  ASSERT_TRUE(sim.last_error().empty());
  const std::size_t n = 64 * 64;
  std::vector<std::uint8_t> ref(n), img(n);
  sim.render_noiseless({10000.0, 24.0}, ref.data(), 64, PixelFormat::GRAY8);
  // 16 of (4095 - 48) in linear light, sRGB-encoded: code 13.
  const double x = 16.0 / (4095.0 - 48.0);
  EXPECT_EQ(ref[0], std::lround(255.0 * (1.055 * std::pow(x, 1.0 / 2.4) - 0.055)));
  sim.render({10000.0, 24.0}, 3, img.data(), 64, PixelFormat::GRAY8);
  std::size_t below = 0, above = 0;
  for (std::size_t i = 0; i < n; ++i) {
    below += img[i] < ref[i];
    above += img[i] > ref[i];
  }
  EXPECT_GT(below, n / 4);
  EXPECT_GT(above, n / 4);

  SimParams plain;
  plain.sensor.dark_current_e_per_s = 0.0;
  const CameraSimulator sim0(dark, plain);
  sim0.render_noiseless({10000.0, 24.0}, ref.data(), 64, PixelFormat::GRAY8);
  EXPECT_EQ(ref[0], 0);
}

TEST(DimScene, BlackLevelValidation) {
  SensorParams s;
  s.black_level_dn = 2000.0;  // > 4096 / 4
  EXPECT_FALSE(s.validate().empty());
  s.black_level_dn = 64.0;
  s.black_residual_dn = 65.0;
  EXPECT_FALSE(s.validate().empty());
  s.black_residual_dn = 64.0;
  EXPECT_TRUE(s.validate().empty());
}

std::vector<std::uint8_t> noisy(int w, int h, double sigma, bool checker, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, sigma);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double base = checker ? (((x / 16 + y / 16) % 2) ? 180.0 : 70.0) : 125.0;
      img[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] =
          static_cast<std::uint8_t>(std::lround(std::clamp(base + n(rng), 0.0, 255.0)));
    }
  return img;
}

MetricResult score(const std::vector<std::uint8_t>& img, int w, int h, MetricKind kind) {
  MetricParams mp;
  mp.kind = kind;
  QualityMetric m(mp);
  return m.evaluate(ImageView{img.data(), w, h, w, 1});
}

// The mechanism: white noise of sigma 12 puts 11.5% of pixels above gamma = 0.06
// (Rayleigh tail exp(-86.5^2 / (2 * (sqrt(12) * 12)^2))), uniformly over the grid,
// so E(G)/s(G) is large (about 5 at 192 pixels per cell) and L_gradient ~ 10, more
// than any clean frame of the sweeps (<= 3.5).  The robust threshold removes it.
TEST(DimScene, PureNoiseHasGradientInformationOnlyForThePaper) {
  const int w = 160, h = 120;
  const std::vector<std::uint8_t> pure = noisy(w, h, 12.0, false, 3);
  const MetricResult paper = score(pure, w, h, MetricKind::NoiseAware);
  EXPECT_TRUE(paper.valid);
  EXPECT_GT(paper.gradient, 5.0);
  EXPECT_NEAR(paper.noise, 12.0, 1.0);

  // Almost none of the 19 200 pixels (1 in 10^6 for Gaussian noise) pass the noise
  // threshold.
  const MetricResult robust = score(pure, w, h, MetricKind::NoiseAwareRobust);
  EXPECT_LT(robust.gradient, 2.0);
  EXPECT_LT(robust.gradient, paper.gradient / 4.0);
  EXPECT_LT(robust.score, paper.score);

  // Real edges under the same noise keep their information.
  const std::vector<std::uint8_t> edges = noisy(w, h, 12.0, true, 3);
  const MetricResult textured = score(edges, w, h, MetricKind::NoiseAwareRobust);
  EXPECT_TRUE(textured.valid);
  EXPECT_GT(textured.gradient, 0.0);
  EXPECT_GT(textured.score, robust.score);
}

// A frame whose only edge (Sobel 120, g = 0.083 > gamma) is far below its noise
// level: a 1-pixel checkerboard of contrast 20 has Sobel 0 (so it is the homogeneous
// set) and Immerkaer response 8 * 20, sigma = 33.4, threshold 608.  The robust score
// then lies in the below-noise band: the paper's score minus below_noise_offset().
TEST(DimScene, EdgeBelowNoiseScoresInTheBelowNoiseBand) {
  const int w = 160, h = 120;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img[static_cast<std::size_t>(y * w + x)] =
          static_cast<std::uint8_t>((x < w / 2 ? 100 : 130) + ((x + y) % 2 ? 20 : 0));
  const MetricResult paper = score(img, w, h, MetricKind::NoiseAware);
  ASSERT_TRUE(paper.valid);
  EXPECT_GT(paper.gradient, 0.0);
  EXPECT_NEAR(paper.noise, kImmerkaerScale * 8.0 * 20.0, 1e-9);

  MetricParams mp;
  mp.kind = MetricKind::NoiseAwareRobust;
  QualityMetric m(mp);
  const MetricResult robust = m.evaluate(ImageView{img.data(), w, h, w, 1});
  EXPECT_FALSE(robust.valid);
  EXPECT_EQ(robust.gradient, 0.0);
  EXPECT_DOUBLE_EQ(robust.score, paper.score - m.below_noise_offset());
  EXPECT_LT(robust.score, -mp.beta * kMaxNoiseSigma);  // below every frame with real gradient
  EXPECT_GT(robust.score, m.invalid_score());          // above flat / blank frames
}

TEST(DimScene, NoiseGammaFollowsSigma) {
  const MetricParams mp;
  EXPECT_EQ(noise_gamma(mp, 0.0), mp.gamma);
  EXPECT_EQ(noise_gamma(mp, std::nan("")), mp.gamma);
  EXPECT_EQ(noise_gamma(mp, 2.0), mp.gamma);  // 36.4 magnitude units < 86.5
  // sigma 16: z sqrt(12) 16 = 291.3 -> 292 units (next multiple of 4) / 1442.5.
  EXPECT_NEAR(noise_gamma(mp, 16.0), 292.0 / kMaxSobelMagnitude, 1e-12);
  EXPECT_LE(noise_gamma(mp, 1e6), 0.95);
}

// Low-noise frames: the robust kind reports exactly the paper's numbers.
TEST(DimScene, RobustIsBitIdenticalWhenNoiseIsLow) {
  const int w = 160, h = 120;
  const std::vector<std::uint8_t> img = noisy(w, h, 1.5, true, 5);
  const MetricResult a = score(img, w, h, MetricKind::NoiseAware);
  const MetricResult b = score(img, w, h, MetricKind::NoiseAwareRobust);
  EXPECT_EQ(a.score, b.score);
  EXPECT_EQ(a.gradient, b.gradient);
  EXPECT_EQ(a.valid, b.valid);
}

// Colour path: three equal channels give the grey result (noise is the mean of
// three equal estimates, gradient on the luma = the plane), also when gamma_eff > gamma.
TEST(DimScene, RobustRgbOfEqualChannelsMatchesGray) {
  const int w = 160, h = 120;
  const std::vector<std::uint8_t> img = noisy(w, h, 12.0, true, 7);
  MetricParams mp;
  mp.kind = MetricKind::NoiseAwareRobust;
  QualityMetric m(mp);
  const ImageView v{img.data(), w, h, w, 1};
  const MetricResult gray = m.evaluate(v);
  const MetricResult rgb = m.evaluate_rgb(v, v, v);
  ASSERT_GT(noise_gamma(mp, gray.noise), mp.gamma);  // the robust path is exercised
  EXPECT_DOUBLE_EQ(rgb.noise, gray.noise);
  EXPECT_DOUBLE_EQ(rgb.gradient, gray.gradient);
  EXPECT_DOUBLE_EQ(rgb.score, gray.score);
  const MetricResult paper = score(img, w, h, MetricKind::NoiseAware);
  EXPECT_LT(gray.gradient, paper.gradient);
}

TEST(DimScene, KindNamesRoundTrip) {
  EXPECT_STREQ(to_string(MetricKind::NoiseAwareRobust), "noise-aware-robust");
  EXPECT_EQ(metric_kind_from_string("noise-aware-robust"), MetricKind::NoiseAwareRobust);
  MetricParams mp;
  mp.robust_noise_z = -1.0;
  EXPECT_FALSE(mp.validate().empty());
}

}  // namespace
}  // namespace nae::sim
