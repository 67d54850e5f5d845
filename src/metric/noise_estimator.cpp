#include "metric/noise_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "image/image_ops.hpp"

namespace nae {

namespace {

// Nearest rank ceil(p * total), at least 1 (ties included).
std::uint64_t percentile_rank(double percentile, std::uint64_t total) {
  const double want = std::ceil(std::clamp(percentile, 0.0, 1.0) * static_cast<double>(total));
  return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(want));
}

// Smallest bin whose cumulative count reaches `rank`; `bins` if none does.
std::uint32_t bin_at_rank(const std::uint32_t* hist, std::uint32_t bins, std::uint64_t rank) {
  std::uint64_t cum = 0;
  for (std::uint32_t k = 0; k < bins; ++k) {
    cum += hist[k];
    if (cum >= rank) return k;
  }
  return bins;
}

// Half-width of the bracket, as a fraction of pixels either side of p.  A fraction
// from n independent draws has sd sqrt(p(1-p)/n) <= 0.5/sqrt(n); sampled rows are
// not independent draws, so 6+ of those plus 0.4 % for rows unlike the sampled
// ones.  Every percent of width bins about 1 % of the pixels one by one.
double bracket_half_width(std::uint64_t samples) {
  return 0.004 + 3.0 / std::sqrt(static_cast<double>(samples));
}

}  // namespace

std::uint32_t NoiseEstimator::percentile_threshold_m2(const std::uint32_t* key_hist,
                                                      std::uint64_t total, double percentile) {
  if (total == 0) return 0;
  const std::uint32_t k = bin_at_rank(key_hist, detail::kKeyCount, percentile_rank(percentile, total));
  return k < detail::kKeyCount ? detail::key_last_m2(k) : detail::kMaxM2;
}

NoiseEstimate NoiseEstimator::whole_image(const ImageView& plane) {
  NoiseEstimate e;
  if (!plane.valid() || plane.width < 3 || plane.height < 3) return e;
  const detail::NoiseSums s = detail::scan_noise(plane, detail::kMaxM2, 0, 255, scratch_);
  e.valid = true;
  e.samples = s.count;
  e.threshold_m2 = detail::kMaxM2;
  e.sigma = s.count ? kImmerkaerScale * static_cast<double>(s.sum_abs) / static_cast<double>(s.count)
                    : 0.0;
  e.passes = 1;
  return e;
}

NoiseEstimate NoiseEstimator::pca(const ImageView& plane) {
  PcaNoiseParams pp;
  pp.tau_low = params_.tau_low;
  pp.tau_high = params_.tau_high;
  const PcaNoiseResult r = estimate_noise_pca(plane, pp, pca_scratch_);
  if (!r.valid || !std::isfinite(r.sigma)) {
    // Same contract as the masked method: whole-image Immerkaer, flagged.
    NoiseEstimate e = whole_image(plane);
    e.fallback = true;
    e.passes += 1;
    return e;
  }
  NoiseEstimate e;
  e.valid = true;
  e.sigma = r.sigma;
  e.samples = r.patches;
  e.threshold_m2 = 0;
  e.passes = 1;
  return e;
}

NoiseEstimate NoiseEstimator::finish_masked(const ImageView& plane, std::uint32_t threshold_m2,
                                            const detail::NoiseSums& s, int passes) {
  const double min_samples = std::max(static_cast<double>(plane.pixel_count()) * params_.min_sample_fraction,
                                      static_cast<double>(params_.min_samples));
  NoiseEstimate e;
  if (s.count == 0 || static_cast<double>(s.count) < min_samples) {
    e = whole_image(plane);
    e.fallback = true;
    e.passes = passes + 1;
    return e;
  }
  e.valid = true;
  e.samples = s.count;
  e.threshold_m2 = threshold_m2;
  e.sigma = kImmerkaerScale * static_cast<double>(s.sum_abs) / static_cast<double>(s.count);
  e.passes = passes;
  return e;
}

NoiseEstimate NoiseEstimator::estimate_with_key_histogram(const ImageView& plane,
                                                          const std::uint32_t* key_hist) {
  if (!plane.valid() || plane.width < 3 || plane.height < 3) return {};
  const std::uint64_t interior =
      static_cast<std::uint64_t>(plane.width - 2) * static_cast<std::uint64_t>(plane.height - 2);
  const std::uint32_t thr = percentile_threshold_m2(key_hist, interior, params_.percentile);
  const detail::NoiseSums s =
      detail::scan_noise(plane, thr, params_.tau_low, params_.tau_high, scratch_);
  return finish_masked(plane, thr, s, 1);
}

