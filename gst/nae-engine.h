// The per-frame work of noiseawareae, free of GObject boilerplate: settings,
// the metric, attribution of frames to commands, the controller, the
// actuator, and the bus message structures.
#pragma once

#include <gst/video/video.h>

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "actuator.h"
#include "control/controller.hpp"
#include "control/ladder_search_controller.hpp"
#include "control/mean_brightness_controller.hpp"
#include "control/nelder_mead_controller.hpp"
#include "control/delay_watch.hpp"
#include "control/gain_scale_watch.hpp"
#include "control/exposure_split.hpp"
#include "control/response_watch.hpp"
#include "metric/quality_metric.hpp"
#include "metric/hold_watch.hpp"
#include "nae-frame.h"

namespace nae::gst {

enum class Mode { Analyze = 0, Control = 1 };
// NelderMead keeps value 0 (the nick "noise-aware" of earlier versions is an alias of it).
enum class ControllerKind { NelderMead = 0, MeanBrightness = 1, Ladder = 2 };

// Everything set_property writes.  Copied whole by the streaming thread.
struct Settings {
  Mode mode = Mode::Control;
  ControllerKind controller = ControllerKind::Ladder;  // issue 15: beats NM on the bench (docs/benchmarks.md)
  std::string camera;
  ActuatorConfig actuator;
  ControlLimits limits;
  struct {
    bool exposure_min = false, exposure_max = false, gain_min = false, gain_max = false;
  } limits_set;  // set explicitly: a conflict with the source is then warned about
  unsigned settle_frames = 3;
  bool measure_delay = true;  // DelayWatch on sources that report nothing
  Roi roi;
  unsigned downscale = 1;
  bool post_messages = true;
  std::uint64_t interval_ns = 100 * GST_MSECOND;  // as `level`
  MetricParams metric;
  // Bumped by every write of a metric parameter: set_params rebuilds the 64,769-entry
  // gradient LUT, which must not run on the streaming thread for unrelated properties.
  std::uint64_t metric_serial = 0;
  NelderMeadParams nm;
  MeanBrightnessParams mean;
  // Hold state (issue 17): full metric on every n-th frame while converged,
  // a subsampled summary in between (1: every frame, as before; 0: n from the
  // measured cost of the metric, auto_hold_interval()).
  unsigned hold_interval = 0;
};

// The ladder search's parameters: the Nelder-Mead properties with the same meaning
// (discard-frames, average-frames, command-timeout-frames, usable-mean-*, scene-change-*,
// reference-frames); the rest keep LadderSearchParams' defaults.
// exact_tags: the source tags every frame with the command behind it (applied-controls meta).
LadderSearchParams ladder_params(const Settings& s, bool exact_tags = false);

// The read-only properties.
struct Status {
  double exposure_us = 0.0;
  double gain_db = 0.0;
  double score = 0.0;
  std::string state = "idle";
  bool from_frame = false;  // state was set by a frame (else it follows `mode`)
  unsigned evaluations = 0;
  std::string actuator = "none";
};

// Table of the core's metric and controller parameters as properties.
void table_install(GObjectClass* klass, guint first_id, GParamFlags flags);
bool table_set(Settings& s, guint index, const GValue* value);
bool table_get(const Settings& s, guint index, GValue* value);

class Engine {
 public:
  explicit Engine(GstElement* owner);
  ~Engine();

  std::uint64_t generation() const { return generation_; }
  void update(const Settings& settings, std::uint64_t generation);
  void set_video_info(const GstVideoInfo& info);

  // NULL->READY: find and classify the source (no device access).
  void classify_source(GstElement* self, GstPad* sinkpad);
  void start();
  // READY -> PAUSED, before upstream starts: the actuator's pre-start settings.
  void before_source_start();
  void stop();
  void flush();
  // A new stream starts (STREAM_START): the upstream source may have been
  // replaced while running; checked on the next frame.
  void stream_started() { recheck_source_ = true; }

  void process(GstVideoFrame* frame, const GstSegment* segment, Status* status,
               std::vector<GstStructure*>* messages);
  // A buffer that cannot be mapped as a frame of the negotiated caps (too
  // small, or a video meta that does not fit): one warning per run.
  void refuse_buffer(const std::string& why);
  // EOS: the last frame's message when throttling held it back.
  bool final_message(Status* status, std::vector<GstStructure*>* messages);

 private:
  void resolve_actuator(bool final);
  // The source upstream now differs from the classified one: bind to it (or degrade).
  void rebind_if_source_changed();
  void release_source();
  // The source's range moved (e.g. a driver changed its exposure limits): re-narrow the box.
  void check_source_range();
  const char* state_name() const;
  bool prepare_actuator();
  void rebuild_controller();
  void forget_exact_tags();
  void apply_limits();
  void warn(const std::string& text) { warn(text, text); }
  // Once per `key` per run (and rate-limited overall): repeats of the same
  // problem with other numbers in the text do not post again.
  void warn(const std::string& text, const std::string& key);
  // Controls in effect for this buffer; *settling: a command is in flight and unconfirmed.
  // frame_rt: the buffer's running time (GST_CLOCK_TIME_NONE when unknown).
  AppliedControls attribute(GstBuffer* buffer, GstClockTime frame_rt, double frame_mean, bool* known,
                            bool* settling);
  // Live sources only: whether a frame of running time frame_rt was captured
  // after the pending command was applied (true when either time is unknown).
  bool captured_after_command(GstClockTime frame_rt) const;
  void reassert_command();
  // The pipeline clock's running time now, when the upstream is live; else NONE.
  GstClockTime live_running_time_now();
  // Hold state: summary of this frame and whether the full metric must run on it.
  bool need_full_metric(const FramePlanes& planes, bool holding);
  HoldWatchParams watch_params() const;
  // The full-metric interval of the hold: hold-interval, or the automatic one.
  unsigned hold_interval_in_effect() const;
  GstStructure* frame_structure(const MetricResult& r) const;
  GstStructure* event_structure(const char* name) const;
  void fill_status(Status* status) const;

