#include "sim/two_view.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

namespace nae::sim {

Homography identity_homography() { return {1, 0, 0, 0, 1, 0, 0, 0, 1}; }

Homography similarity_homography(double dx_px, double dy_px, double angle_deg, double scale,
                                 double cx, double cy) {
  const double a = angle_deg * 3.14159265358979323846 / 180.0;
  const double c = scale * std::cos(a), s = scale * std::sin(a);
  // x2 = R (x1 - centre) + centre + shift
  return {c, -s, cx - c * cx + s * cy + dx_px, s, c, cy - s * cx - c * cy + dy_px, 0, 0, 1};
}

Homography compose(const Homography& a, const Homography& b) {
  Homography r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double v = 0.0;
      for (int k = 0; k < 3; ++k) v += a[static_cast<std::size_t>(3 * i + k)] * b[static_cast<std::size_t>(3 * k + j)];
      r[static_cast<std::size_t>(3 * i + j)] = v;
    }
  return r;
}

bool invert_homography(const Homography& h, Homography* out) {
  for (double v : h)
    if (!std::isfinite(v)) return false;
  const double det = h[0] * (h[4] * h[8] - h[5] * h[7]) - h[1] * (h[3] * h[8] - h[5] * h[6]) +
                     h[2] * (h[3] * h[7] - h[4] * h[6]);
  double norm = 0.0;
  for (double v : h) norm = std::max(norm, std::abs(v));
  if (!(std::abs(det) > 1e-12 * norm * norm * norm)) return false;
  const double inv = 1.0 / det;
  *out = {(h[4] * h[8] - h[5] * h[7]) * inv, (h[2] * h[7] - h[1] * h[8]) * inv,
          (h[1] * h[5] - h[2] * h[4]) * inv, (h[5] * h[6] - h[3] * h[8]) * inv,
          (h[0] * h[8] - h[2] * h[6]) * inv, (h[2] * h[3] - h[0] * h[5]) * inv,
          (h[3] * h[7] - h[4] * h[6]) * inv, (h[1] * h[6] - h[0] * h[7]) * inv,
          (h[0] * h[4] - h[1] * h[3]) * inv};
  return true;
}

bool apply_homography(const Homography& h, double x, double y, double* ox, double* oy) {
  const double w = h[6] * x + h[7] * y + h[8];
  if (!std::isfinite(w) || std::abs(w) < 1e-12) return false;
  *ox = (h[0] * x + h[1] * y + h[2]) / w;
  *oy = (h[3] * x + h[4] * y + h[5]) / w;
  return std::isfinite(*ox) && std::isfinite(*oy);
}

Scene warp_scene(const Scene& in, const Homography& h) {
  Scene out;
  Homography inv;
  if (in.empty() || !invert_homography(h, &inv)) return out;
  out.width = in.width;
  out.height = in.height;
  out.channels = in.channels;
  out.radiance.assign(in.radiance.size(), 0.0f);
  const int ch = in.channels;
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      double sx = 0.0, sy = 0.0;
      if (!apply_homography(inv, x, y, &sx, &sy)) continue;
      // Nearest edge value outside the first view: no artificial border edge.
      sx = std::clamp(sx, 0.0, static_cast<double>(in.width - 1));
      sy = std::clamp(sy, 0.0, static_cast<double>(in.height - 1));
      const int x0 = std::min(static_cast<int>(sx), in.width - 1);
      const int y0 = std::min(static_cast<int>(sy), in.height - 1);
      const int x1 = std::min(x0 + 1, in.width - 1), y1 = std::min(y0 + 1, in.height - 1);
      const double tx = sx - x0, ty = sy - y0;
      for (int c = 0; c < ch; ++c) {
        const double v = (1 - ty) * ((1 - tx) * in.at(x0, y0, c) + tx * in.at(x1, y0, c)) +
                         ty * ((1 - tx) * in.at(x0, y1, c) + tx * in.at(x1, y1, c));
        out.radiance[(static_cast<std::size_t>(y) * static_cast<std::size_t>(out.width) +
                      static_cast<std::size_t>(x)) * static_cast<std::size_t>(ch) +
                     static_cast<std::size_t>(c)] = static_cast<float>(v);
      }
    }
  return out;
}

