// Checks shared by the fuzz targets: every output field finite, else abort with
// the field's name (libFuzzer then saves the input as a crash artifact).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "metric/baseline_metrics.hpp"
#include "metric/quality_metric.hpp"

namespace nae::fuzz {

inline void require(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz check failed: %s\n", what);
  std::abort();
}

inline void require_finite(double v, const char* field) {
  if (std::isfinite(v)) return;
  std::fprintf(stderr, "non-finite output field %s = %g\n", field, v);
  std::abort();
}

inline void check_result(const MetricResult& r) {
  require_finite(r.gradient, "MetricResult::gradient");
  require_finite(r.entropy, "MetricResult::entropy");
  require_finite(r.noise, "MetricResult::noise");
  require_finite(r.score, "MetricResult::score");
  require_finite(r.mean, "MetricResult::mean");
  require_finite(r.low_clip_fraction, "MetricResult::low_clip_fraction");
  require_finite(r.high_clip_fraction, "MetricResult::high_clip_fraction");
  require(r.mean >= 0.0 && r.mean <= 255.0, "MetricResult::mean in [0, 255]");
  require(r.noise >= 0.0 && r.noise <= kMaxNoiseSigma, "MetricResult::noise in [0, max]");
  require(r.low_clip_fraction >= 0.0 && r.low_clip_fraction <= 1.0, "low_clip_fraction in [0, 1]");
  require(r.high_clip_fraction >= 0.0 && r.high_clip_fraction <= 1.0,
          "high_clip_fraction in [0, 1]");
}

inline void check_baseline(const BaselineResult& r) {
  require_finite(r.score, "BaselineResult::score");
  require_finite(r.mean, "BaselineResult::mean");
  require_finite(r.highlight_mean, "BaselineResult::highlight_mean");
  require_finite(r.mean_gradient, "BaselineResult::mean_gradient");
  require_finite(r.gradient_sum, "BaselineResult::gradient_sum");
  require_finite(r.saturated_fraction, "BaselineResult::saturated_fraction");
  require_finite(r.active_fraction, "BaselineResult::active_fraction");
}

}  // namespace nae::fuzz
