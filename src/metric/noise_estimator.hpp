// Noise level estimators on one 8-bit plane (paper Sec. III-C, eq. 6-8):
// Immerkaer's Laplacian-difference kernel restricted to unsaturated homogeneous
// pixels, or plain whole-image Immerkaer (the paper's baseline in Table III),
// or the patch-PCA estimator of pca_noise_estimator.hpp (not in the paper).
#pragma once

#include <cstdint>
#include <vector>

#include "image/image_view.hpp"
#include "metric/pca_noise_estimator.hpp"
#include "metric/plane_scan.hpp"

namespace nae {

enum class NoiseMethod {
  Masked,      // H*U masked Immerkaer (the paper), whole-image fallback if N_S too small
  WholeImage,  // Immerkaer over the whole interior
  // Patch PCA (Chen et al. 2015 + weak-texture refinement, estimate_noise_pca);
  // whole-image fallback when it is not valid (plane under 7x7, < 200 usable patches).
  Pca,
};

struct NoiseParams {
  double percentile = 0.1;  // p: homogeneous = Sobel magnitude <= p-th percentile (ties kept)
  int tau_low = 15;         // unsaturated band, inclusive
  int tau_high = 235;
  double min_sample_fraction = 1e-4;  // fall back to whole-image when N_S < H*W*this
  // ... or when N_S < this many pixels (not in the paper): a mean of |I*M| over
  // n pixels has a relative spread of about 0.76/sqrt(n), 53% at n = 2.
  std::uint32_t min_samples = 64;
};

struct NoiseEstimate {
  double sigma = 0.0;             // 8-bit code values
  std::uint64_t samples = 0;      // N_S (PCA: patches in the final covariance)
  bool fallback = false;          // masked or PCA method fell back to whole-image Immerkaer
  std::uint32_t threshold_m2 = 0; // percentile threshold on gx^2+gy^2 (masked method; PCA: 0)
  bool valid = false;             // false when the plane is smaller than 3x3
  // Noise passes run after the gradient pass: 0 when the sums came with it
  // (AVX2/AVX-512), 1 otherwise, 2 after a bracket miss; +1 for a whole-image fallback.
  int passes = 0;
                                  // (PCA: 1, 2 with the whole-image fallback)
};

// Rows of the sampled key histogram that brackets the percentile: one in 8 for
// frames of 64+ interior rows and 64 Ki+ interior pixels (135 rows, 259 k keys
// at 1080p), every row for smaller frames.
constexpr int kKeySampleRowStep = 8;
constexpr int key_sample_row_step(int interior_width, int interior_height) {
  return (interior_height >= 8 * kKeySampleRowStep &&
          static_cast<long long>(interior_width) * interior_height >= 65536)
             ? kKeySampleRowStep
             : 1;
}

// sqrt(pi/2) / 6: Immerkaer's normaliser (the paper's eq. 8 drops the 1/6).
constexpr double kImmerkaerScale = 0.20888568955258338;

class NoiseEstimator {
 public:
  explicit NoiseEstimator(const NoiseParams& params = {}) : params_(params) {}
  void set_params(const NoiseParams& params) { params_ = params; }
  const NoiseParams& params() const { return params_; }

  // Pca uses PcaNoiseParams defaults with tau_low/tau_high from NoiseParams.
  NoiseEstimate estimate(const ImageView& plane, NoiseMethod method = NoiseMethod::Masked);

  // Masked estimate when the caller already has the plane's Sobel key
  // histogram (detail::kKeyCount bins over the interior), as QualityMetric does.
  NoiseEstimate estimate_with_key_histogram(const ImageView& plane, const std::uint32_t* key_hist);

  // The percentile without a full key histogram: sample_bracket() runs the
  // sampled-row pass (detail::GradientScan::key_sample) and sets `bracket`
  // around the percentile, a gradient pass with that bracket counts the keys in
  // and below it, and estimate_with_bracket() reads the exact percentile off
  // those counts.  Returns false when the percentile may lie above
  // detail::kNoise16MaxThreshold: use a full histogram then.
  bool sample_bracket(const ImageView& plane, detail::KeyBracket& bracket);
  // Same result as estimate_with_key_histogram.  If the percentile fell outside
  // the bracket (rows unlike the sampled ones), the full histogram is built and
  // the estimate takes one more pass (NoiseEstimate::passes).
  NoiseEstimate estimate_with_bracket(const ImageView& plane, const detail::KeyBracket& bracket);

  // Threshold on m2 = gx^2+gy^2 for the p-th percentile of a key histogram
  // holding `total` samples: nearest rank ceil(p*total), ties included.
  static std::uint32_t percentile_threshold_m2(const std::uint32_t* key_hist, std::uint64_t total,
                                               double percentile);

 private:
  NoiseEstimate whole_image(const ImageView& plane);
  NoiseEstimate pca(const ImageView& plane);
  NoiseEstimate exact_masked(const ImageView& plane);
  bool bracket_percentile(const std::uint32_t* sample, std::uint64_t total,
                          detail::KeyBracket& bracket) const;
  NoiseEstimate finish_masked(const ImageView& plane, std::uint32_t threshold_m2,
                              const detail::NoiseSums& sums, int passes);
  NoiseParams params_;
  detail::Scratch scratch_;
  detail::KeyBracket bracket_;
  std::vector<std::uint32_t> key_hist_;     // exact (kKeyCount bins), built only when needed
  std::vector<std::uint32_t> sample_hist_;  // detail::kSampleBins
  std::vector<std::uint8_t> packed_;
  PcaNoiseScratch pca_scratch_;  // kept so video frames do not reallocate
};

}  // namespace nae
