// nae-gst-bench: CPU time per frame that noiseawareae adds to a real pipeline.
//
// Runs, interleaved and repeated,
//   A: videotestsrc num-buffers=N ! video/x-raw,format=F,WxH ! fakesink
//   B: videotestsrc num-buffers=N ! video/x-raw,format=F,WxH ! noiseawareae mode=analyze ! fakesink
// and reports the medians of the process CPU time per frame (clock_gettime
// CLOCK_PROCESS_CPUTIME_ID: every thread of the pipeline, so nothing the element
// does on another thread escapes), B - A (the element's added cost) and B / A.
// Both pipelines are single streaming-thread pipelines.
//
// --control (issue 17): instead, the closed loop
//   camsimsrc is-live=false ! video/x-raw,format=F,WxH ! noiseawareae mode=control ! fakesink
// with the element's own CPU time per frame taken on the streaming thread
// (CLOCK_THREAD_CPUTIME_ID between pad probes on its sink and src pads, so the
// simulated camera's rendering is excluded), split by the state after the frame
// (searching / converged), and, after --step-after holding frames, the scene
// light multiplied by --step (camsimsrc illumination): the frames from the first
// changed frame to the `noiseawareae-restarted` message are counted.
// A benchmark, not a test: it prints numbers and asserts nothing.
#include <gst/gst.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

namespace {

struct Options {
  int frames = 200;
  int reps = 7;
  int width = 1920;
  int height = 1080;
  std::vector<std::string> formats{"NV12", "GRAY8"};
  std::string pattern = "smpte";
  std::string element_props = "mode=analyze";
  // --control
  bool control = false;
  double step = 4.0;       // illumination factor of the scene change
  int step_after = 200;    // holding frames before the step
};

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double wall_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Sample {
  double cpu_ms_per_frame = 0.0;
  double wall_ms_per_frame = 0.0;
  std::vector<double> analysis_ms;  // analysis-time of the element's messages
  bool ok = false;
};

// The pipeline `desc`, or NULL after printing why not.
GstElement* parse_pipeline(const std::string& desc) {
  GError* err = nullptr;
  GstElement* pipeline = gst_parse_launch(desc.c_str(), &err);
  if (pipeline == nullptr || err != nullptr) {
    std::fprintf(stderr, "error: %s\n  in: %s\n", err ? err->message : "parse failed", desc.c_str());
    g_clear_error(&err);
    if (pipeline) gst_object_unref(pipeline);
    return nullptr;
  }
  return pipeline;
}

// Runs one pipeline to EOS; CPU time covers PLAYING..EOS (the set-up to PAUSED,
// which allocates and prerolls one frame, is excluded from both pipelines alike).
Sample run_once(const std::string& desc, int frames) {
  Sample s;
  GstElement* pipeline = parse_pipeline(desc);
  if (pipeline == nullptr) return s;
  GstBus* bus = gst_element_get_bus(pipeline);
  gst_element_set_state(pipeline, GST_STATE_PAUSED);
  gst_element_get_state(pipeline, nullptr, nullptr, 30 * GST_SECOND);
  const double c0 = cpu_seconds(), w0 = wall_seconds();
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  for (;;) {
    GstMessage* msg = gst_bus_timed_pop_filtered(
        bus, 120 * GST_SECOND,
        static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR | GST_MESSAGE_ELEMENT));
    if (msg == nullptr) {
      std::fprintf(stderr, "error: timeout in %s\n", desc.c_str());
      break;
    }
    const GstMessageType type = GST_MESSAGE_TYPE(msg);
    if (type == GST_MESSAGE_ELEMENT) {
      const GstStructure* st = gst_message_get_structure(msg);
      guint64 ns = 0;
      if (st && gst_structure_has_name(st, "noiseawareae") &&
          gst_structure_get_uint64(st, "analysis-time", &ns))
        s.analysis_ms.push_back(1e-6 * static_cast<double>(ns));
      gst_message_unref(msg);
      continue;
    }
    if (type == GST_MESSAGE_ERROR) {
      GError* e = nullptr;
      gst_message_parse_error(msg, &e, nullptr);
      std::fprintf(stderr, "error: %s\n  in: %s\n", e ? e->message : "?", desc.c_str());
      g_clear_error(&e);
    } else {
      s.ok = true;
    }
    gst_message_unref(msg);
    break;
  }
  const double c1 = cpu_seconds(), w1 = wall_seconds();
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(pipeline);
  s.cpu_ms_per_frame = 1e3 * (c1 - c0) / frames;
  s.wall_ms_per_frame = 1e3 * (w1 - w0) / frames;
  return s;
}

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double mean_of(const std::vector<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x;
  return v.empty() ? 0.0 : sum / static_cast<double>(v.size());
}

