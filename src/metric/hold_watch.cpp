// Scene-change watch for the hold state; see hold_watch.hpp.
#include "metric/hold_watch.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace nae {

int summary_step(int width, int height) {
  if (width <= 0 || height <= 0) return 1;
  const double pixels = static_cast<double>(width) * static_cast<double>(height);
  return std::max(1, static_cast<int>(std::floor(std::sqrt(pixels / kSummaryTargetSamples))));
}

namespace {

// Sums of one sampled row: values, |right neighbour - value|, and counts per bin
// in four interleaved sub-histograms (consecutive samples in the same bin would
// otherwise wait on each other's increment).
struct RowSums {
  std::uint64_t sum = 0, detail = 0, n = 0;
  std::uint32_t counts[4][kSummaryBins] = {};
};

void sample_row(const std::uint8_t* p, int origins, std::ptrdiff_t dx, std::ptrdiff_t px,
                bool neighbour, RowSums* s) {
  int i = 0;
  unsigned sum = 0, detail = 0;
  auto one = [&](const std::uint8_t* q, int lane) {
    const int v = *q;
    sum += static_cast<unsigned>(v);
    ++s->counts[lane][v >> 4];
    if (neighbour) detail += static_cast<unsigned>(std::abs(static_cast<int>(q[px]) - v));
  };
  for (; i + 4 <= origins; i += 4, p += 4 * dx) {
    one(p, 0);
    one(p + dx, 1);
    one(p + 2 * dx, 2);
    one(p + 3 * dx, 3);
  }
  for (; i < origins; ++i, p += dx) one(p, 0);
  s->sum += sum;
  s->detail += detail;
  s->n += static_cast<std::uint64_t>(origins);
}

}  // namespace

FrameSummary summarize(const ImageView& plane, int step) {
  FrameSummary out;
  if (!plane.valid() || step < 1) return out;
  // Sample origins leave room for the right neighbour of `detail`.
  const bool neighbour = plane.width > 1;
  const int span = neighbour ? plane.width - 1 : 1;
  const int origins = (span + step - 1) / step;
  const std::ptrdiff_t px = plane.pixel_stride;
  const std::ptrdiff_t dx = static_cast<std::ptrdiff_t>(step) * px;
  RowSums sums;
  // Each sampled row is a short stream the hardware prefetcher starts late on:
  // fetching the next one while summing this one halved the time at 1080p
  // (38 -> 17 us with the frame in L3, docs/benchmarks.md).
  const std::ptrdiff_t row_bytes = static_cast<std::ptrdiff_t>(span) * px + 1;
  for (int y = 0; y < plane.height; y += step) {
#if defined(__GNUC__)
    if (y + step < plane.height) {
      const std::uint8_t* next = plane.row(y + step);
      for (std::ptrdiff_t o = 0; o < row_bytes; o += 64) __builtin_prefetch(next + o);
    }
#endif
    sample_row(plane.row(y), origins, dx, px, neighbour, &sums);
  }
  if (sums.n == 0) return out;
  const double inv = 1.0 / static_cast<double>(sums.n);
  out.mean = static_cast<double>(sums.sum) * inv;
  out.detail = static_cast<double>(sums.detail) * inv;
  for (int b = 0; b < kSummaryBins; ++b)
    out.histogram[b] =
        (sums.counts[0][b] + sums.counts[1][b] + sums.counts[2][b] + sums.counts[3][b]) * inv;
  out.samples = sums.n;
  out.step = step;
  return out;
}

double histogram_distance(const FrameSummary& a, const FrameSummary& b) {
  double d = 0.0;
  for (int k = 0; k < kSummaryBins; ++k) d += std::fabs(a.histogram[k] - b.histogram[k]);
  return d;
}

std::string HoldWatchParams::validate() const {
  auto bad = [](double v) { return !std::isfinite(v) || v < 0.0; };
  if (full_interval < 1) return "full_interval must be >= 1";
  if (reference_frames < 2 || reference_frames > 64) return "reference_frames must be in 2..64";
  if (rebase_frames < 1) return "rebase_frames must be >= 1";
  if (bad(mean_floor) || bad(histogram_floor) || bad(detail_floor) || bad(z))
    return "thresholds must be finite and >= 0";
  return {};
}

unsigned auto_hold_interval(double metric_us, double budget_us) {
  if (!std::isfinite(metric_us) || metric_us <= 0.0 || !std::isfinite(budget_us) || budget_us <= 0.0)
    return kAutoHoldIntervalMin;
  const double n = std::ceil(metric_us / budget_us);
  if (n >= static_cast<double>(kAutoHoldIntervalMax)) return kAutoHoldIntervalMax;
  return std::max(kAutoHoldIntervalMin, static_cast<unsigned>(n));
}

