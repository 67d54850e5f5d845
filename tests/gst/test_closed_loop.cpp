// Full closed loop in a real pipeline: camsimsrc ! noiseawareae ! fakesink, no
// other set-up, must converge to the optimum of the simulator's own sweep of the
// same scene (controller issue bound: final score within 2% of the sweep's score
// range below the sweep's best).
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "metric/hold_watch.hpp"
#include "metric/quality_metric.hpp"
#include "nae-applied-meta.h"
#include "sim/camera_simulator.hpp"
#include "sim/evaluation.hpp"

namespace {

constexpr int kWidth = 320;
constexpr int kHeight = 240;
constexpr int kFps = 30;

struct FrameMsg {
  guint64 timestamp = 0;
  double exposure_us = 0.0;
  double gain_db = 0.0;
  double score = 0.0;
  double gradient = 0.0, entropy = 0.0, noise = 0.0, mean = 0.0;
  std::string state;
  std::string measured;  // "full" or "summary" (hold state)
  guint64 frame = 0, metric_frame = 0;
  guint watch_step = 0;
  guint hold_interval = 0;
};

struct LoopRun {
  std::vector<FrameMsg> frames;        // "noiseawareae" messages, in order
  std::vector<std::string> events;     // names of the element's other messages
  std::vector<std::size_t> event_frames;  // frames[] size when each event arrived
  std::string error;
  double exposure_min_us = 0, exposure_max_us = 0, gain_min_db = 0, gain_max_db = 0;
  // Meta of the last buffer that reached the sink.
  bool last_meta = false;
  double last_exposure_us = 0, last_gain_db = 0;
};

GstPadProbeReturn last_meta_probe(GstPad*, GstPadProbeInfo* info, gpointer user) {
  auto* run = static_cast<LoopRun*>(user);
  if (NaeAppliedControlsMeta* m = nae_buffer_get_applied_controls_meta(GST_PAD_PROBE_INFO_BUFFER(info))) {
    run->last_meta = true;
    run->last_exposure_us = m->exposure_us;
    run->last_gain_db = m->gain_db;
  }
  return GST_PAD_PROBE_OK;
}

double get_double(GstElement* e, const char* name) {
  double v = NAN;
  if (g_object_class_find_property(G_OBJECT_GET_CLASS(e), name)) g_object_get(e, name, &v, nullptr);
  return v;
}

struct IlluminationStep {
  guint64 after_frame = 0;
  double illumination = 1.0;
  GstElement* src = nullptr;
};

// Changes the light right after buffer `after_frame` left camsimsrc (streaming thread).
GstPadProbeReturn illumination_probe(GstPad*, GstPadProbeInfo* info, gpointer user) {
  auto* step = static_cast<IlluminationStep*>(user);
  if (GST_BUFFER_OFFSET(GST_PAD_PROBE_INFO_BUFFER(info)) == step->after_frame)
    g_object_set(step->src, "illumination", step->illumination, nullptr);
  return GST_PAD_PROBE_OK;
}

LoopRun run_loop(double start_exposure_us, double start_gain_db, guint64 seed, int frames,
                 const IlluminationStep* step_in = nullptr, const std::string& props = "") {
  LoopRun run;
  const std::string desc =
      "camsimsrc name=cam is-live=false num-buffers=" + std::to_string(frames) +
      " exposure-time=" + std::to_string(start_exposure_us) + " gain=" + std::to_string(start_gain_db) +
      " seed=" + std::to_string(seed) + " ! video/x-raw,format=GRAY8,width=" + std::to_string(kWidth) +
      ",height=" + std::to_string(kHeight) + ",framerate=" + std::to_string(kFps) +
      "/1 ! noiseawareae name=ae interval=0 " + props + " ! fakesink name=sink sync=false";
  GError* err = nullptr;
  GstElement* pipeline = gst_parse_launch(desc.c_str(), &err);
  if (pipeline == nullptr || err != nullptr) {
    run.error = err ? err->message : "parse failed";
    g_clear_error(&err);
    if (pipeline) gst_object_unref(pipeline);
    return run;
  }
  IlluminationStep step;
  if (step_in != nullptr) {
    step = *step_in;
    step.src = gst_bin_get_by_name(GST_BIN(pipeline), "cam");
    GstPad* src_pad = gst_element_get_static_pad(step.src, "src");
    gst_pad_add_probe(src_pad, GST_PAD_PROBE_TYPE_BUFFER, illumination_probe, &step, nullptr);
    gst_object_unref(src_pad);
  }
  GstElement* ae = gst_bin_get_by_name(GST_BIN(pipeline), "ae");
  run.exposure_min_us = get_double(ae, "exposure-min");
  run.exposure_max_us = get_double(ae, "exposure-max");
  run.gain_min_db = get_double(ae, "gain-min");
  run.gain_max_db = get_double(ae, "gain-max");
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline), "sink");
  GstPad* pad = gst_element_get_static_pad(sink, "sink");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, last_meta_probe, &run, nullptr);
  gst_object_unref(pad);
  gst_object_unref(sink);

  GstBus* bus = gst_element_get_bus(pipeline);
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  for (;;) {
    GstMessage* msg = gst_bus_timed_pop_filtered(
        bus, 60 * GST_SECOND,
        static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR | GST_MESSAGE_ELEMENT));
    if (msg == nullptr) {
      run.error = "timeout";
      break;
    }
    if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ELEMENT) {
      const GstStructure* s = gst_message_get_structure(msg);
      if (s != nullptr && GST_MESSAGE_SRC(msg) == GST_OBJECT(ae)) {
        if (gst_structure_has_name(s, "noiseawareae")) {
          FrameMsg f;
          gst_structure_get_uint64(s, "timestamp", &f.timestamp);
          gst_structure_get_double(s, "exposure-time", &f.exposure_us);
          gst_structure_get_double(s, "gain", &f.gain_db);
          gst_structure_get_double(s, "score", &f.score);
          if (const gchar* st = gst_structure_get_string(s, "state")) f.state = st;
          if (const gchar* m = gst_structure_get_string(s, "measured")) f.measured = m;
          gst_structure_get_double(s, "gradient", &f.gradient);
          gst_structure_get_double(s, "entropy", &f.entropy);
          gst_structure_get_double(s, "noise", &f.noise);
          gst_structure_get_double(s, "mean", &f.mean);
          gst_structure_get_uint64(s, "frame", &f.frame);
          gst_structure_get_uint64(s, "metric-frame", &f.metric_frame);
          gst_structure_get_uint(s, "watch-step", &f.watch_step);
          gst_structure_get_uint(s, "hold-interval", &f.hold_interval);
          run.frames.push_back(f);
        } else {
          run.events.emplace_back(gst_structure_get_name(s));
          run.event_frames.push_back(run.frames.size());
        }
      }
      gst_message_unref(msg);
      continue;
    }
    if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
      GError* e = nullptr;
      gst_message_parse_error(msg, &e, nullptr);
      run.error = e ? e->message : "error";
      g_clear_error(&e);
    }
    gst_message_unref(msg);
    break;
  }
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(ae);
  if (step.src) gst_object_unref(step.src);
  gst_object_unref(pipeline);
  return run;
}

