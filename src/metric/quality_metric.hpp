// Noise-aware image quality metric of Shin et al., IROS 2019 (eq. 1-9):
//   f(I) = alpha * L_gradient + (1 - alpha) * L_entropy - beta * sigma_noise
// See docs/algorithm.md for every formula, constant and deviation.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "image/image_view.hpp"
#include "metric/baseline_metrics.hpp"
#include "metric/noise_estimator.hpp"
#include "metric/plane_scan.hpp"

namespace nae {

// Which score the metric reports.  The terms are always computed and reported;
// only `score` changes with the kind.
enum class MetricKind {
  NoiseAware,       // alpha*Lg + (1-alpha)*Le - beta*sigma   (the paper, eq. 9)
  GradientOnly,     // Lg                                       (ablation, Fig. 5a)
  EntropyOnly,      // Le
  GradientEntropy,  // alpha*Lg + (1-alpha)*Le                  (ablation, Fig. 5b)
  // Not in the paper (issue 9): eq. 9 with the gradient threshold of eq. 1 raised
  // to what sensor noise of the frame's sigma_noise produces, gamma_eff =
  // max(gamma, robust_noise_z * sqrt(12) * sigma / 1442.5), so noise alone is not
  // counted as gradient information.  Costs a second Sobel pass when gamma_eff > gamma.
  NoiseAwareRobust,
  // Baselines the paper compares with (issue 8): `score` and `valid` are
  // evaluate_baseline() of the same plane (colour: its BT.601 luma) with
  // MetricParams::baseline; every other field is filled as for NoiseAware.
  Mean,       // BaselineKind::Mean (libcamera-style mean-brightness target)
  Shim2014,   // BaselineKind::Shim2014
  Zhang2017,  // BaselineKind::Zhang2017
  Kim2018,    // BaselineKind::Kim2018
};

const char* to_string(MetricKind kind);  // "mean", "shim2014", ... for the baselines
std::optional<MetricKind> metric_kind_from_string(const std::string& name);
// Every kind, in declaration order (for tools that score with all of them).
const std::vector<MetricKind>& all_metric_kinds();
// The baseline a kind dispatches to; nullopt for the noise-aware kinds.
std::optional<BaselineKind> baseline_kind_of(MetricKind kind);

// Noise estimator names: "masked", "pca" ("whole-image" for NoiseMethod::WholeImage,
// which the metric does not accept).  from_string knows the metric's two only.
const char* to_string(NoiseMethod method);
std::optional<NoiseMethod> noise_method_from_string(const std::string& name);

// Which implementation computes the terms.  Default: this project's rules
// (interior pixels only, population std of the cells, exact percentile; see
// docs/algorithm.md).  Matlab: the authors' Metric_Our.m exactly, borders
// included (src/metric/matlab_reference.hpp); scalar, for reproducing the
// paper's numbers.  Matlab takes the noise-aware kinds without baselines and
// the masked estimator only.
enum class MetricReference { Default, Matlab };
const char* to_string(MetricReference reference);  // "default", "matlab"
std::optional<MetricReference> metric_reference_from_string(const std::string& name);

// Defaults are the paper's (Sec. IV).
struct MetricParams {
  MetricKind kind = MetricKind::NoiseAware;
  double gamma = 0.06;      // gradient activation threshold, normalised gradient units
  double lambda = 1e3;      // mapping steepness
  int grid_rows = 10;       // N_C = grid_rows * grid_cols
  int grid_cols = 10;
  double percentile = 0.1;  // p: homogeneous pixels have gradient <= p-th percentile
  int tau_low = 15;         // unsaturated band, inclusive, 8-bit code values
  int tau_high = 235;
  double k_gradient = 2.0;  // K_g
  double k_entropy = 0.125; // K_e = 1/8, so L_entropy is in [0, 1]
  double alpha = 0.4;
  double beta = 0.4;
  // Cap on E(G)/s(G) (not in the paper): a perfectly uniform gradient field has
  // s(G) = 0; the ratio is clamped here and the frame flagged invalid.
  double gradient_ratio_cap = 100.0;
  // Fall back to whole-image Immerkaer when N_S < H*W*this (authors' MATLAB).
  double min_noise_fraction = 1e-4;
  // ... or when N_S < this many pixels (not in the paper; see docs/algorithm.md).
  int min_noise_samples = 64;
  // NoiseAwareRobust only: Sobel magnitude of white noise is Rayleigh with scale
  // sqrt(12) sigma; z = sqrt(2 ln 1e6) keeps 1 in 10^6 Gaussian noise pixels above
  // gamma_eff.  The margin over 1 in 1000 (z 3.72) covers what the issue-9 study
  // measured: behind a power-law response with a residual black the masked estimate
  // reads 0.75x the true rms and the noise has a heavy upper tail (docs/algorithm.md).
  double robust_noise_z = 5.256521769756932;
  // Estimator of sigma_noise: Masked (the paper, eq. 6-8) or Pca (patch PCA,
  // not in the paper: docs/algorithm.md, "Alternative noise estimator").
  // WholeImage is not accepted here.
  NoiseMethod noise_method = NoiseMethod::Masked;
  MetricReference reference = MetricReference::Default;
  // Parameters of the baseline kinds (Mean, Shim2014, Zhang2017, Kim2018).
  BaselineParams baseline;