namespace {

cv::Mat to_mat(const ImageView& v) {
  cv::Mat m(v.height, v.width, CV_8UC1);
  for (int y = 0; y < v.height; ++y) {
    std::uint8_t* dst = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < v.width; ++x) dst[x] = v.at(x, y);
  }
  return m;
}

}  // namespace

OrbTaskResult orb_task_check(const ImageView& view1, const ImageView& view2, const Homography& truth,
                             const OrbTaskParams& p) {
  OrbTaskResult r;
  if (!view1.valid() || !view2.valid() || view1.width < 32 || view1.height < 32 ||
      view2.width < 32 || view2.height < 32) {
    r.error = "views must be valid 8-bit planes of at least 32x32 pixels";
    return r;
  }
  if (p.max_features < 1 || p.fast_threshold < 1 || !(p.correct_px > 0.0) ||
      !std::isfinite(p.correct_px)) {
    r.error = "bad ORB task parameters";
    return r;
  }
  Homography check;
  if (!invert_homography(truth, &check)) {
    r.error = "singular ground-truth homography";
    return r;
  }
  try {
    const cv::Mat a = to_mat(view1), b = to_mat(view2);
    cv::Ptr<cv::ORB> orb = cv::ORB::create(p.max_features);
    orb->setFastThreshold(p.fast_threshold);
    std::vector<cv::KeyPoint> ka, kb;
    cv::Mat da, db;
    orb->detectAndCompute(a, cv::noArray(), ka, da);
    orb->detectAndCompute(b, cv::noArray(), kb, db);
    r.features1 = static_cast<int>(ka.size());
    r.features2 = static_cast<int>(kb.size());
    if (ka.empty() || kb.empty()) return r;
    // Cross-checked nearest neighbour: the initial matches N_init.
    cv::BFMatcher matcher(cv::NORM_HAMMING, true);
    std::vector<cv::DMatch> matches;
    matcher.match(da, db, matches);
    r.matches = static_cast<int>(matches.size());
    std::vector<cv::Point2f> pa, pb;
    for (const cv::DMatch& m : matches) {
      const cv::Point2f& x1 = ka[static_cast<std::size_t>(m.queryIdx)].pt;
      const cv::Point2f& x2 = kb[static_cast<std::size_t>(m.trainIdx)].pt;
      pa.push_back(x1);
      pb.push_back(x2);
      double ex = 0.0, ey = 0.0;
      if (!apply_homography(truth, x1.x, x1.y, &ex, &ey)) continue;
      if (std::hypot(ex - x2.x, ey - x2.y) < p.correct_px) ++r.correct;
    }
    if (r.matches > 0) r.correct_ratio = static_cast<double>(r.correct) / r.matches;
    const double n_feat = 0.5 * (r.features1 + r.features2);
    if (n_feat > 0.0) r.correct_per_feature = r.correct / n_feat;
    if (pa.size() >= 8) {
      const cv::Mat hm = cv::findHomography(pa, pb, cv::LMEDS);
      if (hm.rows == 3 && hm.cols == 3) {
        Homography est;
        for (int i = 0; i < 9; ++i) est[static_cast<std::size_t>(i)] = hm.at<double>(i / 3, i % 3);
        const double w = view1.width - 1.0, h = view1.height - 1.0;
        const double corners[4][2] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
        double sum = 0.0;
        bool ok = true;
        for (const auto& c : corners) {
          double tx = 0, ty = 0, ex = 0, ey = 0;
          ok = ok && apply_homography(truth, c[0], c[1], &tx, &ty) &&
               apply_homography(est, c[0], c[1], &ex, &ey);
          if (ok) sum += std::hypot(tx - ex, ty - ey);
        }
        if (ok && std::isfinite(sum)) {
          r.homography_ok = true;
          r.homography_error_px = sum / 4.0;
        }
      }
    }
  } catch (const std::exception& e) {
    r.error = std::string("OpenCV: ") + e.what();
  }
  return r;
}

}  // namespace nae::sim
