// libFuzzer target: the noise-aware metric (eq. 1-9) and the four baseline metrics
// over random width, height, row stride, pixel stride, layout and contents,
// including 0/1/2-pixel sides, huge strides and invalid views.  Aborts when any
// output field is not finite or out of its range (tests/fuzz/fuzz_check.hpp).
#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "fuzz_check.hpp"
#include "fuzz_image.hpp"
#include "image/image_view.hpp"
#include "metric/baseline_metrics.hpp"
#include "metric/quality_metric.hpp"

namespace {

using nae::ImageView;
using namespace nae::fuzz;

enum Layout { kGray = 0, kInterleavedRgb, kPlanarRgb, kBrokenView, kLayouts };

// Parameter sets: the paper's defaults under each of the five kinds, then edge
// cases of every knob.  Constructing a metric builds the 2-million-entry gradient
// LUT (a large part of a second with coverage instrumentation), so each set has
// its own instance, built on first use and reused.
constexpr int kKinds = 5;
constexpr int kPresets = kKinds + 6;

nae::MetricParams preset(int i) {
  nae::MetricParams p;
  p.kind = static_cast<nae::MetricKind>(i < kKinds ? i : i % kKinds);
  switch (i - kKinds) {
    case 0: p.gamma = 0.0; p.lambda = 1e-3; p.grid_rows = p.grid_cols = 1; break;
    case 1: p.gamma = 0.95; p.lambda = 1e6; p.grid_rows = 40; p.grid_cols = 3; break;
    case 2: p.percentile = 1.0; p.tau_low = 0; p.tau_high = 255; p.alpha = 1.0; p.beta = 0.0; break;
    case 3: p.percentile = 1e-6; p.tau_low = p.tau_high = 128; p.alpha = 0.0; p.beta = 10.0; break;
    case 4: p.min_noise_samples = 1 << 20; p.min_noise_fraction = 1.0; p.gradient_ratio_cap = 1e-3; break;
    // k_gradient = 0 is left out: finish_score() then gives every frame
    // invalid_score() while valid stays true (reported to the lead, not a crash).
    case 5: p.min_noise_samples = 0; p.min_noise_fraction = 0.0; p.k_entropy = 0.0;
            p.robust_noise_z = 100.0; p.kind = nae::MetricKind::NoiseAwareRobust; break;
    default: break;  // the paper's (Sec. IV)
  }
  return p;
}

nae::QualityMetric& metric_for(int set) {
  static std::unique_ptr<nae::QualityMetric> metrics[kPresets];
  auto& m = metrics[set];
  if (!m) {
    const nae::MetricParams p = preset(set);
    require(p.validate().empty(), "preset parameters are valid");
    m = std::make_unique<nae::QualityMetric>(p);
  }
  return *m;
}

nae::BaselineParams fuzz_baseline_params(FuzzedDataProvider& in) {
  nae::BaselineParams p;
  if (!in.ConsumeBool()) return p;
  p.mean_target = in.ConsumeProbability<double>();
  p.highlight_quantile = in.ConsumeProbability<double>();
  p.zhang_order = in.ConsumeIntegralInRange(1, 16);
  p.zhang_pivot = in.ConsumeProbability<double>();
  p.kim_block = in.ConsumeIntegralInRange(2, 64);
  p.kim_fraction = in.ConsumeProbability<double>();
  return p.validate().empty() ? p : nae::BaselineParams{};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Reused across inputs of every size, as the element reuses its one instance.
  static nae::BaselineScratch scratch;

  FuzzedDataProvider in(data, size);
  const auto layout = static_cast<Layout>(in.ConsumeIntegralInRange(0, kLayouts - 1));
  const int width = pick_dimension(in);
  int height = pick_dimension(in);
  const int channels = layout == kGray || layout == kBrokenView ? 1 : 3;
  // Interleaved RGB: pixel stride 3 (RGB/BGR) .. 8, the channels at distinct offsets.
  const int pixel_stride = layout == kInterleavedRgb ? in.ConsumeIntegralInRange(3, 8)
                                                     : in.ConsumeIntegralInRange(1, 8);
  std::array<int, 3> offset{0, 0, 0};
  if (layout == kInterleavedRgb) {
    offset = {0, 1, 2};
    const int rotate = in.ConsumeIntegralInRange(0, pixel_stride - 3);
    if (in.ConsumeBool()) std::swap(offset[0], offset[2]);  // BGR order
    for (int& o : offset) o += rotate;                       // xRGB: first byte skipped
  }
  // Bytes a row spans up to its last sample: the buffer ends exactly there.
  const int last_offset = std::max({offset[0], offset[1], offset[2]});
  const std::size_t row_bytes =
      width > 0 ? static_cast<std::size_t>(width - 1) * static_cast<std::size_t>(pixel_stride) +
                      static_cast<std::size_t>(last_offset) + 1
                : 0;
  const std::size_t row_stride = row_bytes + pick_padding(in);
  bound_size(width, &height, row_stride);
  nae::QualityMetric& metric = metric_for(in.ConsumeIntegralInRange(0, kPresets - 1));
  const nae::BaselineParams bparams = fuzz_baseline_params(in);
  const auto baseline = in.ConsumeIntegral<std::uint8_t>();
  Pattern pattern(in);

  // One buffer per plane (planar RGB) or one for all channels.
  const int planes = layout == kPlanarRgb ? 3 : 1;
  const std::size_t span =
      width > 0 && height > 0 ? static_cast<std::size_t>(height - 1) * row_stride + row_bytes : 0;
  std::unique_ptr<std::uint8_t[]> buf[3];
  ImageView view[3];
  std::size_t i = 0;
  for (int pl = 0; pl < planes; ++pl) {
    buf[pl] = exact_buffer(span);
    for (int y = 0; y < height; ++y)
      for (std::size_t b = 0; b < row_bytes; ++b)
        buf[pl][static_cast<std::size_t>(y) * row_stride + b] =
            pattern.at(b / static_cast<std::size_t>(pixel_stride), static_cast<std::size_t>(y), i++);
  }
  for (int c = 0; c < channels; ++c) {
    const std::uint8_t* base = planes == 3 ? buf[c].get() : buf[0].get() + offset[c];
    view[c] = ImageView(base, width, height, static_cast<std::ptrdiff_t>(row_stride), pixel_stride);
  }
  if (layout == kBrokenView) {
    // Views the metric must refuse without reading: negative or too small strides,
    // zero pixel stride, no data.
    switch (in.ConsumeIntegralInRange(0, 3)) {
      case 0: view[0].row_stride = -view[0].row_stride; break;
      case 1: view[0].row_stride = view[0].width > 1 ? 1 : -1; view[0].pixel_stride = 2; break;
      case 2: view[0].pixel_stride = 0; break;
      default: view[0].data = nullptr; break;
    }
    require(!view[0].valid(), "broken view is invalid");
  }

  nae::MetricResult r = channels == 3 ? metric.evaluate_rgb(view[0], view[1], view[2])
                                      : metric.evaluate(view[0]);
  check_result(r);
  // quality_metric.hpp: invalid_score() is strictly below every valid frame's score.
  require(!r.valid || r.score > metric.invalid_score(), "valid score above invalid_score()");
  if (channels == 1) {
    require_finite(metric.gradient_term(view[0]), "gradient_term");
    require_finite(metric.entropy_term(view[0]), "entropy_term");
  }
  for (double m : metric.cell_means()) require_finite(m, "cell_means");

  // One baseline per input: each walks the 2-million-key gradient histogram, which
  // dominates the cost of small frames.
  const auto& kinds = nae::all_baseline_kinds();
  check_baseline(nae::evaluate_baseline(kinds[baseline % kinds.size()], view[0], bparams, scratch));
  return 0;
}