  // Empty string when valid, else what is wrong.
  std::string validate() const;
};

struct MetricResult {
  double gradient = 0.0;  // L_gradient = K_g * E(G)/s(G), dimensionless
  double entropy = 0.0;   // L_entropy = K_e * H, in [0, 1] with the default K_e
  double noise = 0.0;     // sigma_noise, 8-bit code values
  double score = 0.0;     // per MetricParams::kind
  double mean = 0.0;      // mean intensity of the analysed plane(s), 0..255
  double low_clip_fraction = 0.0;   // fraction of pixels below tau_low
  double high_clip_fraction = 0.0;  // fraction of pixels above tau_high
  std::uint64_t noise_samples = 0;  // N_S, pixels used by the noise estimate (Pca: patches)
  bool noise_fallback = false;      // too few masked pixels (Pca: not valid): whole-image Immerkaer used
  // False when the frame carries no usable information (smaller than 3x3, flat,
  // no gradient above gamma, ...).  Every field is still finite.
  bool valid = false;
};

// Holds the scratch buffers so per-frame evaluation does not allocate once
// warmed up.  Not thread-safe: one instance per thread.
class QualityMetric {
 public:
  explicit QualityMetric(const MetricParams& params = {});

  void set_params(const MetricParams& params);
  const MetricParams& params() const { return params_; }

  // Single 8-bit plane (GRAY8, or the Y plane of a YUV frame).
  MetricResult evaluate(const ImageView& luma);

  // Colour: gradient and entropy on the BT.601 luma of (r, g, b), noise
  // estimated on each channel with its own mask and averaged (paper, Sec. III-C).
  MetricResult evaluate_rgb(const ImageView& r, const ImageView& g, const ImageView& b);

  // Single terms on one plane, for benchmarks and callers that need only one:
  // L_gradient (eq. 1-3) and L_entropy (eq. 4).
  double gradient_term(const ImageView& luma);
  double entropy_term(const ImageView& luma);

  // Grid cell means G_j of the last evaluation (row-major, grid_rows_used() x
  // grid_cols_used(); the grid shrinks to the interior size for tiny frames).
  const std::vector<double>& cell_means() const { return cell_means_; }
  int grid_rows_used() const { return used_rows_; }
  int grid_cols_used() const { return used_cols_; }

  // The fixed-point LUT value of g~ for a squared Sobel magnitude m2 = gx^2+gy^2
  // (0 <= m2 <= 2*1020^2), as used per pixel; for tests of the LUT error.
  double mapped_gradient_lut(std::uint32_t m2) const;

  // Score reported for a frame without gradient information (flat, blank,
  // smaller than 3x3): strictly below the lowest score a valid frame can get.
  double invalid_score() const;

