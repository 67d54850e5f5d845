// Ground truth in the pixels of the emulated webcam's frames (issue 16): buffer
// sequence numbers drift by one through uvcvideo, so each frame carries the
// sensor frame number and the exposure and gain codes it was really taken with.
//
// Layout: the last kStampRows rows of the frame, split into kStampBits blocks of
// width / kStampBits pixels side by side (left over columns at the right stay
// black); a block is all luma 235 for a 1 bit and 16 for a 0 bit (limited range,
// chroma 128).  Bits, most significant first: 8-bit magic 0xa5, 24-bit frame
// number, 16-bit exposure time (100 us units), 16-bit gain code, 16-bit check
// (stamp_check()).  A reader averages each block's inner rows and thresholds at
// the middle, so scaling or mild filtering does not break it.
#pragma once

#include <cstdint>

namespace nae::uvc {

constexpr int kStampRows = 8;
constexpr int kStampBits = 80;
constexpr std::uint8_t kStampMagic = 0xa5;
constexpr std::uint8_t kLimitedBlack = 16, kLimitedWhite = 235;  // BT.601 limited-range luma

struct GroundTruth {
  std::uint32_t frame = 0;           // sensor frame number (24 bits kept)
  std::uint16_t exposure_100us = 0;  // exposure time used for this frame
  std::uint16_t gain_code = 0;       // gain code used for this frame
};

std::uint16_t stamp_check(const GroundTruth& t);

// Smallest frame width with blocks at least 2 pixels wide.
constexpr int kStampMinWidth = 2 * kStampBits;

// Writes the stamp into the last kStampRows rows of a packed YUYV frame (stride
// 2 * width).  False (nothing written) when the frame is narrower than
// kStampMinWidth or not taller than kStampRows.
bool stamp_yuyv(const GroundTruth& truth, std::uint8_t* yuyv, int width, int height);

// Reads a stamp back; false when the frame has none (magic or check wrong).
bool read_stamp_yuyv(const std::uint8_t* yuyv, int width, int height, GroundTruth* out);

// Full-range 8-bit luma rows -> limited-range YUYV (Y = 16 + v * 219 / 255, rounded;
// U = V = 128), `rows` rows of `width` pixels (even width).
void gray_to_limited_yuyv(const std::uint8_t* gray, int width, int rows, std::uint8_t* yuyv);

}  // namespace nae::uvc
