// Ground-truth stamp of the emulated webcam's frames.
#include "uvc/uvc_stamp.hpp"

#include <array>
#include <cstddef>

namespace nae::uvc {

namespace {

using Bits = std::array<bool, kStampBits>;

void put_bits(Bits* bits, int* at, std::uint32_t value, int count) {
  for (int i = count - 1; i >= 0; --i) (*bits)[static_cast<std::size_t>((*at)++)] = ((value >> i) & 1u) != 0;
}

std::uint32_t get_bits(const Bits& bits, int* at, int count) {
  std::uint32_t v = 0;
  for (int i = 0; i < count; ++i) v = (v << 1) | (bits[static_cast<std::size_t>((*at)++)] ? 1u : 0u);
  return v;
}

bool fits(int width, int height) { return width >= kStampMinWidth && height > kStampRows; }

}  // namespace

std::uint16_t stamp_check(const GroundTruth& t) {
  const std::uint32_t f = t.frame & 0xffffffu;
  const std::uint32_t g = t.gain_code;
  return static_cast<std::uint16_t>(0x5a5au ^ (f & 0xffffu) ^ (f >> 16) ^ t.exposure_100us ^
                                    ((g << 5) | (g >> 11)));
}

bool stamp_yuyv(const GroundTruth& truth, std::uint8_t* yuyv, int width, int height) {
  if (yuyv == nullptr || !fits(width, height)) return false;
  Bits bits{};
  int at = 0;
  put_bits(&bits, &at, kStampMagic, 8);
  put_bits(&bits, &at, truth.frame & 0xffffffu, 24);
  put_bits(&bits, &at, truth.exposure_100us, 16);
  put_bits(&bits, &at, truth.gain_code, 16);
  put_bits(&bits, &at, stamp_check(truth), 16);
  const int block = width / kStampBits;
  for (int y = height - kStampRows; y < height; ++y) {
    std::uint8_t* row = yuyv + static_cast<std::ptrdiff_t>(y) * 2 * width;
    for (int x = 0; x < width; ++x) {
      const int b = x / block;
      const bool one = b < kStampBits && bits[static_cast<std::size_t>(b)];
      row[2 * x] = one ? kLimitedWhite : kLimitedBlack;
      row[2 * x + 1] = 128;
    }
  }
  return true;
}

bool read_stamp_yuyv(const std::uint8_t* yuyv, int width, int height, GroundTruth* out) {
  if (yuyv == nullptr || !fits(width, height)) return false;
  const int block = width / kStampBits;
  Bits bits{};
  for (int b = 0; b < kStampBits; ++b) {
    long sum = 0, n = 0;
    for (int y = height - kStampRows + 1; y < height - 1; ++y) {
      const std::uint8_t* row = yuyv + static_cast<std::ptrdiff_t>(y) * 2 * width;
      for (int x = b * block; x < (b + 1) * block; ++x, ++n) sum += row[2 * x];
    }
    bits[static_cast<std::size_t>(b)] = 2 * sum > n * (kLimitedBlack + kLimitedWhite);
  }
  int at = 0;
  if (get_bits(bits, &at, 8) != kStampMagic) return false;
  GroundTruth t;
  t.frame = get_bits(bits, &at, 24);
  t.exposure_100us = static_cast<std::uint16_t>(get_bits(bits, &at, 16));
  t.gain_code = static_cast<std::uint16_t>(get_bits(bits, &at, 16));
  if (get_bits(bits, &at, 16) != stamp_check(t)) return false;
  *out = t;
  return true;
}

void gray_to_limited_yuyv(const std::uint8_t* gray, int width, int rows, std::uint8_t* yuyv) {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(rows);
  for (std::size_t i = 0; i < n; ++i) {
    yuyv[2 * i] = static_cast<std::uint8_t>(kLimitedBlack + (gray[i] * 219 + 127) / 255);
    yuyv[2 * i + 1] = 128;
  }
}

}  // namespace nae::uvc