  // NoiseAwareRobust: a frame whose gradients all lie below the noise threshold
  // (but not below gamma) scores its eq. 9 score minus this offset, i.e. below
  // every frame with gradient above the noise and above invalid_score(); such
  // frames are ranked among themselves as the paper ranks them.  Flagged invalid.
  double below_noise_offset() const;

 private:
  void build_lut();
  void scan_luma(const ImageView& luma, bool want_key_hist, MetricResult& out,
                 bool want_gradient = true, bool want_intensity = true);
  void setup_grid(int iw, int ih);
  void finish_intensity(const ImageView& luma, MetricResult& out) const;
  void finish_gradient(MetricResult& out);
  void finish_score(MetricResult& out) const;
  // NoiseAwareRobust: rescan the gradient with gamma raised to the noise level.
  void apply_noise_gamma(const ImageView& luma, MetricResult& out);
  void build_robust_lut(double gamma);
  // MetricReference::Matlab: every term from matlab_reference on `gray`, the
  // noise averaged over `noise_planes` (MATLAB: plain mean of the channels).
  MetricResult evaluate_matlab(const ImageView& gray, const ImageView* const* noise_planes,
                               int plane_count);

  MetricParams params_;
  std::vector<std::uint16_t> lut_;        // g~ * 65535 per Sobel key
  std::vector<std::uint16_t> robust_lut_; // same for the last gamma_eff (NoiseAwareRobust)
  double robust_lut_gamma_ = -1.0;
  std::uint32_t lut_zero_below_ = 0;         // first non-zero entry of lut_
  std::uint32_t robust_lut_zero_below_ = 0;  // ... of robust_lut_
  bool gradient_informative_ = false;  // last frame: E(G) > 0 (whatever K_g scales it by)
  bool below_noise_ = false;       // last frame: no gradient above gamma_eff, some above gamma
  double paper_gradient_ = 0.0;    // its L_gradient with the paper's gamma
  detail::KeyBracket bracket_;              // pass-1 counts around the noise percentile
  bool use_bracket_ = false;                // else key_hist_ holds the full histogram
  std::vector<std::uint32_t> key_hist_;     // full key histogram, only when needed
  std::vector<std::uint32_t> intensity_hist_;
  std::vector<std::uint64_t> cell_sums_;
  std::vector<int> row_bounds_, col_bounds_;
  std::vector<double> cell_means_;
  std::vector<std::uint8_t> luma_buf_;
  std::vector<std::uint8_t> rgb_planes_[3];
  int used_rows_ = 0, used_cols_ = 0;
  detail::Scratch scratch_;
  NoiseEstimator noise_;
  // Baseline kinds: score and valid from evaluate_baseline() on `luma`.
  void apply_baseline(const ImageView& luma, MetricResult& out);
  // Scratch of the baseline kinds; a copy of the metric gets its own (fresh) one.
  struct BaselineSlot {
    BaselineSlot() = default;
    BaselineSlot(const BaselineSlot&) {}
    BaselineSlot& operator=(const BaselineSlot&) { return *this; }
    std::unique_ptr<BaselineScratch> scratch;
  };
  BaselineSlot baseline_;
};

// Exact double-precision mapping of eq. 1 for a normalised magnitude g in [0,1].
double map_gradient_exact(double g, double gamma, double lambda);

// Largest possible sigma_noise: sqrt(pi/2)/6 * 16 * 255.
constexpr double kMaxNoiseSigma = kImmerkaerScale * 16.0 * 255.0;
// Largest 8-bit Sobel magnitude, 4 * 255 * sqrt(2).
constexpr double kMaxSobelMagnitude = 1442.497833620557;

// NoiseAwareRobust's threshold for a noise level sigma (8-bit code values):
// max(gamma, z * sqrt(12) * sigma / kMaxSobelMagnitude), the magnitude rounded up
// to a multiple of 4 units so the LUT is rebuilt only when it moves by >= 4 units;
// capped at 0.95.
double noise_gamma(const MetricParams& params, double sigma);

}  // namespace nae
