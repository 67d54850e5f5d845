// nae-noise-eval: the paper's Table III on real photographs.
//   nae-noise-eval [--trials N] [--seed S] [--verbose] [--reference NAME] [--pca-patch K]
//                  [--pca-iterations N] [--pca-max-patches N] IMAGE...
// Each image is converted to gray, i.i.d. Gaussian noise of sigma 1, 5, 10 is
// added (fixed seed, rounded and clipped to 8 bits) and the noise level is
// estimated by the masked estimator (paper eq. 6-8), by whole-image
// Immerkaer and by the patch-PCA estimator (Chen et al. 2015 with iterated
// weak-texture selection, src/metric/pca_noise_estimator.hpp; third row).
// Over all images x trials: b = |E(est) - sigma|,
// s = sqrt(E((est - E(est))^2)), MSE = b^2 + s^2 (paper eq. 12, after Chen et al.).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "metric/matlab_reference.hpp"
#include "metric/noise_estimator.hpp"
#include "metric/pca_noise_estimator.hpp"
#include "metric/quality_metric.hpp"

namespace {

struct Method {
  const char* name;
  nae::NoiseMethod method;
};
const Method kMethods[] = {{"masked (ours)", nae::NoiseMethod::Masked},
                           {"Immerkaer whole-image", nae::NoiseMethod::WholeImage}};
const char* const kPcaName = "pca (Chen 2015)";
constexpr int kRows = 3;  // masked, whole-image, pca
const double kSigmas[] = {1.0, 5.0, 10.0};

const char* const kMatlabName = "masked (MATLAB reference)";

// The masked row follows the MATLAB reference when asked; the others are unchanged.
nae::NoiseEstimate masked_or_reference(nae::NoiseEstimator& estimator, const nae::ImageView& view,
                                       nae::NoiseMethod method, nae::MetricReference reference) {
  if (method != nae::NoiseMethod::Masked || reference != nae::MetricReference::Matlab)
    return estimator.estimate(view, method);
  const nae::matlab_reference::NoiseTerm t = nae::matlab_reference::noise(view, nae::MetricParams{});
  nae::NoiseEstimate e;
  e.sigma = t.sigma;
  e.samples = t.samples;
  e.fallback = t.fallback;
  e.valid = view.width >= 3 && view.height >= 3;
  return e;
}

struct Stats {
  std::vector<double> est[3];
  std::vector<double> ms;
};

void usage(FILE* out) {
  std::fprintf(out, "usage: nae-noise-eval [--trials N] [--seed S] [--verbose] [--reference NAME]\n"
                   "                      [--pca-patch K] [--pca-iterations N] [--pca-max-patches N] IMAGE...\n"
                   "  --reference matlab  the masked row follows the authors' Metric_Our.m exactly\n"
                   "                      (borders included; default: this project's rules)\n");
}

}  // namespace

