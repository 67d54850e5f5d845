// Helpers of the hostile-pipeline, bad-actuation and soak tests: one pipeline
// under test, a bus reader with a watchdog, and appsrc pushing through its
// action signals (no gstreamer-app link needed).  Built on test_element_util.h.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "test_element_util.h"

namespace nae_test {

class PipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    init_gstreamer();
    ASSERT_TRUE(plugin_available()) << "noiseawareae not found: is GST_PLUGIN_PATH set?";
  }
  void TearDown() override {
    if (pipeline_ != nullptr) {
      gst_element_set_state(pipeline_, GST_STATE_NULL);
      gst_object_unref(pipeline_);
    }
  }
  static bool have(const char* factory) {
    GstElementFactory* f = gst_element_factory_find(factory);
    if (f != nullptr) gst_object_unref(f);
    return f != nullptr;
  }
  GstElement* parse(const std::string& desc) {
    GError* err = nullptr;
    pipeline_ = gst_parse_launch(desc.c_str(), &err);
    EXPECT_EQ(err, nullptr) << (err ? err->message : "");
    g_clear_error(&err);
    return pipeline_;
  }
  // New reference.
  GstElement* by_name(const char* name) const {
    return gst_bin_get_by_name(GST_BIN(pipeline_), name);
  }
  bool set_state(GstState state, double timeout_s = 20.0) {
    if (gst_element_set_state(pipeline_, state) == GST_STATE_CHANGE_FAILURE) return false;
    return gst_element_get_state(pipeline_, nullptr, nullptr,
                                 static_cast<GstClockTime>(timeout_s * GST_SECOND)) !=
           GST_STATE_CHANGE_FAILURE;
  }
  // Pops messages into `c` until `done(c)` holds, EOS or an error arrives, or
  // the watchdog (wall clock) runs out.  True when `done` held.
  template <typename Done>
  bool wait_for(Collected* c, Done done, double watchdog_s = 60.0) {
    GstBus* bus = gst_element_get_bus(pipeline_);
    const gint64 deadline = g_get_monotonic_time() + static_cast<gint64>(watchdog_s * 1e6);
    bool ok = done(*c);
    while (!ok && !c->eos && c->errors.empty() && g_get_monotonic_time() < deadline) {
      GstMessage* msg = gst_bus_timed_pop(bus, 20 * GST_MSECOND);
      if (msg != nullptr) {
        GstBus* tmp = gst_bus_new();  // drain_bus reads a bus: hand it this one message
        gst_bus_post(tmp, msg);
        drain_bus(tmp, c);
        gst_object_unref(tmp);
      }
      ok = done(*c);
    }
    gst_object_unref(bus);
    return ok;
  }
  std::string string_prop(const char* element, const char* prop) const {
    GstElement* e = by_name(element);
    gchar* v = nullptr;
    g_object_get(e, prop, &v, nullptr);
    std::string s = v ? v : "";
    g_free(v);
    gst_object_unref(e);
    return s;
  }
  GstElement* pipeline_ = nullptr;
};

// Messages of the element named `ae_name` only ("ae: text" in Collected::warnings).
inline int warnings_from(const Collected& c, const char* ae_name) {
  int n = 0;
  const std::string prefix = std::string(ae_name) + ": ";
  for (const auto& w : c.warnings)
    if (w.rfind(prefix, 0) == 0) ++n;
  return n;
}

inline std::string all_warnings(const Collected& c) {
  std::string s;
  for (const auto& w : c.warnings) s += w + "\n";
  return s;
}

// Every double field of a noiseawareae message is finite.
inline bool finite_message(const GstStructure* s) {
  for (const char* f : {"gradient", "entropy", "noise", "score", "mean", "exposure-time", "gain"})
    if (!has_double(s, f)) return false;
  return true;
}

// appsrc "push-buffer" (takes a new reference; the caller keeps its own).
inline GstFlowReturn appsrc_push(GstElement* appsrc, GstBuffer* buffer) {
  GstFlowReturn ret = GST_FLOW_ERROR;
  g_signal_emit_by_name(appsrc, "push-buffer", buffer, &ret);
  gst_buffer_unref(buffer);
  return ret;
}

inline void appsrc_caps(GstElement* appsrc, const char* format, int w, int h) {
  gchar* s = g_strdup_printf("video/x-raw,format=%s,width=%d,height=%d,framerate=30/1", format, w, h);
  GstCaps* caps = gst_caps_from_string(s);
  g_free(s);
  g_object_set(appsrc, "caps", caps, nullptr);
  gst_caps_unref(caps);
}

}  // namespace nae_test