// --control: holding frames after this many of a hold count as steady state
// (the element's warm-up is reference-frames + scene-change-frames, 11 by default).
constexpr int kWarmFrames = 30;

// --control: one closed-loop run, state of the element per frame.
struct ControlRun {
  GstElement* source = nullptr;
  GstElement* element = nullptr;
  const Options* opt = nullptr;
  double t_in = 0.0;
  std::uint64_t frames = 0;       // frames that entered the element
  int holding_run = 0;            // consecutive converged frames
  std::uint64_t step_frame = 0;   // first frame rendered with the new light (0: no step yet)
  std::uint64_t restart_frame = 0;
  std::uint64_t summary_frames = 0;  // holding frames that ran the summary only
  unsigned hold_interval = 0;  // `hold-interval` of the last holding message before the step
  std::vector<double> searching_ms, holding_ms, after_step_ms;
  std::vector<double> steady_ms;  // holding frames after the first kWarmFrames of a hold
  bool ok = false;
};

GstPadProbeReturn on_element_input(GstPad*, GstPadProbeInfo*, gpointer data) {
  auto* run = static_cast<ControlRun*>(data);
  ++run->frames;
  run->t_in = thread_cpu_seconds();
  return GST_PAD_PROBE_OK;
}

GstPadProbeReturn on_element_output(GstPad*, GstPadProbeInfo*, gpointer data) {
  auto* run = static_cast<ControlRun*>(data);
  const double ms = 1e3 * (thread_cpu_seconds() - run->t_in);
  gchar* state = nullptr;
  g_object_get(run->element, "state", &state, nullptr);
  const bool holding = state != nullptr && std::string(state) == "converged";
  g_free(state);
  if (run->step_frame != 0) {
    run->after_step_ms.push_back(ms);
    return GST_PAD_PROBE_OK;
  }
  (holding ? run->holding_ms : run->searching_ms).push_back(ms);
  run->holding_run = holding ? run->holding_run + 1 : 0;
  if (run->holding_run > kWarmFrames) run->steady_ms.push_back(ms);
  if (run->holding_run >= run->opt->step_after) {
    // The next frame the source renders is the first one in the new light.
    double light = 1.0;
    g_object_get(run->source, "illumination", &light, nullptr);
    g_object_set(run->source, "illumination", light * run->opt->step, nullptr);
    run->step_frame = run->frames + 1;
  }
  return GST_PAD_PROBE_OK;
}

GstBusSyncReply on_sync_message(GstBus*, GstMessage* msg, gpointer data) {
  auto* run = static_cast<ControlRun*>(data);
  const GstStructure* st = gst_message_get_structure(msg);
  if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ELEMENT && st != nullptr) {
    // Posted from the streaming thread while the element processes frame `frames`.
    if (gst_structure_has_name(st, "noiseawareae-restarted") && run->step_frame != 0 &&
        run->restart_frame == 0)
      run->restart_frame = run->frames;
    const gchar* measured = gst_structure_get_string(st, "measured");
    if (gst_structure_has_name(st, "noiseawareae") && measured != nullptr &&
        std::string(measured) == "summary" && run->step_frame == 0)
      ++run->summary_frames;
    const gchar* state = gst_structure_get_string(st, "state");
    guint interval = 0;
    if (gst_structure_has_name(st, "noiseawareae") && state != nullptr && std::string(state) == "converged" &&
        run->step_frame == 0 && gst_structure_get_uint(st, "hold-interval", &interval))
      run->hold_interval = interval;
  }
  return GST_BUS_PASS;
}

