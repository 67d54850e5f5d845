// Scenes for the simulator: procedural (default) or read from a photo / HDR file.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>

#if defined(NAE_HAVE_OPENCV)
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#endif

#include "sim/camera_simulator.hpp"
#include "sim/random.hpp"

namespace nae::sim {

namespace {

[[maybe_unused]] double srgb_decode(double v) {  // unused without OpenCV
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

struct Rgb {
  double r, g, b;
};

// Smooth value noise in [0, 1] on a lattice of `cells` per unit.
class ValueNoise {
 public:
  ValueNoise(std::uint64_t seed, int cells) : cells_(cells), v_(static_cast<std::size_t>((cells + 1) * (cells + 1))) {
    Rng rng(seed);
    for (double& x : v_) x = rng.uniform();
  }
  double at(double u, double w) const {
    const double fx = std::min(0.999999, std::max(0.0, u)) * cells_;
    const double fy = std::min(0.999999, std::max(0.0, w)) * cells_;
    const int ix = static_cast<int>(fx);
    const int iy = static_cast<int>(fy);
    const double tx = smooth(fx - ix);
    const double ty = smooth(fy - iy);
    auto g = [&](int x, int y) { return v_[static_cast<std::size_t>(y * (cells_ + 1) + x)]; };
    const double a = g(ix, iy) + tx * (g(ix + 1, iy) - g(ix, iy));
    const double b = g(ix, iy + 1) + tx * (g(ix + 1, iy + 1) - g(ix, iy + 1));
    return a + ty * (b - a);
  }

 private:
  static double smooth(double t) { return t * t * (3.0 - 2.0 * t); }
  int cells_;
  std::vector<double> v_;
};

enum class ShapeKind { Rect, Disc, Checker, Stripes };

struct Shape {
  ShapeKind kind;
  double x0, y0, x1, y1;  // normalised bounding box
  double reflectance;     // 0.02 .. 1
  Rgb tint;
  double period;          // texture period (normalised), checker/stripes
  bool shaded;            // disc with smooth radial shading
};

}  // namespace

Scene make_procedural_scene(const ProceduralSceneParams& params_in) {
  ProceduralSceneParams p = params_in;
  p.width = std::min(8192, std::max(8, p.width));
  p.height = std::min(8192, std::max(8, p.height));
  p.channels = p.channels == 3 ? 3 : 1;
  if (!std::isfinite(p.brightness_e_per_us) || p.brightness_e_per_us < 0.0) p.brightness_e_per_us = 8.0;

  Rng rng(mix_seed(p.seed, 0x5ce7e));
  const ValueNoise coarse(mix_seed(p.seed, 1), 4);
  const ValueNoise fine(mix_seed(p.seed, 2), 48);
  const Rgb bg_tint{0.8 + 0.4 * rng.uniform(), 0.8 + 0.4 * rng.uniform(), 0.8 + 0.4 * rng.uniform()};
  const double bg_lo = 0.04 + 0.1 * rng.uniform();
  const double bg_hi = 0.3 + 0.3 * rng.uniform();

  std::vector<Shape> shapes;
  const int count = 10 + static_cast<int>(rng.uniform() * 8.0);
  for (int i = 0; i < count; ++i) {
    Shape s;
    const double r = rng.uniform();
    s.kind = r < 0.45 ? ShapeKind::Rect : r < 0.75 ? ShapeKind::Disc : r < 0.88 ? ShapeKind::Checker
                                                                              : ShapeKind::Stripes;
    const double sw = 0.08 + 0.25 * rng.uniform();
    const double sh = 0.08 + 0.25 * rng.uniform();
    s.x0 = rng.uniform() * (1.0 - sw);
    s.y0 = rng.uniform() * (1.0 - sh);
    s.x1 = s.x0 + sw;
    s.y1 = s.y0 + sh;
    // Log-uniform reflectance, 0.02..1: dark and bright objects side by side.
    s.reflectance = 0.02 * std::pow(50.0, rng.uniform());
    s.tint = {0.7 + 0.6 * rng.uniform(), 0.7 + 0.6 * rng.uniform(), 0.7 + 0.6 * rng.uniform()};
    s.period = 0.01 + 0.04 * rng.uniform();
    s.shaded = rng.uniform() < 0.6;
    shapes.push_back(s);
  }

  Scene scene;
  scene.width = p.width;
  scene.height = p.height;
  scene.channels = p.channels;
  scene.radiance.resize(static_cast<std::size_t>(p.width) * static_cast<std::size_t>(p.height) *
                        static_cast<std::size_t>(p.channels));
  for (int y = 0; y < p.height; ++y) {
    const double v = (y + 0.5) / p.height;
    for (int x = 0; x < p.width; ++x) {
      const double u = (x + 0.5) / p.width;
      // Smooth background: large-scale shading plus a mild fine texture.
      double refl = bg_lo + (bg_hi - bg_lo) * (0.6 * coarse.at(u, v) + 0.4 * u);
      refl *= 0.85 + 0.3 * fine.at(u, v);
      Rgb tint = bg_tint;
      for (const Shape& s : shapes) {
        if (u < s.x0 || u >= s.x1 || v < s.y0 || v >= s.y1) continue;
        const double cx = 0.5 * (s.x0 + s.x1);
        const double cy = 0.5 * (s.y0 + s.y1);
        const double rx = 0.5 * (s.x1 - s.x0);
        const double ry = 0.5 * (s.y1 - s.y0);
        const double d = std::sqrt(((u - cx) / rx) * ((u - cx) / rx) + ((v - cy) / ry) * ((v - cy) / ry));
        switch (s.kind) {
          case ShapeKind::Rect:
            refl = s.reflectance;
            break;
          case ShapeKind::Disc:
            if (d > 1.0) continue;
            refl = s.shaded ? s.reflectance * (0.35 + 0.65 * std::sqrt(1.0 - d * d)) : s.reflectance;
            break;
          case ShapeKind::Checker: {
            const int a = static_cast<int>(std::floor((u - s.x0) / s.period));
            const int b = static_cast<int>(std::floor((v - s.y0) / s.period));
            refl = ((a + b) & 1) ? s.reflectance : s.reflectance * 0.25;
            break;
          }
          case ShapeKind::Stripes: {
            // Frequency rising across the patch: a range of detail scales.
            const double t = (u - s.x0) / (s.x1 - s.x0);
            refl = s.reflectance * (0.55 + 0.45 * std::sin((u - s.x0) / s.period * (1.0 + 3.0 * t) * 6.283));
            break;
          }
        }
        tint = s.tint;
      }
      refl = std::min(1.0, std::max(0.005, refl));
      const std::size_t base = (static_cast<std::size_t>(y) * static_cast<std::size_t>(p.width) +
                                static_cast<std::size_t>(x)) * static_cast<std::size_t>(p.channels);
      if (p.channels == 1) {
        scene.radiance[base] = static_cast<float>(refl * p.brightness_e_per_us);
      } else {
        scene.radiance[base] = static_cast<float>(std::min(1.0, refl * tint.r) * p.brightness_e_per_us);
        scene.radiance[base + 1] = static_cast<float>(std::min(1.0, refl * tint.g) * p.brightness_e_per_us);
        scene.radiance[base + 2] = static_cast<float>(std::min(1.0, refl * tint.b) * p.brightness_e_per_us);
      }
    }
  }
  return scene;
}

SceneLoadResult load_scene(const std::string& path, const SceneLoadOptions& opt) {
  SceneLoadResult result;
  if (path.empty()) {
    result.error = "empty scene path";
    return result;
  }
  if (opt.channels != 1 && opt.channels != 3) {
    result.error = "channels must be 1 or 3";
    return result;
  }
  if (opt.width < 0 || opt.height < 0 || opt.width > 16384 || opt.height > 16384) {
    result.error = "output size out of range";
    return result;
  }
  if (!std::isfinite(opt.brightness_e_per_us) || opt.brightness_e_per_us < 0.0) {
    result.error = "brightness must be finite and >= 0";
    return result;
  }
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    std::fclose(f);
  } else {
    result.error = "cannot open scene '" + path + "' (missing or unreadable file)";
    return result;
  }
#if !defined(NAE_HAVE_OPENCV)
  result.error = "cannot read scene '" + path + "': built without OpenCV (-Dopencv=disabled), "
                 "only procedural scenes";
  return result;
#else
  // OpenCV reads this when the EXR codec is first used; do not override a user's choice.
  setenv("OPENCV_IO_ENABLE_OPENEXR", "1", 0);
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  } catch (const std::exception& e) {
    result.error = "cannot read scene '" + path + "': " + e.what();
    return result;
  }
  if (img.empty()) {
    result.error = "cannot read scene '" + path + "' (missing file or unsupported format)";
    return result;
  }

