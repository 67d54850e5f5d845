// Shared helpers of the noiseawareae element tests: GStreamer set-up, bus
// message collection, and small fake camera sources registered as static
// elements (they mimic libcamerasrc >= 0.4/0.5 and aravissrc-like property
// sources, and count how often the element writes their controls).
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include <string>
#include <utility>
#include <vector>

namespace nae_test {

// gst_init once, the plugin found through GST_PLUGIN_PATH, fake sources registered.
void init_gstreamer();
bool plugin_available();

// Fake sources (GRAY8 64x48 at 30/1; brightness follows exposure x gain):
//   "naetestlibcam04src": camera-name, exposure-time (gint us), analogue-gain (gfloat,
//                         linear >= 1), ae-enable (gboolean, default TRUE)
//   "naetestlibcam05src": the same plus exposure-time-mode / analogue-gain-mode
//                         (enum auto|manual, default auto)
//   "naetestpropsrc":     exposure (gdouble us), gain (gdouble dB), exposure-auto and
//                         gain-auto (enum off|once|continuous, default continuous)
//   "naetestfdsrc":       a read-only `device-fd` (an fd of /dev/null): classified as
//                         v4l2src-like, every V4L2 ioctl on it fails
// Each has a read-only `control-writes` (guint): writes of exposure/gain values.
void register_fake_sources();

// Element messages and warnings collected from a bus.
struct Collected {
  std::vector<GstStructure*> elements;  // owned copies
  std::vector<std::string> warnings;    // "source: text"
  std::vector<std::string> errors;
  bool eos = false;
  Collected() = default;
  Collected(const Collected&) = delete;
  Collected& operator=(const Collected&) = delete;
  Collected(Collected&& o) noexcept { *this = std::move(o); }
  Collected& operator=(Collected&& o) noexcept;
  ~Collected();
  std::vector<const GstStructure*> named(const char* name) const;
};

// Pops everything queued on `bus` now.
void drain_bus(GstBus* bus, Collected* out);

// Runs `pipeline` to EOS or error (at most timeout_s), collecting messages.
// `on_frame_count`: not used; callers read properties afterwards.
bool run_to_eos(GstElement* pipeline, Collected* out, double timeout_s = 30.0);

// Parses `desc`, runs it to EOS as run_to_eos does and tears it down.  False (with a
// test failure for a description that does not parse) when it did not reach EOS.
bool run_description(const std::string& desc, Collected* out, double timeout_s = 60.0);

// A GRAY8 buffer w x h whose luma is `pattern(x, y)`, in a frame of `format`
// (chroma/padding filled with other values so a wrong plane shows up).
GstBuffer* make_frame(GstVideoFormat format, int width, int height, int (*pattern)(int, int));

// Sets "name=value name=value" with gst_util_set_object_arg.
void set_props(GstElement* element, const char* props);

// Field checks.
bool has_uint64(const GstStructure* s, const char* field, guint64* value = nullptr);
bool has_double(const GstStructure* s, const char* field, double* value = nullptr);
// The nick of an enum property's current value ("" without the property, "?" for an unknown value).
std::string enum_nick(GstElement* element, const char* property);

// YUV caps without colorimetry are limited range (GStreamer's default), and the
// element scores their luma stretched to full range (expand_limited_range()):
// what a code value v reads as then, and whether `format` is such a format.
int stretched_luma(int v);
bool is_yuv_format(const char* format);

}  // namespace nae_test