void MetricCost::add(double us, int width, int height) {
  if (!std::isfinite(us) || us < 0.0) return;
  if (width != width_ || height != height_) {
    reset();
    width_ = width;
    height_ = height;
  }
  samples_[next_] = us;
  next_ = (next_ + 1) % kMetricCostSamples;
  count_ = std::min(count_ + 1, kMetricCostSamples);
}

double MetricCost::median_us() const {
  if (count_ == 0) return std::nan("");
  std::array<double, kMetricCostSamples> v = samples_;
  auto mid = v.begin() + count_ / 2;
  std::nth_element(v.begin(), mid, v.begin() + count_);
  if (count_ % 2) return *mid;
  return 0.5 * (*mid + *std::max_element(v.begin(), mid));
}

void MetricCost::reset() {
  count_ = next_ = 0;
  width_ = height_ = 0;
}

HoldWatch::HoldWatch(const HoldWatchParams& params) { set_params(params); }

void HoldWatch::set_full_interval(unsigned full_interval) {
  if (full_interval >= 1) params_.full_interval = full_interval;
}

void HoldWatch::set_params(const HoldWatchParams& params) {
  if (!params.validate().empty()) return;
  params_ = params;
  reset();
}

void HoldWatch::reset() {
  frames_ = since_full_ = calm_left_ = moved_run_ = ref_count_ = 0;
  moved_ = false;
  ref_frames_.clear();
  reference_ = FrameSummary{};
}

void HoldWatch::add_reference(const FrameSummary& s) {
  ref_frames_.push_back(s);
  ++ref_count_;
  if (ref_count_ < params_.reference_frames) return;
  // Reference complete: averages, and thresholds from the frames' own spread.
  const double n = static_cast<double>(ref_frames_.size());
  reference_ = FrameSummary{};
  for (const FrameSummary& f : ref_frames_) {
    reference_.mean += f.mean / n;
    reference_.detail += f.detail / n;
    for (int k = 0; k < kSummaryBins; ++k) reference_.histogram[k] += f.histogram[k] / n;
  }
  reference_.samples = s.samples;
  reference_.step = s.step;
  double var_mean = 0.0, var_detail = 0.0, sq_dist = 0.0;
  for (const FrameSummary& f : ref_frames_) {
    var_mean += (f.mean - reference_.mean) * (f.mean - reference_.mean) / (n - 1.0);
    var_detail += (f.detail - reference_.detail) * (f.detail - reference_.detail) / (n - 1.0);
    const double d = histogram_distance(f, reference_);
    sq_dist += d * d / (n - 1.0);
  }
  // A new frame against an n-frame average: its own spread plus the average's.
  const double k = params_.z * std::sqrt(1.0 + 1.0 / n);
  mean_threshold_ = std::max(params_.mean_floor, k * std::sqrt(var_mean));
  detail_threshold_ =
      std::max(params_.detail_floor * std::max(1.0, reference_.detail), k * std::sqrt(var_detail));
  histogram_threshold_ = std::max(params_.histogram_floor, k * std::sqrt(sq_dist));
  ref_frames_.clear();
}

bool HoldWatch::differs(const FrameSummary& s) const {
  if (s.step != reference_.step) return true;  // another view size: not comparable
  return std::fabs(s.mean - reference_.mean) > mean_threshold_ ||
         std::fabs(s.detail - reference_.detail) > detail_threshold_ ||
         histogram_distance(s, reference_) > histogram_threshold_;
}

bool HoldWatch::observe(const FrameSummary& summary) {
  ++frames_;
  moved_ = false;
  if (params_.full_interval <= 1) return true;
  if (!has_reference()) {
    add_reference(summary);
    return true;
  }
  moved_ = differs(summary);
  if (moved_) {
    calm_left_ = params_.calm_frames;
    if (++moved_run_ >= params_.rebase_frames) {
      // The controller kept holding through all of it: this is the scene now.
      moved_run_ = 0;
      ref_count_ = 0;
      ref_frames_.clear();
    }
    return true;
  }
  moved_run_ = 0;
  if (frames_ <= params_.warmup_frames) return true;
  if (calm_left_ > 0) {
    --calm_left_;
    return true;
  }
  if (++since_full_ >= params_.full_interval) {
    since_full_ = 0;
    return true;
  }
  return false;
}

}  // namespace nae