NoiseEstimate NoiseEstimator::exact_masked(const ImageView& plane) {
  key_hist_.assign(detail::kKeyCount, 0u);
  detail::GradientScan spec;
  spec.key_hist = key_hist_.data();
  detail::scan_gradient(plane, spec, scratch_);
  return estimate_with_key_histogram(plane, key_hist_.data());
}

bool NoiseEstimator::bracket_percentile(const std::uint32_t* sample, std::uint64_t total,
                                        detail::KeyBracket& bracket) const {
  if (!sample || total == 0) return false;
  const double p = std::clamp(params_.percentile, 0.0, 1.0);
  const double half = bracket_half_width(total);
  const double n = static_cast<double>(total);
  const double r_lo = std::floor((p - half) * n);
  const double r_hi = std::max(1.0, std::min(n, std::ceil((p + half) * n)));
  const std::uint32_t bin_hi = bin_at_rank(sample, detail::kSampleBins, static_cast<std::uint64_t>(r_hi));
  if (bin_hi >= detail::kSampleOverflowBin) return false;
  const std::uint32_t bin_lo =
      r_lo >= 1.0 ? bin_at_rank(sample, detail::kSampleBins, static_cast<std::uint64_t>(r_lo)) : 0;
  // The pass may also sum |I * M| (AVX2/AVX-512), so that no noise pass is needed.
  bracket.want_sums = true;
  bracket.tau_low = params_.tau_low;
  bracket.tau_high = params_.tau_high;
  bracket.reset(detail::sample_bin_first_key(bin_lo), detail::sample_bin_last_key(bin_hi));
  return true;
}

bool NoiseEstimator::sample_bracket(const ImageView& plane, detail::KeyBracket& bracket) {
  if (!plane.valid() || plane.width < 3 || plane.height < 3) return false;
  const int iw = plane.width - 2;
  const int ih = plane.height - 2;
  const int step = key_sample_row_step(iw, ih);
  sample_hist_.assign(detail::kSampleBins, 0u);
  detail::GradientScan spec;
  spec.key_sample = sample_hist_.data();
  spec.key_sample_row_step = step;
  detail::scan_gradient(plane, spec, scratch_);
  const std::uint64_t total =
      static_cast<std::uint64_t>(iw) * static_cast<std::uint64_t>(detail::sampled_rows(ih, step));
  return bracket_percentile(sample_hist_.data(), total, bracket);
}

NoiseEstimate NoiseEstimator::estimate_with_bracket(const ImageView& plane,
                                                    const detail::KeyBracket& bracket) {
  if (!plane.valid() || plane.width < 3 || plane.height < 3) return {};
  const std::uint64_t interior =
      static_cast<std::uint64_t>(plane.width - 2) * static_cast<std::uint64_t>(plane.height - 2);
  const std::uint64_t rank = percentile_rank(params_.percentile, interior);
  std::uint64_t cum = bracket.below + bracket.at_lo;
  std::uint32_t thr = bracket.lo;
  const bool sums = bracket.has_sums;
  detail::NoiseSums s = bracket.at_or_below;
  bool found = bracket.below < rank && cum >= rank;
  for (std::size_t i = 0; !found && bracket.below < rank && i < bracket.bins.size(); ++i) {
    cum += bracket.bins[i];
    if (sums) {
      s.count += bracket.bin_unsat[i];
      s.sum_abs += bracket.bin_sums[i];
    }
    if (cum >= rank) {
      thr = bracket.lo + 1 + static_cast<std::uint32_t>(i);
      found = true;
    }
  }
  if (!found) {
    NoiseEstimate e = exact_masked(plane);
    e.passes += 1;
    return e;
  }
  if (sums) return finish_masked(plane, thr, s, 0);  // summed in the gradient pass
  s = detail::scan_noise(plane, thr, params_.tau_low, params_.tau_high, scratch_);
  return finish_masked(plane, thr, s, 1);
}

NoiseEstimate NoiseEstimator::estimate(const ImageView& in, NoiseMethod method) {
  if (!in.valid() || in.width < 3 || in.height < 3) return {};
  // Strided planes (one channel of packed RGB) are gathered once, not per pass.
  const ImageView plane = in.packed() ? in : pack_copy(in, packed_);
  if (method == NoiseMethod::WholeImage) return whole_image(plane);
  if (method == NoiseMethod::Pca) return pca(plane);
  if (!sample_bracket(plane, bracket_)) return exact_masked(plane);
  detail::GradientScan spec;
  spec.bracket = &bracket_;
  detail::scan_gradient(plane, spec, scratch_);
  return estimate_with_bracket(plane, bracket_);
}

}  // namespace nae
