#include "nae-frame.h"

#include <algorithm>
#include <cstdint>

namespace nae::gst {

namespace {

constexpr GstVideoFormat kLumaFormats[] = {
    GST_VIDEO_FORMAT_GRAY8, GST_VIDEO_FORMAT_GRAY16_LE, GST_VIDEO_FORMAT_NV12,
    GST_VIDEO_FORMAT_NV21,  GST_VIDEO_FORMAT_I420,      GST_VIDEO_FORMAT_YV12,
    GST_VIDEO_FORMAT_Y42B,  GST_VIDEO_FORMAT_Y444,      GST_VIDEO_FORMAT_YUY2,
    GST_VIDEO_FORMAT_UYVY,
};
constexpr GstVideoFormat kRgbFormats[] = {
    GST_VIDEO_FORMAT_RGB,  GST_VIDEO_FORMAT_BGR,  GST_VIDEO_FORMAT_RGBx,
    GST_VIDEO_FORMAT_BGRx, GST_VIDEO_FORMAT_xRGB, GST_VIDEO_FORMAT_xBGR,
};

bool is_rgb(GstVideoFormat f) {
  return std::find(std::begin(kRgbFormats), std::end(kRgbFormats), f) != std::end(kRgbFormats);
}

// Component `c` of `frame` restricted to the region and subsampled.
ImageView component_view(const GstVideoFrame* frame, int c, int x, int y, int w, int h,
                         unsigned n, int byte_offset) {
  const auto* base = static_cast<const std::uint8_t*>(GST_VIDEO_FRAME_COMP_DATA(frame, c));
  const int stride = GST_VIDEO_FRAME_COMP_STRIDE(frame, c);
  const int pstride = GST_VIDEO_FRAME_COMP_PSTRIDE(frame, c);
  const std::uint8_t* origin = base + static_cast<std::ptrdiff_t>(y) * stride +
                               static_cast<std::ptrdiff_t>(x) * pstride + byte_offset;
  const int sn = static_cast<int>(n);
  return ImageView(origin, (w - 1) / sn + 1, (h - 1) / sn + 1,
                   static_cast<std::ptrdiff_t>(stride) * sn, pstride * sn);
}

// Bytes readable from the start of `plane` to the end of the memory mapped
// for it.  A GstVideoMeta can describe planes (offsets, strides) that do not
// fit the buffer and gst_video_frame_map does not check them, so every view
// is checked against this before it is read.
std::size_t plane_bytes(const GstVideoFrame* frame, int plane) {
  // With a meta each plane has its own mapping; without, map[0] is the buffer.
  const GstMapInfo& map = frame->map[frame->meta != nullptr ? plane : 0];
  const auto* data = static_cast<const std::uint8_t*>(frame->data[plane]);
  const auto* base = static_cast<const std::uint8_t*>(map.data);
  if (base == nullptr || data < base || data >= base + map.size) return 0;
  return static_cast<std::size_t>(base + map.size - data);
}

// True when every byte component_view(frame, c, x, y, w, h, ., byte_offset)
// may read lies inside the plane's mapping.
bool component_fits(const GstVideoFrame* frame, int c, int x, int y, int w, int h,
                    int byte_offset, std::string* why) {
  const int stride = GST_VIDEO_FRAME_COMP_STRIDE(frame, c);
  const int pstride = GST_VIDEO_FRAME_COMP_PSTRIDE(frame, c);
  const auto last = static_cast<long long>(y + h - 1) * stride +
                    static_cast<long long>(x + w - 1) * pstride +
                    GST_VIDEO_FRAME_COMP_POFFSET(frame, c) + byte_offset;
  const std::size_t have = plane_bytes(frame, GST_VIDEO_FRAME_COMP_PLANE(frame, c));
  if (stride > 0 && pstride > 0 && last >= 0 && static_cast<unsigned long long>(last) < have)
    return true;
  if (why && (stride <= 0 || pstride <= 0))
    *why = "unsupported stride " + std::to_string(stride) + " (component " + std::to_string(c) + ")";
  else if (why)
    *why = "buffer too small for its video layout (component " + std::to_string(c) + ": stride " +
           std::to_string(stride) + ", needs " + std::to_string(last + 1) + " bytes, has " +
           std::to_string(have) + ")";
  return false;
}

}  // namespace

bool format_supported(GstVideoFormat format) {
  return is_rgb(format) || std::find(std::begin(kLumaFormats), std::end(kLumaFormats), format) !=
                               std::end(kLumaFormats);
}

const char* supported_caps_string() {
  return "video/x-raw, format = (string) { GRAY8, GRAY16_LE, NV12, NV21, I420, YV12, Y42B, Y444, "
         "YUY2, UYVY, RGB, BGR, RGBx, BGRx, xRGB, xBGR }, width = (int) [ 1, 32767 ], "
         "height = (int) [ 1, 32767 ], framerate = (fraction) [ 0/1, 2147483647/1 ]";
}

bool frame_planes(const GstVideoFrame* frame, const Roi& roi, unsigned downscale,
                  FramePlanes* out, std::string* why) {
  const GstVideoFormat format = GST_VIDEO_FRAME_FORMAT(frame);
  if (!format_supported(format)) {
    if (why) *why = std::string("unsupported format ") + gst_video_format_to_string(format);
    return false;
  }
  const int fw = GST_VIDEO_FRAME_WIDTH(frame);
  const int fh = GST_VIDEO_FRAME_HEIGHT(frame);
  if (fw <= 0 || fh <= 0) {
    if (why) *why = "empty frame";
    return false;
  }
  // Clip the region; one outside the frame falls back to the whole frame.
  int x = static_cast<int>(std::min<unsigned>(roi.x, static_cast<unsigned>(fw)));
  int y = static_cast<int>(std::min<unsigned>(roi.y, static_cast<unsigned>(fh)));
  if (x >= fw || y >= fh) x = y = 0;
  int w = roi.width == 0 ? fw - x : static_cast<int>(std::min<unsigned>(roi.width, static_cast<unsigned>(fw - x)));
  int h = roi.height == 0 ? fh - y : static_cast<int>(std::min<unsigned>(roi.height, static_cast<unsigned>(fh - y)));
  const unsigned n = std::max(1u, downscale);

  *out = FramePlanes{};
  if (is_rgb(format)) {
    for (int c : {GST_VIDEO_COMP_R, GST_VIDEO_COMP_G, GST_VIDEO_COMP_B})
      if (!component_fits(frame, c, x, y, w, h, 0, why)) return false;
    out->rgb = true;
    out->r = component_view(frame, GST_VIDEO_COMP_R, x, y, w, h, n, 0);
    out->g = component_view(frame, GST_VIDEO_COMP_G, x, y, w, h, n, 0);
    out->b = component_view(frame, GST_VIDEO_COMP_B, x, y, w, h, n, 0);
    return out->r.valid() && out->g.valid() && out->b.valid();
  }
  // GRAY16_LE: the high byte of each little-endian sample is value >> 8.
  const int offset = format == GST_VIDEO_FORMAT_GRAY16_LE ? 1 : 0;
  if (!component_fits(frame, GST_VIDEO_COMP_Y, x, y, w, h, offset, why)) return false;
  out->luma = component_view(frame, GST_VIDEO_COMP_Y, x, y, w, h, n, offset);
  out->limited_range = GST_VIDEO_INFO_IS_YUV(&frame->info) &&
                       GST_VIDEO_INFO_COLORIMETRY(&frame->info).range == GST_VIDEO_COLOR_RANGE_16_235;
  return out->luma.valid();
}

}  // namespace nae::gst
