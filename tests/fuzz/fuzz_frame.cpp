// libFuzzer target: the element's frame path (gst/nae-frame.cpp frame_planes()
// and the metric call of Engine::process) on real GstVideoFrames: random format
// (the 16 supported and some refused ones), size, per-plane strides (padding up
// to huge), plane gaps, with or without a GstVideoMeta, region and downscale.
// The buffer holds exactly the bytes the layout needs, so AddressSanitizer sees
// any read past it; each view is also checked to lie inside the buffer.
#include <fuzzer/FuzzedDataProvider.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <algorithm>
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "fuzz_image.hpp"
#include "metric/quality_metric.hpp"
#include "nae-frame.h"

namespace {

using namespace nae::fuzz;

constexpr GstVideoFormat kFormats[] = {
    // supported (nae-frame.cpp)
    GST_VIDEO_FORMAT_GRAY8, GST_VIDEO_FORMAT_GRAY16_LE, GST_VIDEO_FORMAT_NV12,
    GST_VIDEO_FORMAT_NV21, GST_VIDEO_FORMAT_I420, GST_VIDEO_FORMAT_YV12, GST_VIDEO_FORMAT_Y42B,
    GST_VIDEO_FORMAT_Y444, GST_VIDEO_FORMAT_YUY2, GST_VIDEO_FORMAT_UYVY, GST_VIDEO_FORMAT_RGB,
    GST_VIDEO_FORMAT_BGR, GST_VIDEO_FORMAT_RGBx, GST_VIDEO_FORMAT_BGRx, GST_VIDEO_FORMAT_xRGB,
    GST_VIDEO_FORMAT_xBGR,
    // refused with a reason
    GST_VIDEO_FORMAT_GRAY16_BE, GST_VIDEO_FORMAT_ARGB, GST_VIDEO_FORMAT_RGB16,
    GST_VIDEO_FORMAT_NV16, GST_VIDEO_FORMAT_YVYU,
};

// The view's bytes lie inside [begin, end).
void check_inside(const nae::ImageView& v, const std::uint8_t* begin, const std::uint8_t* end) {
  if (!v.valid()) return;
  const std::uint8_t* last = v.data + static_cast<std::ptrdiff_t>(v.height - 1) * v.row_stride +
                             static_cast<std::ptrdiff_t>(v.width - 1) * v.pixel_stride;
  require(v.data >= begin && last < end, "view inside the buffer");
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  gst_init(nullptr, nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static nae::QualityMetric metric;

  FuzzedDataProvider in(data, size);
  const GstVideoFormat format =
      kFormats[in.ConsumeIntegralInRange<std::size_t>(0, std::size(kFormats) - 1)];
  const int width = pick_dimension(in);
  int height = pick_dimension(in);
  bound_size(std::max(width, 1), &height, 1);
  GstVideoInfo info;
  gst_video_info_init(&info);
  if (!gst_video_info_set_format(&info, format, static_cast<guint>(width), static_cast<guint>(height)))
    return 0;

  // Per-plane strides and gaps; rows per plane from the default layout.
  const guint planes = GST_VIDEO_INFO_N_PLANES(&info);
  gsize offset[GST_VIDEO_MAX_PLANES] = {};
  gint stride[GST_VIDEO_MAX_PLANES] = {};
  std::size_t rows[GST_VIDEO_MAX_PLANES] = {};
  std::size_t row_bytes[GST_VIDEO_MAX_PLANES] = {};
  const bool pad = in.ConsumeBool();
  std::size_t total = 0;
  for (guint p = 0; p < planes; ++p) {
    const gsize plane_end = p + 1 < planes ? GST_VIDEO_INFO_PLANE_OFFSET(&info, p + 1) : GST_VIDEO_INFO_SIZE(&info);
    const gint default_stride = GST_VIDEO_INFO_PLANE_STRIDE(&info, p);
    rows[p] = default_stride > 0 ? (plane_end - GST_VIDEO_INFO_PLANE_OFFSET(&info, p)) /
                                       static_cast<gsize>(default_stride)
                                 : 0;
    row_bytes[p] = static_cast<std::size_t>(std::max(default_stride, 0));
    std::size_t s = row_bytes[p] + (pad ? pick_padding(in) : 0);
    if (rows[p] * s > kMaxSpanBytes) s = static_cast<std::size_t>(default_stride);
    stride[p] = static_cast<gint>(s);
    total += pad ? in.ConsumeIntegralInRange<std::size_t>(0, 64) : 0;  // gap before the plane
    offset[p] = total;
    total += rows[p] * s;
  }
  const bool with_meta = in.ConsumeBool();
  nae::gst::Roi roi;
  if (in.ConsumeBool()) {
    roi.x = in.ConsumeIntegralInRange(0u, static_cast<unsigned>(width) + 4);
    roi.y = in.ConsumeIntegralInRange(0u, static_cast<unsigned>(height) + 4);
    roi.width = in.ConsumeIntegralInRange(0u, static_cast<unsigned>(width) + 4);
    roi.height = in.ConsumeIntegralInRange(0u, static_cast<unsigned>(height) + 4);
  }
  const unsigned downscale = in.ConsumeIntegralInRange(0u, 9u);
  nae::MetricParams params;
  params.kind = static_cast<nae::MetricKind>(in.ConsumeIntegralInRange(0, 4));
  Pattern pattern(in);

  auto* bytes = static_cast<std::uint8_t*>(g_malloc(std::max<std::size_t>(total, 1)));
  // Fill the rows; padding (up to megabytes with huge strides) stays as malloc left it.
  std::size_t i = 0;
  for (guint p = 0; p < planes; ++p)
    for (std::size_t y = 0; y < rows[p]; ++y)
      for (std::size_t x = 0; x < row_bytes[p]; ++x)
        bytes[offset[p] + y * static_cast<std::size_t>(stride[p]) + x] = pattern.at(x, y, i++);
  GstBuffer* buffer = gst_buffer_new_wrapped(bytes, total);
  for (guint p = 0; p < planes; ++p) {
    GST_VIDEO_INFO_PLANE_OFFSET(&info, p) = offset[p];
    GST_VIDEO_INFO_PLANE_STRIDE(&info, p) = stride[p];
  }
  GST_VIDEO_INFO_SIZE(&info) = total;
  if (with_meta)
    gst_buffer_add_video_meta_full(buffer, GST_VIDEO_FRAME_FLAG_NONE, format, static_cast<guint>(width),
                                   static_cast<guint>(height), planes, offset, stride);

  GstVideoFrame frame;
  if (gst_video_frame_map(&frame, &info, buffer, GST_MAP_READ)) {
    nae::gst::FramePlanes out;
    std::string why;
    const bool ok = nae::gst::frame_planes(&frame, roi, downscale, &out, &why);
    const bool supported = nae::gst::format_supported(format);
    require(ok || !why.empty(), "a refused frame comes with a reason");
    if (ok) {
      require(supported, "only supported formats are analysed");
      const std::uint8_t* end = bytes + total;
      for (const nae::ImageView* v : {&out.luma, &out.r, &out.g, &out.b}) check_inside(*v, bytes, end);
      if (params.kind != metric.params().kind) metric.set_params(params);
      check_result(out.rgb ? metric.evaluate_rgb(out.r, out.g, out.b) : metric.evaluate(out.luma));
    }
    gst_video_frame_unmap(&frame);
  }
  gst_buffer_unref(buffer);
  return 0;
}
