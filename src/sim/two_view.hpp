// Second view of a simulated scene under a known planar homography, and the ORB
// task-level check of the paper's Table II (Shin et al., IROS 2019, Sec. V-B) on a
// pair of 8-bit views: features, brute-force Hamming matches, matches consistent
// with the known geometry, and the error of the homography estimated from them.
// Protocol and deviations: docs/algorithm.md (task-level check).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "image/image_view.hpp"
#include "sim/camera_simulator.hpp"

namespace nae::sim {

// Row-major 3x3 matrix mapping view-1 pixel coordinates to view-2 coordinates,
// x2 ~ H x1 (pixel centres at integer coordinates).
using Homography = std::array<double, 9>;

Homography identity_homography();
// Rotation by angle_deg and scaling about (cx, cy), then a shift by (dx_px, dy_px).
Homography similarity_homography(double dx_px, double dy_px, double angle_deg, double scale,
                                 double cx, double cy);
// a * b (apply b first).
Homography compose(const Homography& a, const Homography& b);
// False (and `out` untouched) when |det| is ~0 or an entry is not finite.
bool invert_homography(const Homography& h, Homography* out);
// H x; false when the point maps to infinity (w ~ 0) or a value is not finite.
bool apply_homography(const Homography& h, double x, double y, double* ox, double* oy);

// The scene as a second camera of the same size sees it: out(x2) = in(H^-1 x2),
// bilinear, points outside the first view take the nearest edge value.  A singular
// H returns an empty scene.
Scene warp_scene(const Scene& scene, const Homography& h);

struct OrbTaskParams {
  int max_features = 5000;     // ORB nfeatures: large, so N_feat follows the image, not a cap
  int fast_threshold = 20;     // OpenCV default
  double correct_px = 3.0;     // match correct when |H x1 - x2| < this
};

struct OrbTaskResult {
  int features1 = 0;        // keypoints with a descriptor in view 1
  int features2 = 0;        // ... in view 2
  int matches = 0;          // N_init: cross-checked brute-force Hamming matches
  int correct = 0;          // N_correct: matches within correct_px of the truth
  double correct_ratio = 0.0;    // N_correct / N_init (0 when no match)
  double correct_per_feature = 0.0;  // N_correct / N_feat, N_feat = mean of features1, features2
  // Homography fitted to the matches (LMedS, deterministic; the paper uses LMedS for
  // its pose): mean distance of the four mapped image corners from the truth, px.
  bool homography_ok = false;
  double homography_error_px = 0.0;  // 0 when !homography_ok
  std::string error;                 // non-empty on bad input
};

// Views must be valid single-channel 8-bit planes of at least 32x32 pixels.
OrbTaskResult orb_task_check(const ImageView& view1, const ImageView& view2, const Homography& truth,
                             const OrbTaskParams& params = {});

}  // namespace nae::sim