  cv::Mat lin;
  if (img.depth() == CV_8U || img.depth() == CV_16U) {
    // Display-referred photo: undo the sRGB curve.
    const double scale = img.depth() == CV_8U ? 1.0 / 255.0 : 1.0 / 65535.0;
    img.convertTo(lin, CV_32F, scale);
    float* data = nullptr;
    if (!lin.isContinuous()) lin = lin.clone();
    data = lin.ptr<float>();
    const std::size_t n = lin.total() * static_cast<std::size_t>(lin.channels());
    for (std::size_t i = 0; i < n; ++i) data[i] = static_cast<float>(srgb_decode(data[i]));
  } else {
    img.convertTo(lin, CV_32F);
    if (!lin.isContinuous()) lin = lin.clone();
    float* data = lin.ptr<float>();
    const std::size_t n = lin.total() * static_cast<std::size_t>(lin.channels());
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(data[i]) || data[i] < 0.0f) data[i] = 0.0f;  // lossy EXR undershoot
    }
  }

  cv::Mat rgb;
  switch (lin.channels()) {
    case 1: cv::cvtColor(lin, rgb, cv::COLOR_GRAY2RGB); break;
    case 3: cv::cvtColor(lin, rgb, cv::COLOR_BGR2RGB); break;
    case 4: cv::cvtColor(lin, rgb, cv::COLOR_BGRA2RGB); break;
    default:
      result.error = "unsupported channel count in '" + path + "'";
      return result;
  }

  int w = opt.width;
  int h = opt.height;
  if (w == 0 && h == 0) {
    w = rgb.cols;
    h = rgb.rows;
  } else if (w == 0) {
    w = std::max(1, static_cast<int>(std::lround(static_cast<double>(h) * rgb.cols / rgb.rows)));
  } else if (h == 0) {
    h = std::max(1, static_cast<int>(std::lround(static_cast<double>(w) * rgb.rows / rgb.cols)));
  }
  if (w != rgb.cols || h != rgb.rows) {
    cv::Mat resized;
    const bool shrink = w < rgb.cols && h < rgb.rows;
    cv::resize(rgb, resized, cv::Size(w, h), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
    rgb = resized;
  }
  if (!rgb.isContinuous()) rgb = rgb.clone();

  Scene& scene = result.scene;
  scene.width = w;
  scene.height = h;
  scene.channels = opt.channels;
  scene.radiance.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) *
                        static_cast<std::size_t>(opt.channels));
  const float* src = rgb.ptr<float>();
  const double b = opt.brightness_e_per_us;
  for (std::size_t i = 0; i < static_cast<std::size_t>(w) * static_cast<std::size_t>(h); ++i) {
    const double r = std::max(0.0f, src[3 * i]);
    const double g = std::max(0.0f, src[3 * i + 1]);
    const double bl = std::max(0.0f, src[3 * i + 2]);
    if (opt.channels == 1) {
      scene.radiance[i] = static_cast<float>(b * (0.2126 * r + 0.7152 * g + 0.0722 * bl));
    } else {
      scene.radiance[3 * i] = static_cast<float>(b * r);
      scene.radiance[3 * i + 1] = static_cast<float>(b * g);
      scene.radiance[3 * i + 2] = static_cast<float>(b * bl);
    }
  }
  return result;
#endif
}

bool scene_files_supported() {
#if defined(NAE_HAVE_OPENCV)
  return true;
#else
  return false;
#endif
}

SceneLoadResult load_or_make_scene(const std::string& path, const SceneLoadOptions& options,
                                   std::uint64_t seed) {
  if (!path.empty()) return load_scene(path, options);
  SceneLoadResult result;
  ProceduralSceneParams p;
  if (options.width > 0) p.width = options.width;
  if (options.height > 0) p.height = options.height;
  p.channels = options.channels;
  p.seed = seed;
  p.brightness_e_per_us = options.brightness_e_per_us;
  result.scene = make_procedural_scene(p);
  return result;
}

}  // namespace nae::sim
