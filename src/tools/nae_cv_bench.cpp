// nae-cv-bench: our metric against a plain OpenCV implementation of the same
// metric (issue 17 goal 1), on the same GRAY8 frame, interleaved in one run.
//   nae-cv-bench [--size WxH] [--repeat N] IMAGE
// The OpenCV version is what a straightforward implementation writes: cv::Sobel
// to float, cv::magnitude, eq. 1 with cv::log on the whole interior, cv::mean
// per grid cell, cv::calcHist for the entropy, cv::filter2D with Immerkaer's
// kernel, std::nth_element for the percentile of eq. 6 and masked sums.  It is
// checked against ours (score within 1e-3, the LUT's documented error), then
// both are timed.  A benchmark, not a test: it prints figures and asserts
// nothing (apart from refusing to time two different results).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "metric/plane_scan.hpp"
#include "metric/quality_metric.hpp"

namespace {

struct CvResult {
  double gradient = 0.0, entropy = 0.0, noise = 0.0, score = 0.0;
};

double cv_gradient(const cv::Mat& magnitude, const nae::MetricParams& p) {
  // eq. 1 on every interior pixel: ln(lambda (g - gamma) + 1) / N_g, 0 below gamma.
  cv::Mat t = (magnitude / nae::kMaxSobelMagnitude - p.gamma) * p.lambda + 1.0;
  cv::max(t, 1.0, t);
  cv::log(t, t);
  t /= std::log(p.lambda * (1.0 - p.gamma) + 1.0);
  // eq. 2-3: cell means, their mean over their population standard deviation.
  std::vector<double> cells;
  for (int i = 0; i < p.grid_rows; ++i)
    for (int j = 0; j < p.grid_cols; ++j) {
      const int r0 = t.rows * i / p.grid_rows, r1 = t.rows * (i + 1) / p.grid_rows;
      const int c0 = t.cols * j / p.grid_cols, c1 = t.cols * (j + 1) / p.grid_cols;
      cells.push_back(cv::mean(t(cv::Range(r0, r1), cv::Range(c0, c1)))[0]);
    }
  cv::Scalar mean, sd;
  cv::meanStdDev(cells, mean, sd);
  const double ratio = sd[0] > 0.0 ? std::min(mean[0] / sd[0], p.gradient_ratio_cap)
                                   : p.gradient_ratio_cap;
  return p.k_gradient * ratio;
}

double cv_entropy(const cv::Mat& gray, const nae::MetricParams& p) {
  const int channels[] = {0};
  const int bins[] = {256};
  const float range[] = {0.0f, 256.0f};
  const float* ranges[] = {range};
  cv::Mat hist;
  cv::calcHist(&gray, 1, channels, cv::Mat(), hist, 1, bins, ranges);
  hist /= static_cast<double>(gray.total());
  double h = 0.0;
  for (int k = 0; k < 256; ++k) {
    const double q = hist.at<float>(k);
    if (q > 0.0) h -= q * std::log2(q);
  }
  return p.k_entropy * h;
}

double cv_noise(const cv::Mat& gray, const cv::Mat& magnitude, const nae::MetricParams& p) {
  const cv::Mat kernel = (cv::Mat_<float>(3, 3) << 1, -2, 1, -2, 4, -2, 1, -2, 1);
  cv::Mat response;
  cv::filter2D(gray, response, CV_32F, kernel);
  const cv::Rect interior(1, 1, gray.cols - 2, gray.rows - 2);
  cv::Mat abs_response = cv::abs(response(interior));
  // eq. 6: nearest-rank percentile of the magnitudes, ties included.
  std::vector<float> sorted(magnitude.begin<float>(), magnitude.end<float>());
  const std::size_t n = sorted.size();
  const std::size_t rank =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(p.percentile * n)));
  std::nth_element(sorted.begin(), sorted.begin() + (rank - 1), sorted.end());
  const float delta = sorted[rank - 1];
  // eq. 7: unsaturated centre pixels.
  const cv::Mat centre = gray(interior);
  const cv::Mat mask = (magnitude <= delta) & (centre >= p.tau_low) & (centre <= p.tau_high);
  const double samples = cv::countNonZero(mask);
  const double floor = std::max(p.min_noise_fraction * static_cast<double>(gray.total()),
                                static_cast<double>(p.min_noise_samples));
  // eq. 8 with Immerkaer's 1/6; the whole interior when the mask is too small.
  if (samples < floor || samples == 0.0)
    return nae::kImmerkaerScale * cv::sum(abs_response)[0] / static_cast<double>(n);
  return nae::kImmerkaerScale * cv::mean(abs_response, mask)[0];
}