// The simulator camsimsrc builds with its default properties, limited to the
// element's search box, for the stateless sweep.
nae::sim::CameraSimulator reference_sim(const LoopRun& run, guint64 seed) {
  nae::sim::SceneLoadOptions opt;
  opt.width = kWidth;
  opt.height = kHeight;
  opt.channels = 1;
  opt.brightness_e_per_us = 8.0;  // camsimsrc's scene-brightness default
  nae::sim::SceneLoadResult scene = nae::sim::load_or_make_scene("", opt, seed);
  EXPECT_TRUE(scene.ok()) << scene.error;
  nae::sim::SimParams p;  // camsimsrc's sensor defaults are the simulator's
  p.frame_interval_us = 1e6 / kFps;
  p.limits.exposure_min_us = run.exposure_min_us;
  p.limits.exposure_max_us = run.exposure_max_us;
  p.limits.gain_min_db = run.gain_min_db;
  p.limits.gain_max_db = run.gain_max_db;
  p.seed = seed;
  return nae::sim::CameraSimulator(std::move(scene.scene), p);
}

struct Start {
  double exposure_us;
  double gain_db;
  guint64 seed;
};

class ClosedLoop : public ::testing::TestWithParam<Start> {
 protected:
  static void SetUpTestSuite() { gst_init(nullptr, nullptr); }
};

