// Small pixel helpers shared by the metric and the plugin.
#pragma once

#include <cstdint>
#include <vector>

#include "image/image_view.hpp"

namespace nae {

// Box-downscale `src` by an integer `factor` (>= 1) into a packed buffer.
// Output size is floor(width/factor) x floor(height/factor) (at least 1x1 when
// the input is at least factor x factor); each output sample is the rounded mean
// of its factor x factor block, so noise statistics shrink by ~factor (callers
// that compare noise across factors must account for that).  Returns a view
// into `out`; an invalid view (width 0) when `src` is invalid, factor < 1 or the
// input is smaller than one block.
ImageView downscale_box(const ImageView& src, int factor, std::vector<std::uint8_t>& out);

// BT.601 luma of three 8-bit channel planes of equal size, into a packed buffer:
// Y = (19595 R + 38470 G + 7471 B + 32768) >> 16, i.e. 0.299/0.587/0.114 in 16-bit fixed
// point (weights sum to 65536, so white stays 255).  Returns an invalid view when
// the inputs are invalid or their sizes differ.
ImageView luma_bt601(const ImageView& r, const ImageView& g, const ImageView& b,
                     std::vector<std::uint8_t>& out);

// Three channel views of equal size into three packed planes.  One pass over
// the frame when they interleave one buffer (packed RGB/BGR/RGBx: pixel_stride 3 or 4,
// with an SSSE3 shuffle path chosen at run time), else one gather each.
// Returns false (views untouched) when the inputs are invalid or differ in size.
bool split_planes(const ImageView& r, const ImageView& g, const ImageView& b,
                  std::vector<std::uint8_t> out[3], ImageView planes[3]);

// Copy of any view into a packed buffer (row_stride == width, pixel_stride 1).
ImageView pack_copy(const ImageView& src, std::vector<std::uint8_t>& out);

// Limited-range ("studio swing") luma, Y in 16..235 as BT.601/BT.709 video and
// UVC webcams deliver it, stretched to full-range codes into a packed buffer:
// round((Y - 16) * 255 / 219), clipped to 0..255 (sub-black and super-white
// clip).  The metric's thresholds (tau 15/235), clip fractions, gradient
// normaliser and noise unit are defined on full-range codes, so a limited-range
// frame is scored through this.  Returns an invalid view for an invalid input.
ImageView expand_limited_range(const ImageView& y, std::vector<std::uint8_t>& out);

// The same stretch for one value, unrounded ((y - 16) * 255 / 219, clipped to
// 0..255): a mean of limited-range codes on the full-range scale.
double limited_to_full_range(double y);

}  // namespace nae