CvResult cv_metric(const cv::Mat& gray, const nae::MetricParams& p) {
  cv::Mat gx, gy, magnitude;
  const cv::Rect interior(1, 1, gray.cols - 2, gray.rows - 2);
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx(interior), gy(interior), magnitude);
  CvResult r;
  r.gradient = cv_gradient(magnitude, p);
  r.entropy = cv_entropy(gray, p);
  r.noise = cv_noise(gray, magnitude, p);
  r.score = p.alpha * r.gradient + (1.0 - p.alpha) * r.entropy - p.beta * r.noise;
  return r;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <typename F>
double time_ms(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  const auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double, std::milli>(t1 - t0).count();
}

void usage() {
  std::puts("usage: nae-cv-bench [--size WxH] [--repeat N] IMAGE\n"
            "Scores IMAGE (converted to GRAY8, resized to WxH, default 1920x1080) with our metric\n"
            "and with a plain OpenCV implementation, N times each interleaved (default 50), and\n"
            "prints both medians and their ratio.  NAE_SIMD_LEVEL caps our kernels' level,\n"
            "OPENCV_CPU_DISABLE=AVX512-SKX OpenCV's (both at 2: an AVX2-only proxy).");
}

}  // namespace

int main(int argc, char** argv) {
  int width = 1920, height = 1080, repeat = 50;
  std::string path;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--size" && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%dx%d", &width, &height) != 2 || width < 3 || height < 3) {
        std::fprintf(stderr, "error: --size wants WxH, at least 3x3\n");
        return 2;
      }
    } else if (a == "--repeat" && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
    } else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else if (path.empty() && a.rfind("--", 0) != 0) {
      path = a;
    } else {
      std::fprintf(stderr, "error: unknown argument %s\n", a.c_str());
      usage();
      return 2;
    }
  }
  if (path.empty() || repeat < 1) {
    usage();
    return 2;
  }
  cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (image.empty()) {
    std::fprintf(stderr, "error: cannot read %s\n", path.c_str());
    return 1;
  }
  cv::Mat gray;
  cv::resize(image, gray, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
  if (!gray.isContinuous()) gray = gray.clone();

  cv::setNumThreads(1);  // one thread, as the element runs the metric
#if defined(__GLIBC__)
  // glibc returns blocks above 128 kB to the kernel with munmap, so every
  // OpenCV temporary is fresh memory, page-faulted in again on each call; on this
  // VM that made the OpenCV version 25x slower (480 ms instead of 19 ms), a cost of
  // the VM, not of OpenCV.  Keep freed blocks for reuse instead.
  mallopt(M_MMAP_THRESHOLD, 512 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
  nae::QualityMetric metric;
  const nae::MetricParams& p = metric.params();
  const nae::ImageView view(gray.data, gray.cols, gray.rows, static_cast<std::ptrdiff_t>(gray.step));
  const nae::MetricResult ours = metric.evaluate(view);
  const CvResult ref = cv_metric(gray, p);
  std::printf("nae-cv-bench: %s at %dx%d GRAY8, %d repetitions, one thread, SIMD level %d; "
              "OpenCV %s, %s (OPENCV_CPU_DISABLE caps it)\n",
              path.c_str(), width, height, repeat, nae::detail::active_simd_level(), CV_VERSION,
              cv::checkHardwareSupport(CV_CPU_AVX512_SKX) ? "AVX-512 on" : "AVX-512 off");
  std::printf("%-8s %10s %10s %10s %10s\n", "", "gradient", "entropy", "noise", "score");
  std::printf("%-8s %10.5f %10.5f %10.5f %10.5f\n", "ours", ours.gradient, ours.entropy,
              ours.noise, ours.score);
  std::printf("%-8s %10.5f %10.5f %10.5f %10.5f\n", "opencv", ref.gradient, ref.entropy, ref.noise,
              ref.score);
  if (!(std::fabs(ours.score - ref.score) <= 1e-3 * std::max(1.0, std::fabs(ref.score)))) {
    std::fprintf(stderr, "error: the two implementations disagree; not timing them\n");
    return 1;
  }
  std::vector<double> ours_ms, cv_ms;
  volatile double sink = 0.0;
  for (int r = 0; r < repeat; ++r) {
    ours_ms.push_back(time_ms([&] { sink = sink + metric.evaluate(view).score; }));
    cv_ms.push_back(time_ms([&] { sink = sink + cv_metric(gray, p).score; }));
  }
  const double a = median(ours_ms), b = median(cv_ms);
  std::printf("median ms: ours %.3f, opencv %.3f; opencv / ours = %.2fx\n", a, b, b / a);
  return 0;
}
