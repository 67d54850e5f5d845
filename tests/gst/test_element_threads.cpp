// Property writes from many threads while frames flow (issue 7, item 3):
// four threads write random valid values to every writable property of
// noiseawareae (metric and controller parameters, mode, controller, camera,
// limits, ROI, ...) and one reads every property, while camsimsrc streams
// through the element in control mode.  Then the main thread puts every
// property back to its default, reads the values back, and the closed loop
// must still converge.  Run it under ThreadSanitizer too (docs/testing.md).
#include <atomic>
#include <cmath>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "test_element_hostile_util.h"

namespace {

using nae_test::Collected;

// Writable properties of our own (not GstObject's name/parent).
std::vector<GParamSpec*> writable_properties(GstElement* e) {
  guint n = 0;
  GParamSpec** all = g_object_class_list_properties(G_OBJECT_GET_CLASS(e), &n);
  std::vector<GParamSpec*> out;
  for (guint i = 0; i < n; ++i) {
    const std::string name = all[i]->name;
    if ((all[i]->flags & G_PARAM_WRITABLE) == 0 || name == "name" || name == "parent") continue;
    out.push_back(all[i]);
  }
  g_free(all);
  return out;
}

// A random value the pspec accepts: its bounds, its default, or in between.
void random_value(GParamSpec* p, std::mt19937& rng, GValue* v) {
  g_value_init(v, G_PARAM_SPEC_VALUE_TYPE(p));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int pick = static_cast<int>(rng() % 4);
  auto choose = [&](double lo, double hi, double def) {
    switch (pick) {
      case 0: return lo;
      case 1: return hi;
      case 2: return def;
      default: return lo + (hi - lo) * u(rng);
    }
  };
  if (G_IS_PARAM_SPEC_DOUBLE(p)) {
    auto* d = G_PARAM_SPEC_DOUBLE(p);
    g_value_set_double(v, choose(d->minimum, d->maximum, d->default_value));
  } else if (G_IS_PARAM_SPEC_UINT(p)) {
    auto* d = G_PARAM_SPEC_UINT(p);
    g_value_set_uint(v, static_cast<guint>(choose(d->minimum, d->maximum, d->default_value)));
  } else if (G_IS_PARAM_SPEC_UINT64(p)) {
    auto* d = G_PARAM_SPEC_UINT64(p);
    // Up to 1 s: a larger interval just silences the messages for the rest of the run.
    g_value_set_uint64(v, static_cast<guint64>(choose(0, 1e9, static_cast<double>(d->default_value))));
  } else if (G_IS_PARAM_SPEC_INT(p)) {
    auto* d = G_PARAM_SPEC_INT(p);
    g_value_set_int(v, static_cast<gint>(choose(d->minimum, d->maximum, d->default_value)));
  } else if (G_IS_PARAM_SPEC_BOOLEAN(p)) {
    g_value_set_boolean(v, rng() % 2);
  } else if (G_IS_PARAM_SPEC_ENUM(p)) {
    GEnumClass* k = G_PARAM_SPEC_ENUM(p)->enum_class;
    g_value_set_enum(v, k->values[rng() % k->n_values].value);
  } else if (G_IS_PARAM_SPEC_STRING(p)) {
    static const char* const kStrings[] = {nullptr, "cam", "nosuch", "exposure-time", "gain", ""};
    g_value_set_string(v, kStrings[rng() % 6]);
  } else {
    g_param_value_set_default(p, v);
  }
}

class Threads : public nae_test::PipelineTest {};

TEST_F(Threads, ManyWritersOfEveryPropertyWhileStreaming) {
  if (!have("camsimsrc")) GTEST_SKIP() << "camsimsrc not built";
  parse("camsimsrc name=cam is-live=false exposure-time=300 gain=12 ! "
        "video/x-raw,format=GRAY8,width=160,height=120,framerate=30/1 ! noiseawareae name=ae "
        "interval=0 ! fakesink name=sink sync=false");
  GstElement* ae = by_name("ae");
  const std::vector<GParamSpec*> props = writable_properties(ae);
  ASSERT_GT(props.size(), 40u) << "expected every metric and controller parameter";
  const gint64 t0 = g_get_monotonic_time();
  ASSERT_TRUE(set_state(GST_STATE_PLAYING));

  std::atomic<bool> stop{false};
  std::atomic<unsigned long> writes{0}, reads{0};
  std::vector<std::thread> threads;
  for (unsigned t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      std::mt19937 rng(1000 + t);
      while (!stop.load()) {
        GParamSpec* p = props[rng() % props.size()];
        GValue v = G_VALUE_INIT;
        random_value(p, rng, &v);
        g_object_set_property(G_OBJECT(ae), p->name, &v);
        g_value_unset(&v);
        ++writes;
      }
    });
  threads.emplace_back([&] {
    guint n = 0;
    GParamSpec** all = g_object_class_list_properties(G_OBJECT_GET_CLASS(ae), &n);
    while (!stop.load()) {
      for (guint i = 0; i < n; ++i) {
        if ((all[i]->flags & G_PARAM_READABLE) == 0) continue;
        GValue v = G_VALUE_INIT;
        g_value_init(&v, G_PARAM_SPEC_VALUE_TYPE(all[i]));
        g_object_get_property(G_OBJECT(ae), all[i]->name, &v);
        if (G_VALUE_HOLDS_DOUBLE(&v)) {
          EXPECT_TRUE(std::isfinite(g_value_get_double(&v))) << all[i]->name;
        }
        g_value_unset(&v);
        ++reads;
      }
    }
    g_free(all);
  });