void run_control(const Options& opt, const std::string& format, ControlRun* run) {
  // camsimsrc renders GRAY8 and packed RGB; other formats (NV12) through
  // videoconvert, whose cost the probes leave out.
  const bool native = format == "GRAY8" || format == "RGB" || format == "BGR" || format == "BGRx";
  const std::string size =
      ",width=" + std::to_string(opt.width) + ",height=" + std::to_string(opt.height);
  const std::string desc =
      "camsimsrc name=cam is-live=false num-buffers=" + std::to_string(opt.frames) +
      " ! video/x-raw,format=" + (native ? format : std::string("GRAY8")) + size +
      ",framerate=30/1 ! " +
      (native ? std::string() : "videoconvert ! video/x-raw,format=" + format + " ! ") +
      "noiseawareae name=nae mode=control " + opt.element_props +
      " ! fakesink sync=false";
  GstElement* pipeline = parse_pipeline(desc);
  if (pipeline == nullptr) return;
  run->opt = &opt;
  run->source = gst_bin_get_by_name(GST_BIN(pipeline), "cam");
  run->element = gst_bin_get_by_name(GST_BIN(pipeline), "nae");
  GstPad* sink = gst_element_get_static_pad(run->element, "sink");
  GstPad* src = gst_element_get_static_pad(run->element, "src");
  gst_pad_add_probe(sink, GST_PAD_PROBE_TYPE_BUFFER, on_element_input, run, nullptr);
  gst_pad_add_probe(src, GST_PAD_PROBE_TYPE_BUFFER, on_element_output, run, nullptr);
  gst_object_unref(sink);
  gst_object_unref(src);
  GstBus* bus = gst_element_get_bus(pipeline);
  gst_bus_set_sync_handler(bus, on_sync_message, run, nullptr);
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  GstMessage* msg = gst_bus_timed_pop_filtered(
      bus, 600 * GST_SECOND, static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  if (msg != nullptr && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError* e = nullptr;
    gst_message_parse_error(msg, &e, nullptr);
    std::fprintf(stderr, "error: %s\n  in: %s\n", e ? e->message : "?", desc.c_str());
    g_clear_error(&e);
  } else if (msg != nullptr) {
    run->ok = true;
  } else {
    std::fprintf(stderr, "error: timeout in %s\n", desc.c_str());
  }
  if (msg) gst_message_unref(msg);
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_bus_set_sync_handler(bus, nullptr, nullptr, nullptr);
  gst_object_unref(bus);
  gst_object_unref(run->source);
  gst_object_unref(run->element);
  gst_object_unref(pipeline);
}

std::string ms_or_dash(const std::vector<double>& v, bool mean) {
  if (v.empty()) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", mean ? mean_of(v) : median(v));
  return buf;
}

int bench_control(const Options& opt) {
  std::printf("nae-gst-bench --control: %dx%d, %d frames x %d repetitions, camsimsrc (procedural "
              "scene), noiseawareae mode=control %s; x%g light after %d converged frames\n",
              opt.width, opt.height, opt.frames, opt.reps, opt.element_props.c_str(), opt.step,
              opt.step_after);
  std::printf("%-6s %4s %22s %22s %20s %8s %12s %14s %9s\n", "format", "rep", "searching ms/fr (n)",
              "holding ms/fr (n)", "steady ms/fr (n)", "summary", "hold median", "step->restart",
              "interval");
  int failures = 0;
  for (const std::string& fmt : opt.formats) {
    std::vector<double> search_mean, hold_mean, steady_mean, latency;
    for (int r = 0; r < opt.reps; ++r) {
      ControlRun run;
      run_control(opt, fmt, &run);
      if (!run.ok) {
        ++failures;
        continue;
      }
      char search[40], hold[40], steady[40], lat[24] = "no step";
      std::snprintf(steady, sizeof steady, "%s (%zu)", ms_or_dash(run.steady_ms, true).c_str(),
                    run.steady_ms.size());
      std::snprintf(search, sizeof search, "%s (%zu)", ms_or_dash(run.searching_ms, true).c_str(),
                    run.searching_ms.size());
      std::snprintf(hold, sizeof hold, "%s (%zu)", ms_or_dash(run.holding_ms, true).c_str(),
                    run.holding_ms.size());
      if (run.step_frame != 0 && run.restart_frame != 0) {
        const double frames = static_cast<double>(run.restart_frame - run.step_frame + 1);
        latency.push_back(frames);
        std::snprintf(lat, sizeof lat, "%.0f frames", frames);
      } else if (run.step_frame != 0) {
        std::snprintf(lat, sizeof lat, "none in %zu", run.after_step_ms.size());
      }
      std::printf("%-6s %4d %22s %22s %20s %8llu %12s %14s %9u\n", fmt.c_str(), r + 1, search, hold,
                  steady, static_cast<unsigned long long>(run.summary_frames),
                  ms_or_dash(run.holding_ms, false).c_str(), lat, run.hold_interval);
      if (!run.searching_ms.empty()) search_mean.push_back(mean_of(run.searching_ms));
      if (!run.holding_ms.empty()) hold_mean.push_back(mean_of(run.holding_ms));
      if (!run.steady_ms.empty()) steady_mean.push_back(mean_of(run.steady_ms));
    }
    std::printf("%-6s  med %22s %22s %20s %8s %12s %14s\n", fmt.c_str(),
                ms_or_dash(search_mean, false).c_str(), ms_or_dash(hold_mean, false).c_str(),
                ms_or_dash(steady_mean, false).c_str(), "", "", latency.empty() ? "-" : (std::to_string(static_cast<int>(median(latency))) +
                                             " frames").c_str());
  }
  std::printf("ms/fr = mean element CPU per frame (CLOCK_THREAD_CPUTIME_ID, sink to src pad) over "
              "the frames in that state before the step; steady = holding frames after the first "
              "30 of a hold; summary = posted messages (throttled "
              "by `interval`) of holding frames that ran the summary only; interval = the hold's "
              "full-metric interval (messages' `hold-interval`); med = median over repetitions\n");
  return failures ? 1 : 0;
}

bool parse_size(const char* arg, int* w, int* h) {
  return std::sscanf(arg, "%dx%d", w, h) == 2 && *w > 0 && *h > 0;
}

void usage() {
  std::puts(
      "usage: nae-gst-bench [--frames N] [--reps R] [--size WxH] [--formats NV12,GRAY8,...]\n"
      "                     [--pattern videotestsrc-pattern] [--props \"noiseawareae props\"]\n"
      "                     [--control [--step F] [--step-after N]]\n"
      "--control: camsimsrc closed loop; element CPU per frame searching vs holding, and the\n"
      "           frames from a xF light step (after N converged frames) to `restarted`.\n"
      "Needs GST_PLUGIN_PATH pointing at the plugin (e.g. build/gst).");
}

}  // namespace

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  Options opt;
  bool props_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--frames" && has_value) {
      opt.frames = std::atoi(argv[++i]);
    } else if (a == "--reps" && has_value) {
      opt.reps = std::atoi(argv[++i]);
    } else if (a == "--size" && has_value) {
      if (!parse_size(argv[++i], &opt.width, &opt.height)) {
        std::fprintf(stderr, "error: --size wants WxH\n");
        return 2;
      }
    } else if (a == "--formats" && has_value) {
      opt.formats.clear();
      gchar** parts = g_strsplit(argv[++i], ",", -1);
      for (gchar** p = parts; *p; ++p)
        if (**p) opt.formats.emplace_back(*p);
      g_strfreev(parts);
    } else if (a == "--pattern" && has_value) {
      opt.pattern = argv[++i];
    } else if (a == "--props" && has_value) {
      opt.element_props = argv[++i];
      props_given = true;
    } else if (a == "--control") {
      opt.control = true;
    } else if (a == "--step" && has_value) {
      opt.step = std::atof(argv[++i]);
    } else if (a == "--step-after" && has_value) {
      opt.step_after = std::atoi(argv[++i]);
    } else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "error: unknown argument %s\n", a.c_str());
      usage();
      return 2;
    }
  }
  if (opt.frames < 1 || opt.reps < 1 || opt.formats.empty()) {
    std::fprintf(stderr, "error: need --frames >= 1, --reps >= 1 and a format\n");
    return 2;
  }
  GstElementFactory* f = gst_element_factory_find("noiseawareae");
  if (f == nullptr) {
    std::fprintf(stderr, "error: noiseawareae not found; set GST_PLUGIN_PATH=build/gst\n");
    return 1;
  }
  gst_object_unref(f);
  if (opt.control) {
    if (!props_given) opt.element_props.clear();  // not mode=analyze
    if (!(opt.step > 0.0) || opt.step_after < 1) {
      std::fprintf(stderr, "error: --step wants a factor > 0, --step-after N >= 1\n");
      return 2;
    }
    return bench_control(opt);
  }

  std::printf("nae-gst-bench: %dx%d, %d frames x %d repetitions, videotestsrc pattern=%s, "
              "noiseawareae %s\n",
              opt.width, opt.height, opt.frames, opt.reps, opt.pattern.c_str(),
              opt.element_props.c_str());
  std::printf("%-6s %14s %14s %14s %8s %16s %12s\n", "format", "without ms/fr", "with ms/fr",
              "added ms/fr", "ratio", "analysis-time ms", "with fps");
  int failures = 0;
  for (const std::string& fmt : opt.formats) {
    const std::string head = "videotestsrc num-buffers=" + std::to_string(opt.frames) +
                             " pattern=" + opt.pattern + " ! video/x-raw,format=" + fmt +
                             ",width=" + std::to_string(opt.width) +
                             ",height=" + std::to_string(opt.height) + ",framerate=60/1 ! ";
    const std::string without = head + "fakesink sync=false";
    const std::string with = head + "noiseawareae " + opt.element_props + " ! fakesink sync=false";
    std::vector<double> a_cpu, b_cpu, diff, b_wall, analysis;
    run_once(without, opt.frames);  // warm-up: caches, plugin loading, page faults
    run_once(with, opt.frames);
    for (int r = 0; r < opt.reps; ++r) {
      const Sample a = run_once(without, opt.frames);
      const Sample b = run_once(with, opt.frames);
      if (!a.ok || !b.ok) {
        ++failures;
        continue;
      }
      a_cpu.push_back(a.cpu_ms_per_frame);
      b_cpu.push_back(b.cpu_ms_per_frame);
      diff.push_back(b.cpu_ms_per_frame - a.cpu_ms_per_frame);
      b_wall.push_back(b.wall_ms_per_frame);
      analysis.insert(analysis.end(), b.analysis_ms.begin(), b.analysis_ms.end());
    }
    if (a_cpu.empty()) {
      std::printf("%-6s failed\n", fmt.c_str());
      continue;
    }
    const double ma = median(a_cpu), mb = median(b_cpu);
    const double wall = median(b_wall);
    char analysis_s[32] = "-";
    if (!analysis.empty()) std::snprintf(analysis_s, sizeof analysis_s, "%.3f", median(analysis));
    std::printf("%-6s %14.3f %14.3f %14.3f %8.2f %16s %12.1f\n", fmt.c_str(), ma, mb, median(diff),
                ma > 0 ? mb / ma : 0.0, analysis_s, wall > 0 ? 1e3 / wall : 0.0);
  }
  std::printf("added = median over repetitions of (with - without); ratio = median(with) / "
              "median(without); CPU = CLOCK_PROCESS_CPUTIME_ID\n");
  return failures ? 1 : 0;
}
