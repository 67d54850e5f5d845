// Second view under a known homography and the ORB task check (issue 8): geometry
// helpers, warp_scene against the exact inverse map, and correct-match ratios with
// known answers (same views: ~1; wrong geometry or unrelated scenes: ~0).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/camera_simulator.hpp"
#include "sim/two_view.hpp"

namespace nae::sim {
namespace {

// Noiseless 8-bit picture of a scene: radiance scaled so the scene maximum is 255.
std::vector<std::uint8_t> to_8bit(const Scene& s, float max_radiance) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(s.width) * s.height);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      px[static_cast<std::size_t>(y) * s.width + x] = static_cast<std::uint8_t>(
          std::lround(std::clamp(255.0 * s.at(x, y) / max_radiance, 0.0, 255.0)));
  return px;
}

Scene procedural(std::uint64_t seed) {
  ProceduralSceneParams p;
  p.width = 320;
  p.height = 240;
  p.seed = seed;
  p.brightness_e_per_us = 1.0;
  return make_procedural_scene(p);
}

ImageView view_of(const std::vector<std::uint8_t>& px) { return ImageView(px.data(), 320, 240, 320, 1); }

TEST(TwoView, HomographyHelpers) {
  const Homography h = similarity_homography(5.0, -3.0, 90.0, 2.0, 10.0, 20.0);
  double x = 0, y = 0;
  ASSERT_TRUE(apply_homography(h, 10.0, 20.0, &x, &y));  // the centre only shifts
  EXPECT_NEAR(x, 15.0, 1e-12);
  EXPECT_NEAR(y, 17.0, 1e-12);
  ASSERT_TRUE(apply_homography(h, 11.0, 20.0, &x, &y));  // +x turns to +y, doubled
  EXPECT_NEAR(x, 15.0, 1e-12);
  EXPECT_NEAR(y, 19.0, 1e-12);
  Homography inv;
  ASSERT_TRUE(invert_homography(h, &inv));
  const Homography id = compose(inv, h);
  const Homography ref = identity_homography();
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(id[static_cast<std::size_t>(i)], ref[static_cast<std::size_t>(i)], 1e-12);
  EXPECT_FALSE(invert_homography(Homography{1, 2, 3, 2, 4, 6, 0, 0, 1}, &inv));  // singular
  EXPECT_FALSE(apply_homography(Homography{1, 0, 0, 0, 1, 0, 1, 0, 0}, 0.0, 5.0, &x, &y));
}

TEST(TwoView, WarpSceneSamplesTheInverseMap) {
  Scene ramp;
  ramp.width = 64;
  ramp.height = 48;
  ramp.radiance.resize(64 * 48);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) ramp.radiance[static_cast<std::size_t>(y * 64 + x)] = static_cast<float>(x + 100 * y);
  const Homography h = similarity_homography(3.5, -2.25, 4.0, 1.05, 31.5, 23.5);
  const Scene w = warp_scene(ramp, h);
  ASSERT_EQ(w.width, 64);
  ASSERT_EQ(w.height, 48);
  Homography inv;
  ASSERT_TRUE(invert_homography(h, &inv));
  int checked = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      double sx = 0, sy = 0;
      ASSERT_TRUE(apply_homography(inv, x, y, &sx, &sy));
      if (sx < 0 || sy < 0 || sx > 63 || sy > 47) continue;
      // Bilinear interpolation is exact on a linear ramp.
      EXPECT_NEAR(w.at(x, y), sx + 100 * sy, 0.02) << x << "," << y;
      ++checked;
    }
  EXPECT_GT(checked, 64 * 48 / 2);
  EXPECT_TRUE(warp_scene(ramp, Homography{}).empty());  // all-zero: singular
}

TEST(TwoView, IdenticalViewsMatchAlmostPerfectly) {
  const Scene s = procedural(1);
  const float top = *std::max_element(s.radiance.begin(), s.radiance.end());
  const std::vector<std::uint8_t> a = to_8bit(s, top);
  const OrbTaskResult r = orb_task_check(view_of(a), view_of(a), identity_homography());
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_GT(r.features1, 100);
  EXPECT_EQ(r.features1, r.features2);
  EXPECT_GT(r.correct_ratio, 0.98);
  EXPECT_TRUE(r.homography_ok);
  EXPECT_LT(r.homography_error_px, 0.5);
}

TEST(TwoView, WarpedViewMatchesByTheTrueGeometryOnly) {
  const Scene s = procedural(2);
  const float top = *std::max_element(s.radiance.begin(), s.radiance.end());
  const Homography h = similarity_homography(6.0, 4.0, 2.0, 1.02, 159.5, 119.5);
  const std::vector<std::uint8_t> a = to_8bit(s, top), b = to_8bit(warp_scene(s, h), top);
  const OrbTaskResult r = orb_task_check(view_of(a), view_of(b), h);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_GT(r.matches, 50);
  EXPECT_GT(r.correct_ratio, 0.8);
  EXPECT_GT(r.correct_per_feature, 0.3);
  EXPECT_TRUE(r.homography_ok);
  EXPECT_LT(r.homography_error_px, 2.0);
  // The same matches judged against a geometry 10 px off: hardly any is "correct".
  const Homography wrong = compose(similarity_homography(10.0, 0.0, 0.0, 1.0, 0.0, 0.0), h);
  const OrbTaskResult off = orb_task_check(view_of(a), view_of(b), wrong);
  EXPECT_EQ(off.matches, r.matches);
  EXPECT_LT(off.correct_ratio, 0.05);
  EXPECT_GT(off.homography_error_px, 5.0);
}

TEST(TwoView, UnrelatedScenesGiveFewCorrectMatches) {
  const Scene s1 = procedural(3), s2 = procedural(4);
  const float top = std::max(*std::max_element(s1.radiance.begin(), s1.radiance.end()),
                             *std::max_element(s2.radiance.begin(), s2.radiance.end()));
  const std::vector<std::uint8_t> a = to_8bit(s1, top), b = to_8bit(s2, top);
  const OrbTaskResult r = orb_task_check(view_of(a), view_of(b), identity_homography());
  ASSERT_TRUE(r.error.empty()) << r.error;
  // Cross-checking already rejects most pairs; some survive, and they must fail the
  // geometry (a 3 px disc is ~1e-4 of the frame).
  EXPECT_GE(r.matches, 5);
  EXPECT_LT(r.correct_ratio, 0.1);
}

TEST(TwoView, BadInputIsAnErrorNotACrash) {
  std::vector<std::uint8_t> px(16 * 16, 7);
  const ImageView tiny(px.data(), 16, 16, 16, 1);
  EXPECT_FALSE(orb_task_check(tiny, tiny, identity_homography()).error.empty());
  EXPECT_FALSE(orb_task_check(ImageView(), ImageView(), identity_homography()).error.empty());
  std::vector<std::uint8_t> flat(64 * 64, 9);
  const ImageView f(flat.data(), 64, 64, 64, 1);
  EXPECT_FALSE(orb_task_check(f, f, Homography{}).error.empty());  // singular truth
  const OrbTaskResult none = orb_task_check(f, f, identity_homography());
  EXPECT_TRUE(none.error.empty());
  EXPECT_EQ(none.matches, 0);
  EXPECT_EQ(none.correct_ratio, 0.0);
  EXPECT_FALSE(none.homography_ok);
}

}  // namespace
}  // namespace nae::sim
