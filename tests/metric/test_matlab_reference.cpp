// MetricReference::Matlab against values the authors' Metric_Our.m gives
// (GNU Octave 7.3 + octave-image 2.14 on Debian 12, run once by hand: see
// docs/algorithm.md, "MATLAB reference mode"), and its rules one by one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#if defined(NAE_TEST_HAVE_OPENCV)
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#endif

#include "metric/matlab_reference.hpp"
#include "metric/quality_metric.hpp"
#include "metric_reference.hpp"

#ifndef NAE_TEST_DATA_DIR
#error "NAE_TEST_DATA_DIR must name tests/data"
#endif

namespace nae {
namespace {

using test::Plane;

MetricParams matlab_params() {
  MetricParams p;
  p.reference = MetricReference::Matlab;
  return p;
}

#if defined(NAE_TEST_HAVE_OPENCV)
// Metric_Our.m on the top-left W x H of each committed photo (W, H the largest
// multiples of 10: MATLAB's 10x10 grid cannot index other sizes).  Value_Grad
// is E(G)/s(G) without K_g; Value_Noise the plain mean over the channels.
struct OctaveValues {
  const char* file;
  int width, height;
  double grad_ratio, entropy, noise, score;
};
constexpr OctaveValues kOctave[] = {
    {"brick", 510, 510, 4.349838414, 0.6819379147, 0.4469834348, 3.710240106},
    {"camera", 510, 510, 0.8678808985, 0.9037460843, 0.509621259, 1.032703866},
    {"chelsea", 450, 300, 0.8894554264, 0.8750135562, 0.8376580356, 0.9015092606},
    {"coffee", 600, 400, 1.056956639, 0.9571828408, 1.443900471, 0.8423148277},
    {"coins", 380, 300, 1.508412679, 0.9407368431, 1.212128315, 1.286320923},
    {"grass", 510, 510, 8.44034398, 0.9110835908, 7.825301691, 4.168804662},
    {"gravel", 510, 510, 13.94542263, 0.9066127794, 2.913967817, 10.53471864},
};

MetricResult score_photo(const OctaveValues& v, const MetricParams& params, cv::Mat& img) {
  img = cv::imread(std::string(NAE_TEST_DATA_DIR) + "/" + v.file + ".png", cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(img.empty()) << v.file;
  if (img.empty()) return {};
  const int ch = img.channels();
  const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(img.step[0]);
  QualityMetric metric(params);
  if (ch == 1) return metric.evaluate(ImageView(img.data, v.width, v.height, stride, 1));
  // OpenCV stores BGR.
  const ImageView b(img.data, v.width, v.height, stride, ch), g(img.data + 1, v.width, v.height, stride, ch),
      r(img.data + 2, v.width, v.height, stride, ch);
  return metric.evaluate_rgb(r, g, b);
}

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// The values above carry 10 significant digits.
constexpr double kPrinted = 2e-9;

TEST(MatlabReference, ReproducesMetricOurOnCommittedPhotos) {
  for (const OctaveValues& v : kOctave) {
    cv::Mat img;
    const MetricResult r = score_photo(v, matlab_params(), img);
    EXPECT_LT(rel(r.gradient, 2.0 * v.grad_ratio), kPrinted) << v.file;  // K_g = 2
    EXPECT_LT(rel(r.entropy, v.entropy), kPrinted) << v.file;
    EXPECT_LT(rel(r.noise, v.noise), kPrinted) << v.file;
    EXPECT_LT(rel(r.score, v.score), kPrinted) << v.file;
    EXPECT_TRUE(r.valid) << v.file;
  }
}

// The default rules (interior only, population std) are a different estimator:
// if the reference mode silently fell back to them, the test above would see it;
// this one shows the difference is there to be seen on these photos.
TEST(MatlabReference, DefaultRulesDifferMeasurably) {
  double worst_gradient = 0.0, worst_noise = 0.0;
  for (const OctaveValues& v : kOctave) {
    cv::Mat img;
    const MetricResult r = score_photo(v, MetricParams{}, img);
    worst_gradient = std::max(worst_gradient, rel(r.gradient, 2.0 * v.grad_ratio));
    worst_noise = std::max(worst_noise, rel(r.noise, v.noise));
  }
  EXPECT_GT(worst_gradient, 1e-3);
  EXPECT_GT(worst_noise, 1e-3);
}
#endif  // NAE_TEST_HAVE_OPENCV

// MATLAB's index int32(n*p) rounds half away from zero (round-half-even would
// give 2 for 2.5) and is at least 1 here (MATLAB would fail on index 0).
TEST(MatlabReference, PercentileIndexRoundsHalfAwayFromZero) {
  EXPECT_EQ(matlab_reference::percentile_index(5, 0.5), 3u);
  EXPECT_EQ(matlab_reference::percentile_index(7, 0.5), 4u);
  EXPECT_EQ(matlab_reference::percentile_index(100, 0.1), 10u);
  EXPECT_EQ(matlab_reference::percentile_index(4, 0.1), 1u);
  EXPECT_EQ(matlab_reference::percentile_index(9, 1.0), 9u);
}

// The homogeneous mask keeps ties at the threshold: one bright pixel in a flat
// 5x5 plane makes m2 > 0 at its 8 neighbours (Sobel has no centre weight), so
// the 3rd-smallest m2 is 0 and the 17 other pixels are all kept.
TEST(MatlabReference, MaskKeepsTiesAtTheThreshold) {
  Plane p(5, 5, 100);
  matlab_reference::NoiseTerm n = matlab_reference::noise(p.view(), matlab_params());
  EXPECT_EQ(n.samples, 25u);
  EXPECT_FALSE(n.fallback);
  p.at(2, 2) = 200;
  n = matlab_reference::noise(p.view(), matlab_params());
  EXPECT_EQ(n.samples, 17u);
}

// Replicate padding: a vertical step at the left edge is no gradient for the
// border column beyond the frame; zero padding in the Laplacian: a flat frame
// has |L| = 0 along the edges (row sums of the kernel are 0) and v at the corners.
TEST(MatlabReference, BordersAsMatlabPadsThem) {
  Plane p(8, 6, 90);
  MetricParams params = matlab_params();
  params.percentile = 1.0;  // every pixel homogeneous
  const matlab_reference::NoiseTerm n = matlab_reference::noise(p.view(), params);
  EXPECT_EQ(n.samples, 48u);
  // 4 corners with |L| = 90 each over 48 samples.
  EXPECT_NEAR(n.sigma, kImmerkaerScale * 4.0 * 90.0 / 48.0, 1e-12);
}

TEST(MatlabReference, FallbackUsesWholeFrameOverInterior) {
  // Everything saturated: N_S = 0 < H*W*1e-4, MATLAB's whole-image formula.
  Plane p(10, 10, 250);
  const matlab_reference::NoiseTerm n = matlab_reference::noise(p.view(), matlab_params());
  EXPECT_TRUE(n.fallback);
  EXPECT_EQ(n.samples, 0u);
  EXPECT_NEAR(n.sigma, kImmerkaerScale * 4.0 * 250.0 / 64.0, 1e-12);
}

TEST(MatlabReference, CellStdUsesNMinusOne) {
  // Left half textured, right half flat, 1x2 grid: cell means m and 0, so
  // mean/std = (m/2) / (m/sqrt(2)) = 1/sqrt(2) with N-1 (1 with the population std).
  Plane p(40, 20, 100);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 18; ++x) p.at(x, y) = ((x / 2 + y / 2) % 2) ? 40 : 200;
  MetricParams params = matlab_params();
  params.grid_rows = 1;
  params.grid_cols = 2;
  std::vector<double> cells;
  const matlab_reference::GradientTerm g = matlab_reference::gradient(p.view(), params, cells);
  ASSERT_EQ(cells.size(), 2u);
  ASSERT_GT(cells[0], 0.0);
  EXPECT_NEAR(g.ratio, (cells[0] + cells[1]) / 2.0 /
                           std::sqrt(((cells[0] - cells[1]) * (cells[0] - cells[1])) / 2.0),
              1e-12);
  EXPECT_TRUE(g.informative);
}

TEST(MatlabReference, StridedViewEqualsPacked) {
  const Plane p = test::structured(97, 61, 3.0, 5u);
  std::vector<std::uint8_t> wide(static_cast<std::size_t>(200) * 61, 7);
  for (int y = 0; y < 61; ++y)
    for (int x = 0; x < 97; ++x) wide[static_cast<std::size_t>(y) * 200 + 2 * x] = p.at(x, y);
  QualityMetric metric(matlab_params());
  const MetricResult a = metric.evaluate(p.view());
  const MetricResult b = metric.evaluate(ImageView(wide.data(), 97, 61, 200, 2));
  EXPECT_EQ(a.gradient, b.gradient);
  EXPECT_EQ(a.noise, b.noise);
  EXPECT_EQ(a.entropy, b.entropy);
}

TEST(MatlabReference, DegenerateFramesStayFinite) {
  QualityMetric metric(matlab_params());
  for (const Plane& p : {Plane(1, 1, 0), Plane(2, 7, 255), Plane(3, 3, 128), Plane(64, 48, 0),
                         Plane(64, 48, 255), Plane(64, 48, 120)}) {
    const MetricResult r = metric.evaluate(p.view());
    for (double v : {r.gradient, r.entropy, r.noise, r.score, r.mean}) EXPECT_TRUE(std::isfinite(v));
    EXPECT_FALSE(r.valid);
    EXPECT_EQ(r.score, metric.invalid_score());
  }
}

TEST(MatlabReference, ValidateRejectsWhatMatlabDoesNotCompute) {
  MetricParams p = matlab_params();
  EXPECT_EQ(p.validate(), "");
  p.kind = MetricKind::NoiseAwareRobust;
  EXPECT_NE(p.validate(), "");
  p.kind = MetricKind::Shim2014;
  EXPECT_NE(p.validate(), "");
  p = matlab_params();
  p.noise_method = NoiseMethod::Pca;
  EXPECT_NE(p.validate(), "");
  EXPECT_EQ(metric_reference_from_string("matlab"), MetricReference::Matlab);
  EXPECT_EQ(metric_reference_from_string("default"), MetricReference::Default);
  EXPECT_FALSE(metric_reference_from_string("octave").has_value());
}

TEST(MatlabReference, Rgb2grayRoundsLikeMatlab) {
  const std::uint8_t r = 255, g = 0, b = 0;
  std::vector<std::uint8_t> out;
  const ImageView gray = matlab_reference::rgb2gray(ImageView(&r, 1, 1, 1), ImageView(&g, 1, 1, 1),
                                                    ImageView(&b, 1, 1, 1), out);
  ASSERT_TRUE(gray.valid());
  EXPECT_EQ(gray.at(0, 0), 76);  // 0.298936 * 255 = 76.23
}

}  // namespace
}  // namespace nae
