// Views of the analysed planes of a mapped GstVideoFrame, in place (no copy).
#pragma once

#include <gst/video/video.h>

#include <string>

#include "image/image_view.hpp"

namespace nae::gst {

// Analysis region in frame pixels; a zero width/height means "to the edge".
struct Roi {
  unsigned x = 0, y = 0, width = 0, height = 0;
};

struct FramePlanes {
  bool rgb = false;  // r/g/b set (packed RGB formats), else luma
  // YUV luma whose caps say limited range (colorimetry range 16-235, GStreamer's
  // default for YUV caps without colorimetry): score it through
  // expand_limited_range() so thresholds and clip fractions mean full-range codes.
  bool limited_range = false;
  ImageView luma;
  ImageView r, g, b;
};

// True when `format` is one of the formats the element analyses.
bool format_supported(GstVideoFormat format);

// Fills `out` for `frame`: luma (GRAY8, the Y plane of YUV formats via the
// component's pixel stride, the high byte of GRAY16_LE) or the three colour
// channels of packed RGB.  The region is clipped to the frame; `downscale` n
// keeps every n-th sample of every n-th row (strides only, nothing copied).
bool frame_planes(const GstVideoFrame* frame, const Roi& roi, unsigned downscale,
                  FramePlanes* out, std::string* why);

// The caps string of the sink/src template.
const char* supported_caps_string();

}  // namespace nae::gst