  // Frames must keep flowing while the writers hammer the element (counted
  // at the sink: the writers may switch the messages off at times).
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline_), "sink");
  GstPad* sinkpad = gst_element_get_static_pad(sink, "sink");
  struct SinkCount {
    std::atomic<unsigned> buffers{0};
    std::atomic<guint64> last_pts{0};
  } at_sink;
  std::atomic<unsigned>& buffers = at_sink.buffers;
  gst_pad_add_probe(sinkpad, GST_PAD_PROBE_TYPE_BUFFER,
                    [](GstPad*, GstPadProbeInfo* info, gpointer data) {
                      auto* n = static_cast<SinkCount*>(data);
                      const GstClockTime pts = GST_BUFFER_PTS(GST_PAD_PROBE_INFO_BUFFER(info));
                      if (GST_CLOCK_TIME_IS_VALID(pts)) n->last_pts = pts;
                      ++n->buffers;
                      return GST_PAD_PROBE_OK;
                    },
                    &at_sink, nullptr);
  gst_object_unref(sinkpad);
  gst_object_unref(sink);
  Collected c;
  const bool flowed = wait_for(&c, [&](const Collected&) { return buffers.load() >= 400; }, 120.0);
  stop = true;
  for (auto& th : threads) th.join();
  const double writers_s = static_cast<double>(g_get_monotonic_time() - t0) / 1e6;
  RecordProperty("writers_s", std::to_string(writers_s));
  ASSERT_TRUE(flowed) << "frames stalled under concurrent writes (" << writes << " writes)";
  EXPECT_GT(writes.load(), 1000u);
  EXPECT_GT(reads.load(), 100u);
  EXPECT_TRUE(c.errors.empty()) << c.errors[0];
  for (auto* s : c.named("noiseawareae")) ASSERT_TRUE(nae_test::finite_message(s));

  // Back to the defaults (every frame message again) and read back.
  for (GParamSpec* p : props) {
    GValue v = G_VALUE_INIT;
    g_value_init(&v, G_PARAM_SPEC_VALUE_TYPE(p));
    g_param_value_set_default(p, &v);
    g_object_set_property(G_OBJECT(ae), p->name, &v);
    g_value_unset(&v);
  }
  g_object_set(ae, "interval", static_cast<guint64>(0), "alpha", 0.55, nullptr);
  for (GParamSpec* p : props) {
    GValue want = G_VALUE_INIT, got = G_VALUE_INIT;
    g_value_init(&want, G_PARAM_SPEC_VALUE_TYPE(p));
    g_value_init(&got, G_PARAM_SPEC_VALUE_TYPE(p));
    g_param_value_set_default(p, &want);
    if (std::string(p->name) == "interval") g_value_set_uint64(&want, 0);
    if (std::string(p->name) == "alpha") g_value_set_double(&want, 0.55);
    g_object_get_property(G_OBJECT(ae), p->name, &got);
    EXPECT_EQ(g_param_values_cmp(p, &want, &got), 0) << p->name << " did not read back";
    g_value_unset(&want);
    g_value_unset(&got);
  }
  double alpha = 0.0;
  g_object_get(ae, "alpha", &alpha, nullptr);
  EXPECT_DOUBLE_EQ(alpha, 0.55);

  // The loop still works: a fresh search (the limits changed) converges.  Only
  // a converged message of a frame after the reset counts: one posted while the
  // writers ran can still wait on the bus, and the actuator read below belongs
  // to the frames after it (a writer may have named a camera that is not there).
  const guint64 reset_pts = at_sink.last_pts.load();
  Collected after;
  EXPECT_TRUE(wait_for(&after, [reset_pts](const Collected& x) {
    for (const GstStructure* s : x.named("noiseawareae-converged")) {
      guint64 ts = 0;
      if (gst_structure_get_uint64(s, "timestamp", &ts) && ts > reset_pts) return true;
    }
    return false;
  }, 120.0)) << "no convergence after the writers stopped";
  for (auto* s : after.named("noiseawareae")) EXPECT_TRUE(nae_test::finite_message(s));
  EXPECT_EQ(string_prop("ae", "actuator"), "properties");
  // Rate limit: four warnings freely, then one new text per 5 s at most.
  const double elapsed_s = static_cast<double>(g_get_monotonic_time() - t0) / 1e6;
  const int warnings = nae_test::warnings_from(c, "ae") + nae_test::warnings_from(after, "ae");
  EXPECT_LE(warnings, 4 + 1 + static_cast<int>(elapsed_s / 5.0)) << nae_test::all_warnings(c);
  gst_object_unref(ae);
}

}  // namespace