TEST_P(ClosedLoop, ConvergesToSweepOptimum) {
  const Start start = GetParam();
  const LoopRun run = run_loop(start.exposure_us, start.gain_db, start.seed, 300);
  ASSERT_EQ(run.error, "");
  ASSERT_GT(run.frames.size(), 100u) << "interval=0 should post one message per frame";
  ASSERT_TRUE(std::isfinite(run.exposure_min_us) && std::isfinite(run.gain_max_db))
      << "element lacks exposure-min/max, gain-min/max";

  // Converged, and the held point is what the camera really applied at the end.
  const FrameMsg& last = run.frames.back();
  EXPECT_EQ(last.state, "converged");
  bool converge_event = false;
  for (const std::string& e : run.events) converge_event |= e.find("converge") != std::string::npos;
  EXPECT_TRUE(converge_event) << "no convergence message";
  ASSERT_TRUE(run.last_meta);
  EXPECT_NEAR(run.last_exposure_us, last.exposure_us, 1e-6 * last.exposure_us + 1e-9);
  EXPECT_NEAR(run.last_gain_db, last.gain_db, 1e-9);
  // It moved off the start (dark/bright, high gain).
  EXPECT_GT(std::fabs(std::log(last.exposure_us / start.exposure_us)) +
                std::fabs(last.gain_db - start.gain_db) / 6.0,
            0.3);

  nae::sim::CameraSimulator sim = reference_sim(run, start.seed);
  nae::QualityMetric metric;  // the element's metric defaults are the paper's
  nae::sim::SweepGrid grid;
  grid.exposures = 25;
  grid.gains = 17;
  grid.seeds = 2;
  const nae::sim::SweepResult sweep = nae::sim::sweep_surface(sim, metric, grid);
  const double range = sweep.max_score - sweep.min_score;
  ASSERT_GT(range, 0.0);
  const nae::sim::SweepPoint final_point =
      nae::sim::score_point(sim, metric, nae::ExposureGain{last.exposure_us, last.gain_db}, 4);
  long converged_at = -1;
  for (const FrameMsg& f : run.frames) {
    if (f.state == "converged") {
      converged_at = static_cast<long>(f.timestamp / (GST_SECOND / kFps));
      break;
    }
  }
  std::printf("start %.0f us %.1f dB: converged at frame %ld to %.1f us %.2f dB, score %.4f; "
              "sweep best %.1f us %.2f dB score %.4f, range %.4f; gap %.2f%% of range\n",
              start.exposure_us, start.gain_db, converged_at, last.exposure_us, last.gain_db,
              final_point.score, sweep.best.value.exposure_us, sweep.best.value.gain_db,
              sweep.best.score, range, 100.0 * (sweep.best.score - final_point.score) / range);
  EXPECT_GE(final_point.score, sweep.best.score - 0.02 * range)
      << "final " << last.exposure_us << " us " << last.gain_db << " dB score " << final_point.score
      << "; sweep best " << sweep.best.value.exposure_us << " us " << sweep.best.value.gain_db
      << " dB score " << sweep.best.score << ", range [" << sweep.min_score << ", "
      << sweep.max_score << "]";
}

// A 4x brighter scene after convergence: the element restarts and converges
// again, to the optimum of the sweep at the new illumination.
TEST(ClosedLoopSceneChange, RestartsAndReconvergesAfterIlluminationStep) {
  gst_init(nullptr, nullptr);
  IlluminationStep step;
  step.after_frame = 150;
  step.illumination = 4.0;
  const LoopRun run = run_loop(150.0, 20.0, 1, 400, &step);
  ASSERT_EQ(run.error, "");
  ASSERT_GT(run.frames.size(), 300u);
  std::size_t restarts_after_step = 0, converged_before_step = 0, converged_after_restart = 0;
  for (std::size_t i = 0; i < run.events.size(); ++i) {
    const bool after = run.event_frames[i] > step.after_frame;
    if (run.events[i].find("restart") != std::string::npos && after) ++restarts_after_step;
    if (run.events[i].find("converge") != std::string::npos) {
      if (!after) ++converged_before_step;
      else if (restarts_after_step > 0) ++converged_after_restart;
    }
  }
  EXPECT_EQ(converged_before_step, 1u);
  EXPECT_GE(restarts_after_step, 1u);
  EXPECT_GE(converged_after_restart, 1u);
  const FrameMsg& last = run.frames.back();
  EXPECT_EQ(last.state, "converged");

  nae::sim::CameraSimulator sim = reference_sim(run, 1);
  sim.set_illumination(step.illumination);
  nae::QualityMetric metric;
  nae::sim::SweepGrid grid;
  grid.exposures = 25;
  grid.gains = 17;
  grid.seeds = 2;
  const nae::sim::SweepResult sweep = nae::sim::sweep_surface(sim, metric, grid);
  const double range = sweep.max_score - sweep.min_score;
  ASSERT_GT(range, 0.0);
  const nae::sim::SweepPoint final_point =
      nae::sim::score_point(sim, metric, nae::ExposureGain{last.exposure_us, last.gain_db}, 4);
  std::printf("after 4x light: %.1f us %.2f dB score %.4f; sweep best %.1f us %.2f dB score %.4f, "
              "gap %.2f%% of range\n",
              last.exposure_us, last.gain_db, final_point.score, sweep.best.value.exposure_us,
              sweep.best.value.gain_db, sweep.best.score,
              100.0 * (sweep.best.score - final_point.score) / range);
  EXPECT_GE(final_point.score, sweep.best.score - 0.02 * range);
}