int main(int argc, char** argv) {
  long trials = 1;
  unsigned long seed = 20190101;
  bool verbose = false;
  nae::MetricReference reference = nae::MetricReference::Default;
  std::vector<std::string> files;
  nae::PcaNoiseParams pca_params;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--verbose") {
      verbose = true;
    } else if (a == "--reference" && i + 1 < argc) {
      const auto r = nae::metric_reference_from_string(argv[++i]);
      if (!r) {
        std::fprintf(stderr, "nae-noise-eval: unknown reference '%s' (default or matlab)\n", argv[i]);
        return 2;
      }
      reference = *r;
    } else if ((a == "--trials" || a == "--seed") && i + 1 < argc) {
      char* end = nullptr;
      const long v = std::strtol(argv[++i], &end, 10);
      if (*end != '\0' || v < (a == "--trials" ? 1 : 0)) {
        std::fprintf(stderr, "nae-noise-eval: bad value for %s\n", a.c_str());
        return 2;
      }
      if (a == "--trials") trials = v; else seed = static_cast<unsigned long>(v);
    } else if ((a == "--pca-patch" || a == "--pca-iterations" || a == "--pca-max-patches") &&
               i + 1 < argc) {
      char* end = nullptr;
      const long v = std::strtol(argv[++i], &end, 10);
      nae::PcaNoiseParams p = pca_params;
      if (a == "--pca-patch") p.patch_size = static_cast<int>(std::clamp(v, -1l, 1000l));
      else if (a == "--pca-iterations") p.refine_iterations = static_cast<int>(std::clamp(v, -1l, 1000l));
      else p.max_patches = static_cast<std::uint32_t>(std::clamp(v, 0l, 100000000l));
      const std::string err = p.validate();
      if (*end != '\0' || !err.empty()) {
        std::fprintf(stderr, "nae-noise-eval: bad value for %s: %s\n", a.c_str(),
                     err.empty() ? "not an integer" : err.c_str());
        return 2;
      }
      pca_params = p;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "nae-noise-eval: unknown option '%s'\n", a.c_str());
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
  cv::setNumThreads(1);

  nae::NoiseEstimator estimator;
  nae::PcaNoiseScratch pca_scratch;
  Stats stats[kRows];
  int failures = 0, used = 0;
  std::vector<std::uint8_t> noisy;
  for (std::size_t fi = 0; fi < files.size(); ++fi) {
    if (!std::ifstream(files[fi], std::ios::binary).good()) {
      std::fprintf(stderr, "nae-noise-eval: %s: cannot open file\n", files[fi].c_str());
      ++failures;
      continue;
    }
    const cv::Mat img = cv::imread(files[fi], cv::IMREAD_GRAYSCALE);
    if (img.empty() || img.depth() != CV_8U) {
      std::fprintf(stderr, "nae-noise-eval: %s: cannot read or decode image\n", files[fi].c_str());
      ++failures;
      continue;
    }
    ++used;
    const cv::Mat clean = img.isContinuous() ? img : img.clone();
    noisy.resize(clean.total());
    for (int si = 0; si < 3; ++si)
      for (long t = 0; t < trials; ++t) {
        std::mt19937_64 rng(seed + 1000003ull * fi + 7919ull * static_cast<unsigned>(si) + 104729ull * t);
        std::normal_distribution<double> n(0.0, kSigmas[si]);
        for (std::size_t k = 0; k < clean.total(); ++k) {
          const double v = std::lround(clean.data[k] + n(rng));
          noisy[k] = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
        }
        const nae::ImageView view(noisy.data(), clean.cols, clean.rows, clean.cols, 1);
        for (int mi = 0; mi < 2; ++mi) {
          const auto t0 = std::chrono::steady_clock::now();
          const nae::NoiseEstimate e = masked_or_reference(estimator, view, kMethods[mi].method, reference);
          const auto t1 = std::chrono::steady_clock::now();
          stats[mi].est[si].push_back(e.sigma);
          stats[mi].ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
          if (verbose)
            std::printf("%s %dx%d sigma=%g trial=%ld %s: %.4f (N_S=%llu%s)\n", files[fi].c_str(),
                        clean.cols, clean.rows, kSigmas[si], t, kMethods[mi].name, e.sigma,
                        static_cast<unsigned long long>(e.samples), e.fallback ? ", fallback" : "");
        }
        const auto t0 = std::chrono::steady_clock::now();
        const nae::PcaNoiseResult p = nae::estimate_noise_pca(view, pca_params, pca_scratch);
        const auto t1 = std::chrono::steady_clock::now();
        stats[2].est[si].push_back(p.sigma);
        stats[2].ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        if (verbose)
          std::printf("%s %dx%d sigma=%g trial=%ld %s: %.4f (patches=%llu, chen=%.4f%s)\n",
                      files[fi].c_str(), clean.cols, clean.rows, kSigmas[si], t, kPcaName, p.sigma,
                      static_cast<unsigned long long>(p.patches), p.chen_sigma,
                      p.valid ? "" : ", invalid");
      }
  }
  if (used == 0) {
    std::fprintf(stderr, "nae-noise-eval: no readable image\n");
    return 1;
  }
  std::printf("images: %d, trials per image and sigma: %ld, seed: %lu\n", used, trials, seed);
  std::printf("| method | s(1) | b(1) | MSE(1) | s(5) | b(5) | MSE(5) | s(10) | b(10) | MSE(10) | "
              "ms min | ms mean | ms max |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  double mse[kRows][3] = {};
  for (int mi = 0; mi < kRows; ++mi) {
    std::printf("| %s |", mi == 0 && reference == nae::MetricReference::Matlab ? kMatlabName
                          : mi < 2 ? kMethods[mi].name : kPcaName);
    for (int si = 0; si < 3; ++si) {
      const std::vector<double>& v = stats[mi].est[si];
      double mean = 0;
      for (double x : v) mean += x;
      mean /= static_cast<double>(v.size());
      double var = 0;
      for (double x : v) var += (x - mean) * (x - mean);
      const double s = std::sqrt(var / static_cast<double>(v.size()));
      const double b = std::abs(mean - kSigmas[si]);
      mse[mi][si] = b * b + s * s;
      std::printf(" %.4f | %.4f | %.4f |", s, b, mse[mi][si]);
    }
    const std::vector<double>& ms = stats[mi].ms;
    double mean_ms = 0;
    for (double x : ms) mean_ms += x;
    mean_ms /= static_cast<double>(ms.size());
    std::printf(" %.3f | %.3f | %.3f |\n", *std::min_element(ms.begin(), ms.end()), mean_ms,
                *std::max_element(ms.begin(), ms.end()));
  }
  std::printf("MSE ratio whole-image / masked: sigma 1: %.2fx, sigma 5: %.2fx, sigma 10: %.2fx\n",
              mse[1][0] / std::max(mse[0][0], 1e-300), mse[1][1] / std::max(mse[0][1], 1e-300),
              mse[1][2] / std::max(mse[0][2], 1e-300));
  std::printf("MSE ratio whole-image / pca: sigma 1: %.2fx, sigma 5: %.2fx, sigma 10: %.2fx\n",
              mse[1][0] / std::max(mse[2][0], 1e-300), mse[1][1] / std::max(mse[2][1], 1e-300),
              mse[1][2] / std::max(mse[2][2], 1e-300));
  return failures ? 1 : 0;
}
