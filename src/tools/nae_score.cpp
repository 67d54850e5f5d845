// nae-score: score image files with the noise-aware quality metric.
//   nae-score [--metric NAME] [--noise-method NAME] [--reference NAME] [--json] [--repeat N] IMAGE...
// One line per image (JSON object with --json).  Unreadable files are reported
// on stderr, the rest are still scored, and the exit status is 1.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "metric/quality_metric.hpp"

namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: nae-score [--metric NAME] [--noise-method NAME] [--reference NAME] [--json]\n"
               "                 [--repeat N] IMAGE...\n"
               "  --metric NAME  noise-aware (default), gradient, entropy, gradient-entropy,\n"
               "                 noise-aware-robust, mean, shim2014, zhang2017, kim2018\n"
               "  --noise-method NAME  masked (default, the paper) or pca (patch PCA)\n"
               "  --reference NAME     default, or matlab: the authors' Metric_Our.m exactly\n"
               "                       (borders included, std N-1; scalar and slow)\n"
               "  --json         one JSON object per line\n"
               "  --repeat N     score each image N times, report time_ms_median (metric only)\n"
               "Colour images use the RGB path (luma gradient/entropy, per-channel noise).\n");
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += static_cast<char>(c);
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      o += buf;
    } else {
      o += static_cast<char>(c);
    }
  }
  return o;
}

// Only finite numbers reach the output (10 significant digits).
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  nae::MetricParams params;
  bool json = false;
  long repeat = 0;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--metric" || a == "--noise-method" || a == "--reference" || a == "--repeat") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "nae-score: %s needs a value\n", a.c_str());
        return 2;
      }
      const std::string v = argv[++i];
      if (a == "--metric") {
        const auto kind = nae::metric_kind_from_string(v);
        if (!kind) {
          std::fprintf(stderr, "nae-score: unknown metric '%s'\n", v.c_str());
          usage(stderr);
          return 2;
        }
        params.kind = *kind;
      } else if (a == "--noise-method") {
        const auto method = nae::noise_method_from_string(v);
        if (!method) {
          std::fprintf(stderr, "nae-score: unknown noise method '%s' (masked or pca)\n", v.c_str());
          usage(stderr);
          return 2;
        }
        params.noise_method = *method;
      } else if (a == "--reference") {
        const auto reference = nae::metric_reference_from_string(v);
        if (!reference) {
          std::fprintf(stderr, "nae-score: unknown reference '%s' (default or matlab)\n", v.c_str());
          usage(stderr);
          return 2;
        }
        params.reference = *reference;
      } else {
        char* end = nullptr;
        repeat = std::strtol(v.c_str(), &end, 10);
        if (end == v.c_str() || *end != '\0' || repeat < 1 || repeat > 1000000) {
          std::fprintf(stderr, "nae-score: --repeat needs an integer in 1..1000000\n");
          return 2;
        }
      }
    } else if (a.size() > 1 && a[0] == '-' && a != "-") {
      std::fprintf(stderr, "nae-score: unknown option '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) {
    usage(stderr);
    return 2;
  }
  if (const std::string err = params.validate(); !err.empty()) {
    std::fprintf(stderr, "nae-score: %s\n", err.c_str());
    return 2;
  }
  cv::setNumThreads(1);

  nae::QualityMetric metric(params);
  int failures = 0;
  for (const std::string& file : files) {
    if (!std::ifstream(file, std::ios::binary).good()) {
      std::fprintf(stderr, "nae-score: %s: cannot open file\n", file.c_str());
      ++failures;
      continue;
    }
    cv::Mat img;
    try {
      img = cv::imread(file, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
      std::fprintf(stderr, "nae-score: %s: cannot decode: %s\n", file.c_str(), e.what());
    }
    if (img.empty()) {
      std::fprintf(stderr, "nae-score: %s: cannot read or decode image\n", file.c_str());
      ++failures;
      continue;
    }
    if (img.depth() != CV_8U) {
      // 16-bit PNG/PPM: keep the top 8 bits, the metric is defined on 8-bit code values.
      std::fprintf(stderr, "nae-score: %s: converting %d-bit samples to 8 bits\n", file.c_str(),
                   img.depth() == CV_16U ? 16 : 0);
      cv::Mat tmp;
      img.convertTo(tmp, CV_8U, img.depth() == CV_16U ? 1.0 / 257.0 : 255.0);
      img = tmp;
    }
    const int ch = img.channels();
    if (ch != 1 && ch != 3 && ch != 4) {
      std::fprintf(stderr, "nae-score: %s: unsupported channel count %d\n", file.c_str(), ch);
      ++failures;
      continue;
    }
    const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(img.step[0]);
    const nae::ImageView plane(img.data, img.cols, img.rows, stride, ch);
    // OpenCV stores colour as BGR(A).
    const nae::ImageView b = plane, g(img.data + 1, img.cols, img.rows, stride, ch),
                         r(img.data + std::min(2, ch - 1), img.cols, img.rows, stride, ch);
    auto run = [&]() { return ch == 1 ? metric.evaluate(plane) : metric.evaluate_rgb(r, g, b); };
    nae::MetricResult res = run();
    double median_ms = -1.0;
    if (repeat > 0) {
      std::vector<double> ms;
      ms.reserve(static_cast<std::size_t>(repeat));
      for (long k = 0; k < repeat; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        res = run();
        const auto t1 = std::chrono::steady_clock::now();
        ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      }
      std::sort(ms.begin(), ms.end());
      const std::size_t n = ms.size();
      median_ms = (n % 2) ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
    }
    const int channels_used = ch == 1 ? 1 : 3;
    if (json) {
      std::printf(
          "{\"file\": \"%s\", \"width\": %d, \"height\": %d, \"channels\": %d, \"metric\": \"%s\", "
          "\"noise_method\": \"%s\", \"reference\": \"%s\", "
          "\"gradient\": %s, \"entropy\": %s, \"noise\": %s, \"score\": %s, \"mean\": %s, "
          "\"low_clip_fraction\": %s, \"high_clip_fraction\": %s, \"noise_samples\": %llu, "
          "\"noise_fallback\": %s, \"valid\": %s",
          json_escape(file).c_str(), img.cols, img.rows, channels_used, nae::to_string(params.kind),
          nae::to_string(params.noise_method), nae::to_string(params.reference),
          num(res.gradient).c_str(), num(res.entropy).c_str(), num(res.noise).c_str(),
          num(res.score).c_str(), num(res.mean).c_str(), num(res.low_clip_fraction).c_str(),
          num(res.high_clip_fraction).c_str(), static_cast<unsigned long long>(res.noise_samples),
          res.noise_fallback ? "true" : "false", res.valid ? "true" : "false");
      if (repeat > 0) std::printf(", \"repeat\": %ld, \"time_ms_median\": %s", repeat, num(median_ms).c_str());
      std::printf("}\n");
    } else {
      std::printf("%s: %dx%d ch=%d %s score=%s gradient=%s entropy=%s noise=%s mean=%s valid=%s",
                  file.c_str(), img.cols, img.rows, channels_used, nae::to_string(params.kind),
                  num(res.score).c_str(), num(res.gradient).c_str(), num(res.entropy).c_str(),
                  num(res.noise).c_str(), num(res.mean).c_str(), res.valid ? "yes" : "no");
      if (repeat > 0) std::printf(" time_ms_median=%s", num(median_ms).c_str());
      std::printf("\n");
    }
    std::fflush(stdout);
  }
  return failures ? 1 : 0;
}
