// Internal row kernels shared by QualityMetric and NoiseEstimator: a 3x3 Sobel
// pass (gradient mapping + histograms) and an Immerkaer noise pass.  Not a
// public interface; see docs/algorithm.md for the formulas.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "image/image_view.hpp"

namespace nae::detail {

// Squared 8-bit Sobel magnitude m2 = gx^2 + gy^2, |gx|,|gy| <= 4*255.
constexpr std::uint32_t kMaxM2 = 2u * 1020u * 1020u;  // 2 080 800
// m2 is bucketed into a 16-bit key: exact below kKeyExact (magnitude < 181,
// g < 0.1255), 64-wide buckets above.  Keys are monotone in m2, so a key
// percentile is a magnitude percentile with ties kept together.
constexpr std::uint32_t kKeyExact = 32768;
constexpr int kKeyShift = 6;
constexpr std::uint32_t key_of(std::uint32_t m2) {
  return m2 < kKeyExact ? m2 : kKeyExact + ((m2 - kKeyExact) >> kKeyShift);
}
constexpr std::uint32_t kKeyCount = key_of(kMaxM2) + 1;
// Largest / smallest m2 mapped to `key`.
constexpr std::uint32_t key_last_m2(std::uint32_t key) {
  if (key < kKeyExact) return key;
  const std::uint32_t last = kKeyExact + ((key - kKeyExact + 1) << kKeyShift) - 1;
  return last < kMaxM2 ? last : kMaxM2;
}
constexpr std::uint32_t key_first_m2(std::uint32_t key) {
  return key < kKeyExact ? key : kKeyExact + ((key - kKeyExact) << kKeyShift);
}

// Fixed-point scale of the mapped gradient LUT (g~ in [0,1] -> 0..65535).
constexpr double kLutScale = 65535.0;

// The 16-bit SIMD noise kernels are exact for thresholds up to this m2 (|g| <= 181).
constexpr std::uint32_t kNoise16MaxThreshold = 32760;

// Bins of the sampled key histogram: exact below 512, 64 keys wide up to
// kNoise16MaxThreshold, one overflow bin above (1017 bins, 4 KB: stays in L1).
constexpr std::uint32_t kSampleExact = 512;
constexpr int kSampleShift = 6;
constexpr std::uint32_t kSampleOverflowBin = kSampleExact + ((kNoise16MaxThreshold - kSampleExact) >> kSampleShift) + 1;
constexpr std::uint32_t kSampleBins = kSampleOverflowBin + 1;
// = key below 512, 512 + (key - 512) / 64 above, kSampleOverflowBin above 32767
// (keys 32761..32767 share the last bin; a bracket never reaches past 32760).
constexpr std::uint32_t sample_bin_of(std::uint32_t key) {
  const std::uint32_t coarse = (kSampleExact - (kSampleExact >> kSampleShift)) + (key >> kSampleShift);
  const std::uint32_t bin = key < coarse ? key : coarse;
  return bin < kSampleOverflowBin ? bin : kSampleOverflowBin;
}
constexpr std::uint32_t sample_bin_first_key(std::uint32_t bin) {
  return bin < kSampleExact ? bin : kSampleExact + ((bin - kSampleExact) << kSampleShift);
}
constexpr std::uint32_t sample_bin_last_key(std::uint32_t bin) {
  if (bin < kSampleExact) return bin;
  const std::uint32_t last = kSampleExact + ((bin - kSampleExact + 1) << kSampleShift) - 1;
  return last < kNoise16MaxThreshold ? last : kNoise16MaxThreshold;
}

struct NoiseSums {
  std::uint64_t sum_abs = 0;  // sum of |I * M| over selected interior pixels
  std::uint64_t count = 0;
};

// Keys counted around a percentile in one gradient pass, so that the exact
// percentile needs no full key histogram (64,769 bins, L2-resident): keys below
// lo and equal to lo are counted with vector compares, keys in (lo, hi] per value.
// All keys <= kNoise16MaxThreshold are exact m2 values.
struct KeyBracket {
  std::uint32_t lo = 0;        // set by the caller, lo <= hi <= kNoise16MaxThreshold
  std::uint32_t hi = 0;
  std::uint64_t below = 0;     // interior keys < lo
  std::uint64_t at_lo = 0;     // interior keys == lo
  std::vector<std::uint32_t> bins;  // bins[k - lo - 1]: keys k in (lo, hi]
  std::vector<std::uint16_t> row;   // scratch: one row's keys in (lo, hi]
  std::vector<std::uint16_t> row_vals;  // scratch: their |I * M|, 0x8000 when saturated
  std::vector<std::int16_t> col_terms;  // scratch: a row's separable column sums (AVX2, AVX-512)
  // The masked Immerkaer sums fused into the same pass (AVX2 and AVX-512 levels;
  // the pass sets has_sums): with them the threshold's noise sums need no
  // second pass.  Unsaturated = tau_low <= centre <= tau_high.
  bool want_sums = false;
  int tau_low = 0;
  int tau_high = 255;
  bool has_sums = false;
  NoiseSums at_or_below;                  // unsaturated pixels with key <= lo
  std::vector<std::uint32_t> bin_unsat;   // unsaturated pixels per key in (lo, hi]
  std::vector<std::uint64_t> bin_sums;    // their sum of |I * M|
  // Clears the counts for a new pass (clamps hi and lo into range).
  void reset(std::uint32_t lo_key, std::uint32_t hi_key);
};

// The 256-bin intensity histogram, counted in one of two ways.  Its scattered
// increments (about one per cycle) bound it, so a large frame counts pixel
// *pairs*: one increment per two pixels into a 65 536-bin table indexed by the
// two bytes, folded into 256 bins at the end.  Folding and clearing the 256 KB
// table is a fixed cost per frame; below about 2^17 pixels it outweighs the
// saving (docs/benchmarks.md, session 10), and those frames use four 256-bin
// sub-histograms (against store-to-load stalls on runs of equal values).  Flat
// 16-pixel runs go to one bin in either mode.
class IntensityCounter {
 public:
  static constexpr std::size_t kPairMinPixels = std::size_t{1} << 17;