// Frames from the first frame in the new light to the first restart after it,
// both counted (the restart is posted before its frame's message, so with
// event_frames[i] messages before it the restart came on frame event_frames[i] + 1;
// the first frame in the new light is buffer offset after_frame + 1, frame after_frame + 2).
std::size_t frames_to_restart(const LoopRun& run, guint64 after_frame) {
  for (std::size_t i = 0; i < run.events.size(); ++i)
    if (run.events[i] == "noiseawareae-restarted" && run.event_frames[i] > after_frame)
      return run.event_frames[i] - after_frame;
  return 0;
}

// Issue 17: the cheap hold state skips the metric on most holding frames, says so
// in the messages, and still notices a 4x light step on the same frame as the
// full metric on every frame does.
TEST(ClosedLoopHoldState, SummaryFramesAreLabelledAndTheStepIsNoticedAsFast) {
  gst_init(nullptr, nullptr);
  IlluminationStep step;
  step.after_frame = 150;
  step.illumination = 4.0;
  const LoopRun every = run_loop(150.0, 20.0, 1, 200, &step, "hold-interval=1");
  const LoopRun cheap = run_loop(150.0, 20.0, 1, 200, &step);  // default hold-interval
  ASSERT_EQ(every.error, "");
  ASSERT_EQ(cheap.error, "");
  ASSERT_GT(cheap.frames.size(), 190u);

  std::size_t summaries = 0, held = 0;
  for (std::size_t i = 0; i < cheap.frames.size(); ++i) {
    const FrameMsg& f = cheap.frames[i];
    ASSERT_EQ(f.frame, i + 1);
    if (f.measured == "full") {
      EXPECT_EQ(f.metric_frame, f.frame);
      continue;
    }
    ASSERT_EQ(f.measured, "summary") << i;
    ++summaries;
    EXPECT_EQ(f.state, "converged");
    EXPECT_GT(f.watch_step, 0u);
    // Carried over, and said to be: the values are those of frame metric-frame.
    ASSERT_GE(f.metric_frame, 1u);
    ASSERT_LT(f.metric_frame, f.frame);
    const FrameMsg& from = cheap.frames[f.metric_frame - 1];
    EXPECT_EQ(from.measured, "full");
    EXPECT_EQ(f.score, from.score);
    EXPECT_EQ(f.gradient, from.gradient);
    EXPECT_EQ(f.entropy, from.entropy);
    EXPECT_EQ(f.noise, from.noise);
    EXPECT_EQ(f.mean, from.mean);
  }
  // The default is the automatic interval: within its bounds, and no quiet stretch of
  // summary-only frames longer than the interval the messages report.
  std::size_t run_of_summaries = 0;
  for (const FrameMsg& f : cheap.frames) {
    EXPECT_GE(f.hold_interval, nae::kAutoHoldIntervalMin);
    EXPECT_LE(f.hold_interval, nae::kAutoHoldIntervalMax);
    run_of_summaries = f.measured == "summary" ? run_of_summaries + 1 : 0;
    EXPECT_LT(run_of_summaries, f.hold_interval) << "frame " << f.frame;
  }
  for (std::size_t i = 0; i < 150; ++i) held += cheap.frames[i].state == "converged" ? 1 : 0;
  ASSERT_GT(held, 40u) << "the loop must hold well before the step";
  EXPECT_GT(summaries, held / 2) << "most holding frames should skip the metric";
  for (const FrameMsg& f : every.frames) {
    EXPECT_EQ(f.measured, "full");
    EXPECT_EQ(f.watch_step, 0u);
    EXPECT_EQ(f.hold_interval, 1u);
  }

  const std::size_t every_frames = frames_to_restart(every, step.after_frame);
  const std::size_t cheap_frames = frames_to_restart(cheap, step.after_frame);
  std::printf("4x light step to restarted: %zu frames (hold-interval=1), %zu frames (default)\n",
              every_frames, cheap_frames);
  ASSERT_GT(every_frames, 0u);
  ASSERT_GT(cheap_frames, 0u);
  EXPECT_LE(cheap_frames, every_frames);
}

INSTANTIATE_TEST_SUITE_P(Starts, ClosedLoop,
                         ::testing::Values(Start{150.0, 20.0, 1},   // dark, high gain
                                           Start{120.0, 24.0, 7},   // darker, max gain
                                           Start{30000.0, 12.0, 3}  // saturated
                                           ));

}  // namespace