  GstElement* owner_;
  GstPad* sinkpad_ = nullptr;
  Settings s_;
  std::uint64_t generation_ = 0;
  bool have_settings_ = false;
  double frame_interval_us_ = 0.0;

  QualityMetric metric_;
  std::vector<std::uint8_t> range_buf_;  // limited-range luma stretched to full range
  HoldWatch watch_;
  MetricCost metric_cost_;            // times of the full metric, for hold-interval=0
  FrameSummary summary_;              // of the last frame (step 0: none taken)
  bool last_full_ = true;             // the last frame ran the full metric
  std::uint64_t metric_frame_ = 0;    // frame number the metric values in last_ come from
  std::unique_ptr<ExposureController> controller_;
  std::unique_ptr<Actuator> actuator_;
  bool classified_ = false;    // tried to find the source
  GstElement* source_ = nullptr;  // the classified source (ref), NULL when none was found
  bool recheck_source_ = false;
  ControlLimits source_range_;    // actuator_->range() when the box was last narrowed
  bool prepared_ = false;      // actuator_->prepare() done
  bool degraded_ = false;      // control mode without a controllable source
  bool warned_degraded_ = false;
  std::set<std::string> warned_;
  gint64 last_warning_us_ = 0;

  // Attribution for sources that do not report (settle-frames).
  AppliedControls in_effect_;
  AppliedControls pending_;
  bool have_pending_ = false;
  unsigned frames_since_command_ = 0;
  // Running time at which the pending command was applied (live upstream only):
  // frames captured before it (still in a queue upstream) do not count as settled.
  GstClockTime pending_rt_ = GST_CLOCK_TIME_NONE;
  bool reassert_due_ = false;  // set the pending command again on the next frame
  int upstream_live_ = -1;  // latency query answer: 1 live, 0 not, -1 not asked yet
  bool controls_known_ = false;
  bool frame_had_meta_ = false;  // the last attributed buffer carried NaeAppliedControlsMeta
  bool exact_tags_ = false;  // a frame carried the applied-controls meta
  // Sources that may clamp silently (no meta, no true read-back): ceilings learned
  // from commands that changed nothing in the image; they narrow the search box.
  ResponseWatch response_;
  // Feeds one settled, fully measured frame to response_; narrows the box when it learns.
  void watch_response(const AppliedControls& applied, const MetricResult& r);
  // Forgets what was learned about the camera (a new source, or stopped).
  void forget_camera();
  // The dB of a unitless gain code, checked against the frames while the user has not
  // stated it (Actuator::gain_is_coded); corrected once per camera.
  GainScaleWatch gain_scale_;
  // Returns the factor the gain's dB were rescaled by (1: unchanged).
  double watch_gain_scale(const AppliedControls& applied, const MetricResult& r);
  // "db" (the source's own unit), "stated", "assumed" or "measured" (messages).
  const char* gain_unit_name() const;
  // Frames the camera takes to show a command, timed on big steps (sources that report
  // nothing): a camera slower than settle-frames raises the count, never lowers it.
  DelayWatch delay_;
  unsigned learned_settle_ = 0;
  unsigned settle_now() const { return std::max(s_.settle_frames, learned_settle_); }
  void learn_delay();
  bool counted_frame_settles(double frame_mean);
  // Command ids sent to the source stay increasing across controller rebuilds.
  std::uint64_t id_offset_ = 0;
  std::uint64_t last_issued_id_ = 0;

  // Last frame, for messages and the read-only properties.
  MetricResult last_;
  AppliedControls last_applied_;
  bool have_last_ = false;
  bool last_known_ = false;
  bool last_settling_ = false;  // a command was in flight, unconfirmed, for the last frame
  bool last_controlling_ = false;
  bool last_posted_ = true;
  std::uint64_t last_analysis_ns_ = 0;
  GstClockTime last_pts_ = GST_CLOCK_TIME_NONE, last_duration_ = GST_CLOCK_TIME_NONE;
  GstClockTime last_stream_time_ = GST_CLOCK_TIME_NONE, last_running_time_ = GST_CLOCK_TIME_NONE;
  GstClockTime last_post_time_ = GST_CLOCK_TIME_NONE;
  std::uint64_t frames_ = 0;
  unsigned last_width_ = 0, last_height_ = 0;  // of the last scored frame
  ControllerOutput last_out_;
};

}  // namespace nae::gst