  // Starts a count; pairs are used from kPairMinPixels pixels.
  void begin(std::size_t pixels);
  bool pairs() const { return pairs_; }
  std::uint32_t* single() { return single_.data(); }  // 4 x 256 sub-histograms
  // 65 536 pair bins in pair mode, else nullptr.
  std::uint32_t* pair_table() { return pairs_ ? table_.data() : nullptr; }
  // Adds the 256 folded bins to out and leaves the table zeroed for the next count.
  void finish(std::uint32_t* out);

 private:
  bool pairs_ = false;
  std::vector<std::uint32_t> single_;
  std::vector<std::uint32_t> table_;  // all zero between counts
};

struct Scratch {
  std::vector<std::uint8_t> rows;      // 3 packed rows for strided views
  std::vector<std::uint16_t> keys;     // one row of keys
  std::vector<std::uint16_t> picked;   // keys of one grid cell selected for the LUT
  IntensityCounter intensity;          // the intensity histogram of a scan
  std::vector<std::uint32_t> sample4;  // 4 x kSampleBins key sample sub-histograms
};

struct GradientScan {
  // Inputs (any pointer may be null to skip that output).
  const std::uint16_t* lut = nullptr;  // kKeyCount entries
  // lut[k] == 0 for every k < lut_zero_below (the gamma cut): those keys are
  // never looked up.  0 skips nothing; the result never depends on it.
  std::uint32_t lut_zero_below = 0;
  const int* row_bounds = nullptr;     // grid rows + 1, interior coordinates
  const int* col_bounds = nullptr;     // grid cols + 1
  int grid_rows = 0;
  int grid_cols = 0;
  std::uint64_t* cell_sums = nullptr;  // grid_rows * grid_cols, LUT units
  std::uint32_t* key_hist = nullptr;   // kKeyCount bins
  // Coarse histogram (kSampleBins, sample_bin_of) of every key_sample_row_step-th
  // interior row, iy % step == 0.  With nothing else requested, only those rows
  // are scanned: a cheap first look at the percentile.
  std::uint32_t* key_sample = nullptr;
  int key_sample_row_step = 1;
  // Counts keys around a percentile over every interior row (see KeyBracket).
  KeyBracket* bracket = nullptr;
  std::uint32_t* intensity_hist = nullptr;  // 256 bins, every pixel of the view
};

// One pass over the view.  Interior pixels (1-pixel border skipped) feed the
// LUT/cell sums and key histogram; the intensity histogram covers all pixels.
// Outputs are accumulated into (callers zero them).
// `simd` caps the row kernels: 0 portable scalar, 1 SSE2 (NEON on aarch64), 2 AVX2, 3 AVX-512
// (BW + VBMI2); 2 and 3 are picked at run time when the CPU has them.  All
// levels give identical results (tests compare them); the default is the best
// available.
constexpr int kSimdBest = 3;
// The level the kernels run at by default (CPU, capped by NAE_SIMD_LEVEL).
int active_simd_level();
void scan_gradient(const ImageView& v, const GradientScan& spec, Scratch& scratch,
                   int simd = kSimdBest);

// Interior rows a key histogram with row step `step` samples.
constexpr int sampled_rows(int interior_rows, int step) {
  return interior_rows <= 0 ? 0 : (interior_rows + step - 1) / step;
}


// Immerkaer response over interior pixels whose Sobel m2 <= m2_max and whose
// centre value lies in [tau_low, tau_high].  Whole-image Immerkaer is
// m2_max = kMaxM2, tau 0..255.
NoiseSums scan_noise(const ImageView& v, std::uint32_t m2_max, int tau_low, int tau_high,
                     Scratch& scratch, int simd = kSimdBest);


}  // namespace nae::detail
