#include "metric/quality_metric.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "image/image_ops.hpp"
#include "metric/matlab_reference.hpp"

namespace nae {

const char* to_string(MetricKind kind) {
  switch (kind) {
    case MetricKind::NoiseAware: return "noise-aware";
    case MetricKind::GradientOnly: return "gradient";
    case MetricKind::EntropyOnly: return "entropy";
    case MetricKind::GradientEntropy: return "gradient-entropy";
    case MetricKind::NoiseAwareRobust: return "noise-aware-robust";
    case MetricKind::Mean: return "mean";
    case MetricKind::Shim2014: return "shim2014";
    case MetricKind::Zhang2017: return "zhang2017";
    case MetricKind::Kim2018: return "kim2018";
  }
  return "noise-aware";
}

const std::vector<MetricKind>& all_metric_kinds() {
  static const std::vector<MetricKind> kinds = {
      MetricKind::NoiseAware, MetricKind::GradientOnly, MetricKind::EntropyOnly,
      MetricKind::GradientEntropy, MetricKind::NoiseAwareRobust, MetricKind::Mean,
      MetricKind::Shim2014, MetricKind::Zhang2017, MetricKind::Kim2018};
  return kinds;
}

std::optional<BaselineKind> baseline_kind_of(MetricKind kind) {
  switch (kind) {
    case MetricKind::Mean: return BaselineKind::Mean;
    case MetricKind::Shim2014: return BaselineKind::Shim2014;
    case MetricKind::Zhang2017: return BaselineKind::Zhang2017;
    case MetricKind::Kim2018: return BaselineKind::Kim2018;
    default: return std::nullopt;
  }
}

std::optional<MetricKind> metric_kind_from_string(const std::string& name) {
  for (MetricKind k : all_metric_kinds())
    if (name == to_string(k)) return k;
  if (name == "shim") return MetricKind::Shim2014;
  if (name == "zhang") return MetricKind::Zhang2017;
  if (name == "kim") return MetricKind::Kim2018;
  if (name == "noiseaware" || name == "noise_aware" || name == "shin") return MetricKind::NoiseAware;
  if (name == "gradient_entropy") return MetricKind::GradientEntropy;
  if (name == "noise_aware_robust") return MetricKind::NoiseAwareRobust;
  return std::nullopt;
}

const char* to_string(NoiseMethod method) {
  switch (method) {
    case NoiseMethod::Masked: return "masked";
    case NoiseMethod::WholeImage: return "whole-image";
    case NoiseMethod::Pca: return "pca";
  }
  return "masked";
}

std::optional<NoiseMethod> noise_method_from_string(const std::string& name) {
  if (name == "masked") return NoiseMethod::Masked;
  if (name == "pca") return NoiseMethod::Pca;
  return std::nullopt;
}

const char* to_string(MetricReference reference) {
  return reference == MetricReference::Matlab ? "matlab" : "default";
}

std::optional<MetricReference> metric_reference_from_string(const std::string& name) {
  if (name == "default") return MetricReference::Default;
  if (name == "matlab") return MetricReference::Matlab;
  return std::nullopt;
}

std::string MetricParams::validate() const {
  std::ostringstream err;
  auto finite = [](double v) { return std::isfinite(v); };
  if (!finite(gamma) || gamma < 0.0 || gamma >= 1.0) err << "gamma must be in [0,1); ";
  if (!finite(lambda) || lambda <= 0.0) err << "lambda must be > 0; ";
  if (grid_rows < 1 || grid_cols < 1 || grid_rows > 1024 || grid_cols > 1024)
    err << "grid must be 1..1024 cells per side; ";
  if (!finite(percentile) || percentile <= 0.0 || percentile > 1.0)
    err << "percentile must be in (0,1]; ";
  if (tau_low < 0 || tau_high > 255 || tau_low > tau_high)
    err << "need 0 <= tau_low <= tau_high <= 255; ";
  if (!finite(k_gradient) || k_gradient < 0.0) err << "k_gradient must be >= 0; ";
  if (!finite(k_entropy) || k_entropy < 0.0) err << "k_entropy must be >= 0; ";
  if (!finite(alpha) || alpha < 0.0 || alpha > 1.0) err << "alpha must be in [0,1]; ";
  if (!finite(beta) || beta < 0.0) err << "beta must be >= 0; ";
  if (!finite(gradient_ratio_cap) || gradient_ratio_cap <= 0.0)
    err << "gradient_ratio_cap must be > 0; ";
  if (!finite(min_noise_fraction) || min_noise_fraction < 0.0 || min_noise_fraction > 1.0)
    err << "min_noise_fraction must be in [0,1]; ";
  if (min_noise_samples < 0) err << "min_noise_samples must be >= 0; ";
  if (!finite(robust_noise_z) || robust_noise_z < 0.0 || robust_noise_z > 100.0)
    err << "robust_noise_z must be in [0,100]; ";
  if (noise_method != NoiseMethod::Masked && noise_method != NoiseMethod::Pca)
    err << "noise_method must be masked or pca; ";
  if (reference != MetricReference::Default && reference != MetricReference::Matlab)
    err << "reference must be default or matlab; ";
  if (reference == MetricReference::Matlab) {
    const bool noise_aware_kind = kind == MetricKind::NoiseAware || kind == MetricKind::GradientOnly ||
                                  kind == MetricKind::EntropyOnly || kind == MetricKind::GradientEntropy;
    if (!noise_aware_kind)
      err << "reference=matlab takes noise-aware, gradient, entropy or gradient-entropy only; ";
    if (noise_method != NoiseMethod::Masked) err << "reference=matlab takes noise_method=masked only; ";
  }
  const std::string baseline_err = baseline.validate();
  if (!baseline_err.empty()) err << "baseline: " << baseline_err << "; ";
  std::string s = err.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

double map_gradient_exact(double g, double gamma, double lambda) {
  if (g < gamma) return 0.0;
  return std::log(lambda * (g - gamma) + 1.0) / std::log(lambda * (1.0 - gamma) + 1.0);
}

double noise_gamma(const MetricParams& params, double sigma) {
  if (!std::isfinite(sigma) || sigma <= 0.0) return params.gamma;
  // |(gx, gy)| of i.i.d. noise: gx and gy each sum six pixels with weights
  // +-1, +-2, +-1 (variance 12 sigma^2) and are uncorrelated, so the magnitude is
  // Rayleigh with scale sqrt(12) sigma; P(|g| > z * scale) = exp(-z^2 / 2).
  // Rounded up to a multiple of 4 magnitude units (0.0028 in g) so that frames of
  // nearly equal sigma share one LUT (a rebuild costs ~0.7 ms).
  const double magnitude = 4.0 * std::ceil(params.robust_noise_z * std::sqrt(12.0) * sigma / 4.0);
  // Stay below 1 so eq. 1's normaliser ln(lambda (1 - gamma) + 1) stays positive.
  const double g = std::min(magnitude / kMaxSobelMagnitude, 0.95);
  return std::max(params.gamma, g);
}

namespace {

// g~ * 65535 per key for threshold gamma: evaluated at the key's m2 (exact keys) or
// its bucket midpoint (64-wide buckets above m2 = 32768); the gamma cut is exact on
// m2 when the threshold falls in the exact range (gamma < 0.1255).
// Returns the first key whose entry is not 0 (kKeyCount if none).
std::uint32_t fill_lut(std::vector<std::uint16_t>& lut, double gamma, double lambda) {
  lut.assign(detail::kKeyCount, 0);
  const double cut = gamma * kMaxSobelMagnitude;
  for (std::uint32_t k = 0; k < detail::kKeyCount; ++k) {
    const std::uint32_t lo = detail::key_first_m2(k);
    const std::uint32_t hi = detail::key_last_m2(k);
    const double m2 = 0.5 * (static_cast<double>(lo) + static_cast<double>(hi));
    const double mag = std::sqrt(m2);
    const double v =
        (mag < cut) ? 0.0 : map_gradient_exact(mag / kMaxSobelMagnitude, gamma, lambda);
    lut[k] = static_cast<std::uint16_t>(std::lround(std::clamp(v, 0.0, 1.0) * detail::kLutScale));
  }
  std::uint32_t first = 0;
  while (first < detail::kKeyCount && lut[first] == 0) ++first;
  return first;
}

}  // namespace

QualityMetric::QualityMetric(const MetricParams& params) { set_params(params); }

void QualityMetric::set_params(const MetricParams& params) {
  // Invalid parameters keep the previous (or default) set; callers check validate().
  if (params.validate().empty()) params_ = params;
  NoiseParams np;
  np.percentile = params_.percentile;
  np.tau_low = params_.tau_low;
  np.tau_high = params_.tau_high;
  np.min_sample_fraction = params_.min_noise_fraction;
  np.min_samples = static_cast<std::uint32_t>(params_.min_noise_samples);
  noise_.set_params(np);
  build_lut();
}

void QualityMetric::build_lut() {
  lut_zero_below_ = fill_lut(lut_, params_.gamma, params_.lambda);
  robust_lut_gamma_ = -1.0;  // params changed: the robust LUT is stale
}

void QualityMetric::build_robust_lut(double gamma) {
  if (gamma == robust_lut_gamma_) return;  // quantised gamma: video frames reuse it
  robust_lut_zero_below_ = fill_lut(robust_lut_, gamma, params_.lambda);
  robust_lut_gamma_ = gamma;
}

void QualityMetric::apply_noise_gamma(const ImageView& luma, MetricResult& out) {
  if (params_.kind != MetricKind::NoiseAwareRobust) return;
  const double gamma = noise_gamma(params_, out.noise);
  if (gamma <= params_.gamma) return;  // low noise: identical to eq. 1
  const double paper_gradient = out.gradient;
  const bool paper_informative = gradient_informative_;
  build_robust_lut(gamma);
  // Cell sums only; the key and intensity histograms of pass 1 stay as they are.
  cell_sums_.assign(cell_sums_.size(), 0);
  detail::GradientScan spec;
  spec.lut = robust_lut_.data();
  spec.lut_zero_below = robust_lut_zero_below_;
  spec.row_bounds = row_bounds_.data();
  spec.col_bounds = col_bounds_.data();
  spec.grid_rows = used_rows_;
  spec.grid_cols = used_cols_;
  spec.cell_sums = cell_sums_.empty() ? nullptr : cell_sums_.data();
  detail::scan_gradient(luma, spec, scratch_);
  finish_gradient(out);
  if (!gradient_informative_ && paper_informative) {
    below_noise_ = true;
    paper_gradient_ = paper_gradient;
  }
}

double QualityMetric::mapped_gradient_lut(std::uint32_t m2) const {
  return lut_[detail::key_of(std::min(m2, detail::kMaxM2))] / detail::kLutScale;
}

double QualityMetric::invalid_score() const {
  if (const auto b = baseline_kind_of(params_.kind)) return baseline_invalid_score(*b, params_.baseline);
  double lowest_valid = 0.0;
  if (params_.kind == MetricKind::NoiseAware) lowest_valid = -params_.beta * kMaxNoiseSigma;
  if (params_.kind == MetricKind::NoiseAwareRobust)
    lowest_valid = -params_.beta * kMaxNoiseSigma - below_noise_offset();
  return lowest_valid - 1.0;
}

double QualityMetric::below_noise_offset() const {
  // Width of the range of eq. 9 scores: L_gradient <= K_g * cap, L_entropy <= 8 K_e
  // (8 bits), sigma in [0, kMaxNoiseSigma]; plus 1 to separate the bands.
  const double a = params_.alpha;
  return a * params_.k_gradient * params_.gradient_ratio_cap + (1.0 - a) * 8.0 * params_.k_entropy +
         params_.beta * kMaxNoiseSigma + 1.0;
}

void QualityMetric::setup_grid(int iw, int ih) {
  used_rows_ = (ih > 0) ? std::min(params_.grid_rows, ih) : 0;
  used_cols_ = (iw > 0) ? std::min(params_.grid_cols, iw) : 0;
  row_bounds_.resize(static_cast<std::size_t>(used_rows_) + 1);
  col_bounds_.resize(static_cast<std::size_t>(used_cols_) + 1);
  // Proportional bounds r_i = floor(IH * i / rows): every interior pixel is in a cell.
  for (int i = 0; i <= used_rows_; ++i)
    row_bounds_[static_cast<std::size_t>(i)] =
        static_cast<int>(static_cast<std::int64_t>(ih) * i / std::max(used_rows_, 1));
  for (int j = 0; j <= used_cols_; ++j)
    col_bounds_[static_cast<std::size_t>(j)] =
        static_cast<int>(static_cast<std::int64_t>(iw) * j / std::max(used_cols_, 1));
  cell_sums_.assign(static_cast<std::size_t>(used_rows_) * static_cast<std::size_t>(used_cols_), 0);
}

void QualityMetric::scan_luma(const ImageView& luma, bool want_key_hist, MetricResult& out,
                              bool want_gradient, bool want_intensity) {
  below_noise_ = false;
  setup_grid(want_gradient ? luma.width - 2 : 0, want_gradient ? luma.height - 2 : 0);
  if (want_intensity) intensity_hist_.assign(256, 0);
  // The noise percentile: a sampled key histogram brackets it and pass 1
  // counts the bracket (or, rarely, builds the full histogram).
  use_bracket_ = false;
  if (want_key_hist) {
    use_bracket_ = noise_.sample_bracket(luma, bracket_);
    if (!use_bracket_) key_hist_.assign(detail::kKeyCount, 0);
  }

  detail::GradientScan spec;
  spec.lut = lut_.data();
  spec.lut_zero_below = lut_zero_below_;
  spec.row_bounds = row_bounds_.data();
  spec.col_bounds = col_bounds_.data();
  spec.grid_rows = used_rows_;
  spec.grid_cols = used_cols_;
  spec.cell_sums = cell_sums_.empty() ? nullptr : cell_sums_.data();
  spec.key_hist = (want_key_hist && !use_bracket_) ? key_hist_.data() : nullptr;
  spec.bracket = use_bracket_ ? &bracket_ : nullptr;
  spec.intensity_hist = want_intensity ? intensity_hist_.data() : nullptr;
  detail::scan_gradient(luma, spec, scratch_);
  if (want_intensity) finish_intensity(luma, out);
  finish_gradient(out);
}

void QualityMetric::finish_intensity(const ImageView& luma, MetricResult& out) const {
  // Entropy (eq. 5), mean and clipped fractions from the 256-bin histogram.
  const double n = static_cast<double>(luma.pixel_count());
  double entropy_bits = 0.0;
  double sum = 0.0;
  std::uint64_t low = 0;
  std::uint64_t high = 0;
  for (int k = 0; k < 256; ++k) {
    const std::uint32_t c = intensity_hist_[static_cast<std::size_t>(k)];
    if (c == 0) continue;
    const double p = static_cast<double>(c) / n;
    entropy_bits -= p * std::log2(p);
    sum += static_cast<double>(k) * static_cast<double>(c);
    if (k < params_.tau_low) low += c;
    if (k > params_.tau_high) high += c;
  }
  out.entropy = params_.k_entropy * std::max(0.0, entropy_bits);
  out.mean = sum / n;
  out.low_clip_fraction = static_cast<double>(low) / n;
  out.high_clip_fraction = static_cast<double>(high) / n;
}

double QualityMetric::gradient_term(const ImageView& luma) {
  MetricResult out;
  if (!luma.valid()) return 0.0;
  scan_luma(luma, false, out, true, false);
  return out.gradient;
}

double QualityMetric::entropy_term(const ImageView& luma) {
  MetricResult out;
  if (!luma.valid()) return 0.0;
  scan_luma(luma, false, out, false, true);
  return out.entropy;
}

void QualityMetric::finish_gradient(MetricResult& out) {
  const std::size_t cells = cell_sums_.size();
  cell_means_.assign(cells, 0.0);
  out.gradient = 0.0;
  out.valid = false;
  gradient_informative_ = false;
  if (cells == 0) return;
  double mean = 0.0;
  for (int i = 0; i < used_rows_; ++i) {
    const double rows = row_bounds_[static_cast<std::size_t>(i) + 1] - row_bounds_[static_cast<std::size_t>(i)];
    for (int j = 0; j < used_cols_; ++j) {
      const double cols = col_bounds_[static_cast<std::size_t>(j) + 1] - col_bounds_[static_cast<std::size_t>(j)];
      const std::size_t idx = static_cast<std::size_t>(i) * static_cast<std::size_t>(used_cols_) + static_cast<std::size_t>(j);
      cell_means_[idx] = static_cast<double>(cell_sums_[idx]) / (detail::kLutScale * rows * cols);
      mean += cell_means_[idx];
    }
  }
  mean /= static_cast<double>(cells);
  if (!(mean > 0.0)) return;  // no pixel above gamma: no gradient information
  gradient_informative_ = true;
  double var = 0.0;
  for (double g : cell_means_) var += (g - mean) * (g - mean);
  const double sd = std::sqrt(var / static_cast<double>(cells));  // population std
  const double cap = params_.gradient_ratio_cap;
  if (sd <= mean * 1e-12) {
    out.gradient = params_.k_gradient * cap;  // perfectly uniform: ratio undefined
    return;
  }
  out.gradient = params_.k_gradient * std::min(mean / sd, cap);
  out.valid = true;
}

void QualityMetric::finish_score(MetricResult& out) const {
  const double a = params_.alpha;
  if (below_noise_) {
    out.score = a * paper_gradient_ + (1.0 - a) * out.entropy - params_.beta * out.noise -
                below_noise_offset();
    return;
  }
  // E(G) > 0 and frame >= 3x3; not out.gradient > 0, which K_g = 0 (allowed) zeroes.
  if (!gradient_informative_) {
    out.score = invalid_score();
    return;
  }
  switch (params_.kind) {
    case MetricKind::NoiseAware:
    case MetricKind::NoiseAwareRobust:
      out.score = a * out.gradient + (1.0 - a) * out.entropy - params_.beta * out.noise;
      break;
    case MetricKind::GradientOnly: out.score = out.gradient; break;
    case MetricKind::EntropyOnly: out.score = out.entropy; break;
    case MetricKind::GradientEntropy: out.score = a * out.gradient + (1.0 - a) * out.entropy; break;
    case MetricKind::Mean:
    case MetricKind::Shim2014:
    case MetricKind::Zhang2017:
    case MetricKind::Kim2018: break;  // apply_baseline() sets the score
  }
}

void QualityMetric::apply_baseline(const ImageView& luma, MetricResult& out) {
  const auto kind = baseline_kind_of(params_.kind);
  if (!kind) return;
  if (!baseline_.scratch) baseline_.scratch = std::make_unique<BaselineScratch>();
  const BaselineResult b = evaluate_baseline(*kind, luma, params_.baseline, *baseline_.scratch);
  out.score = b.score;
  out.valid = b.valid;
}

MetricResult QualityMetric::evaluate(const ImageView& in) {
  MetricResult out;
  // A strided plane (YUY2 luma) is gathered once for both passes.
  const ImageView luma = (in.valid() && !in.packed()) ? pack_copy(in, luma_buf_) : in;
  if (!luma.valid()) {
    cell_means_.clear();
    used_rows_ = used_cols_ = 0;
    out.score = invalid_score();
    return out;
  }
  if (params_.reference == MetricReference::Matlab) {
    const ImageView* planes[1] = {&luma};
    return evaluate_matlab(luma, planes, 1);
  }
  const bool noise = luma.width >= 3 && luma.height >= 3;
  // Only the masked estimator needs the Sobel key sample and bracket of pass 1.
  const bool masked = params_.noise_method == NoiseMethod::Masked;
  scan_luma(luma, noise && masked, out);
  if (noise) {
    const NoiseEstimate e = !masked ? noise_.estimate(luma, params_.noise_method)
                            : use_bracket_ ? noise_.estimate_with_bracket(luma, bracket_)
                                           : noise_.estimate_with_key_histogram(luma, key_hist_.data());
    out.noise = e.sigma;
    out.noise_samples = e.samples;
    out.noise_fallback = e.fallback;
    apply_noise_gamma(luma, out);
  }
  finish_score(out);
  apply_baseline(luma, out);
  return out;
}

MetricResult QualityMetric::evaluate_rgb(const ImageView& r_in, const ImageView& g_in,
                                         const ImageView& b_in) {
  MetricResult out;
  // Strided channels (packed RGB) are split into planes once, in one pass, and
  // luma and the three noise estimates then read packed memory.
  ImageView planes[3] = {r_in, g_in, b_in};
  if (!(r_in.packed() && g_in.packed() && b_in.packed()))
    split_planes(r_in, g_in, b_in, rgb_planes_, planes);
  const ImageView &r = planes[0], &g = planes[1], &b = planes[2];
  if (params_.reference == MetricReference::Matlab) {
    const ImageView gray = matlab_reference::rgb2gray(r, g, b, luma_buf_);
    const ImageView* channels[3] = {&r, &g, &b};
    if (gray.valid()) return evaluate_matlab(gray, channels, 3);
  }
  const ImageView luma = luma_bt601(r, g, b, luma_buf_);
  if (!luma.valid()) {
    cell_means_.clear();
    used_rows_ = used_cols_ = 0;
    out.score = invalid_score();
    return out;
  }
  scan_luma(luma, false, out);
  if (luma.width >= 3 && luma.height >= 3) {
    double sigma = 0.0;
    for (const ImageView* ch : {&r, &g, &b}) {
      const NoiseEstimate e = noise_.estimate(*ch, params_.noise_method);
      sigma += e.sigma;
      out.noise_samples += e.samples;
      out.noise_fallback = out.noise_fallback || e.fallback;
    }
    out.noise = sigma / 3.0;
    // The channel mean overestimates the luma's noise (independent channels average
    // down to about 0.67 sigma in Y): the threshold errs on the safe side.
    apply_noise_gamma(luma, out);
  }
  finish_score(out);
  apply_baseline(luma, out);
  return out;
}

MetricResult QualityMetric::evaluate_matlab(const ImageView& gray, const ImageView* const* noise_planes,
                                            int plane_count) {
  MetricResult out;
  intensity_hist_.assign(256, 0);
  for (int y = 0; y < gray.height; ++y)
    for (int x = 0; x < gray.width; ++x) ++intensity_hist_[gray.at(x, y)];
  finish_intensity(gray, out);  // MATLAB's entropy(): 256-bin histogram, log2

  // One Sobel field per plane: a gray frame's noise plane is the gray plane itself.
  std::vector<std::int32_t> gray_m2;
  matlab_reference::sobel_m2(gray, gray_m2);
  const matlab_reference::GradientTerm g =
      matlab_reference::gradient(gray, gray_m2, params_, cell_means_);
  used_rows_ = std::min(params_.grid_rows, gray.height);
  used_cols_ = std::min(params_.grid_cols, gray.width);
  gradient_informative_ = g.informative;
  below_noise_ = false;
  const double cap = params_.gradient_ratio_cap;
  out.gradient = params_.k_gradient * (g.uniform ? cap : std::min(g.ratio, cap));
  if (!g.informative) out.gradient = 0.0;
  out.valid = g.informative && !g.uniform;

  double sigma = 0.0;
  for (int i = 0; i < plane_count; ++i) {
    const ImageView& plane = *noise_planes[i];
    const bool is_gray = plane.data == gray.data && plane.row_stride == gray.row_stride &&
                         plane.pixel_stride == gray.pixel_stride && plane.width == gray.width &&
                         plane.height == gray.height;
    const matlab_reference::NoiseTerm n = is_gray ? matlab_reference::noise(plane, gray_m2, params_)
                                                  : matlab_reference::noise(plane, params_);
    sigma += n.sigma;
    out.noise_samples += n.samples;
    out.noise_fallback = out.noise_fallback || n.fallback;
  }
  out.noise = plane_count > 0 ? sigma / plane_count : 0.0;
  finish_score(out);
  return out;
}

}  // namespace nae
