// Random strided 8-bit images for the fuzz targets: a buffer of exactly the bytes
// a view spans (so AddressSanitizer sees any read past it), filled from the input.
#pragma once

#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace nae::fuzz {

// Limits that keep one execution in milliseconds and under the RSS limit.
constexpr std::size_t kMaxPixels = std::size_t{1} << 16;  // all paths, at thousands of execs/s
constexpr std::size_t kMaxSpanBytes = std::size_t{1} << 24;  // huge strides, few rows

// 0, 1, 2 and small sizes most of the time, sometimes wide or tall.
inline int pick_dimension(FuzzedDataProvider& in) {
  const auto sel = in.ConsumeIntegral<std::uint8_t>();
  if (sel < 64) return static_cast<int>(sel % 4);  // 0..3 pixels
  if (sel < 208) return in.ConsumeIntegralInRange(0, 96);
  if (sel < 248) return in.ConsumeIntegralInRange(0, 1024);
  return in.ConsumeIntegralInRange(0, 16384);
}

// Bytes of row padding: none, a little, a lot, or a huge stride.
inline std::size_t pick_padding(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange(0, 4)) {
    case 0: return 0;
    case 1: return in.ConsumeIntegralInRange<std::size_t>(1, 15);
    case 2: return in.ConsumeIntegralInRange<std::size_t>(16, 4096);
    case 3: return in.ConsumeIntegralInRange<std::size_t>(std::size_t{1} << 16, std::size_t{1} << 22);
    default: return in.ConsumeIntegralInRange<std::size_t>(0, 64);
  }
}

// Shrinks height so that the pixel count and the bytes spanned stay bounded.
inline void bound_size(int width, int* height, std::size_t row_stride) {
  if (width <= 0 || *height <= 0) return;
  const std::size_t max_rows_px = kMaxPixels / static_cast<std::size_t>(width);
  const std::size_t max_rows_span = kMaxSpanBytes / std::max<std::size_t>(row_stride, 1);
  const std::size_t rows = std::min({static_cast<std::size_t>(*height), max_rows_px, max_rows_span});
  *height = static_cast<int>(std::max<std::size_t>(rows, 1));
}

// Pixel contents: the input's remaining bytes repeated, a constant, a ramp, or
// noise around a level (textured frames that reach the metric's deeper paths).
class Pattern {
 public:
  explicit Pattern(FuzzedDataProvider& in) {
    kind_ = in.ConsumeIntegralInRange(0, 3);
    level_ = in.ConsumeIntegral<std::uint8_t>();
    amplitude_ = in.ConsumeIntegral<std::uint8_t>();
    dx_ = in.ConsumeIntegralInRange(-8, 8);
    dy_ = in.ConsumeIntegralInRange(-8, 8);
    seed_ = in.ConsumeIntegral<std::uint32_t>();
    bytes_ = in.ConsumeRemainingBytes<std::uint8_t>();
    if (bytes_.empty()) bytes_.push_back(level_);
  }

  std::uint8_t at(std::size_t x, std::size_t y, std::size_t i) {
    switch (kind_) {
      case 0: return bytes_[i % bytes_.size()];
      case 1: return level_;
      case 2: return static_cast<std::uint8_t>(level_ + dx_ * static_cast<int>(x) + dy_ * static_cast<int>(y));
      default: {
        seed_ = seed_ * 1664525u + 1013904223u;
        const int noise = static_cast<int>((seed_ >> 24) % (amplitude_ + 1u)) - amplitude_ / 2;
        return static_cast<std::uint8_t>(std::clamp(level_ + noise, 0, 255));
      }
    }
  }

 private:
  int kind_ = 0, dx_ = 0, dy_ = 0;
  std::uint8_t level_ = 0, amplitude_ = 0;
  std::uint32_t seed_ = 0;
  std::vector<std::uint8_t> bytes_;
};

// Exactly `size` bytes on the heap, not zeroed (padding is never read legitimately).
inline std::unique_ptr<std::uint8_t[]> exact_buffer(std::size_t size) {
  return std::unique_ptr<std::uint8_t[]>(new std::uint8_t[std::max<std::size_t>(size, 1)]);
}

}  // namespace nae::fuzz
