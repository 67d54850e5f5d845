// Per-frame work of noiseawareae.  Runs on the streaming thread (and on the
// state-change thread while nothing streams); never takes the element's
// object lock, so warnings and messages are always posted outside it.
#include "nae-engine.h"

#include <algorithm>
#include <chrono>
#include <cstdarg>
#include <cmath>

#include "control/make_controller.hpp"
#include "image/image_ops.hpp"
#include "nae-applied-meta.h"

GST_DEBUG_CATEGORY_STATIC(nae_engine_debug);
#define GST_CAT_DEFAULT nae_engine_debug

namespace nae::gst {

namespace {

double finite(double v) { return std::isfinite(v) ? v : 0.0; }

// Warnings: each distinct text once per run; after the first few, at most
// one new text per this interval, so a failing device cannot flood the bus.
constexpr gint64 kWarningIntervalUs = 5 * G_USEC_PER_SEC;
constexpr std::size_t kFreeWarnings = 4;
constexpr std::size_t kMaxWarnings = 64;

bool same_limits(const ControlLimits& a, const ControlLimits& b) {
  return a.exposure_min_us == b.exposure_min_us && a.exposure_max_us == b.exposure_max_us &&
         a.gain_min_db == b.gain_min_db && a.gain_max_db == b.gain_max_db;
}

std::string fmt(const char* format, ...) G_GNUC_PRINTF(1, 2);
std::string fmt(const char* format, ...) {
  va_list args;
  va_start(args, format);
  gchar* s = g_strdup_vprintf(format, args);
  va_end(args);
  std::string out(s ? s : "");
  g_free(s);
  return out;
}

}  // namespace

Engine::Engine(GstElement* owner) : owner_(owner) {
  static gsize once = 0;
  if (g_once_init_enter(&once)) {
    GST_DEBUG_CATEGORY_INIT(nae_engine_debug, "noiseawareae-engine", 0, "noiseawareae engine");
    g_once_init_leave(&once, 1);
  }
  rebuild_controller();
}

Engine::~Engine() {
  actuator_.reset();
  release_source();
  if (sinkpad_ != nullptr) gst_object_unref(sinkpad_);
}

void Engine::release_source() {
  if (source_ != nullptr) gst_object_unref(source_);
  source_ = nullptr;
}

void Engine::warn(const std::string& text, const std::string& key) {
  if (warned_.count(key) != 0) {
    GST_DEBUG_OBJECT(owner_, "(repeated) %s", text.c_str());
    return;
  }
  const gint64 now = g_get_monotonic_time();
  if (warned_.size() >= kMaxWarnings ||
      (warned_.size() >= kFreeWarnings && now - last_warning_us_ < kWarningIntervalUs)) {
    GST_INFO_OBJECT(owner_, "(rate-limited) %s", text.c_str());
    return;
  }
  warned_.insert(key);
  last_warning_us_ = now;
  GST_ELEMENT_WARNING(owner_, RESOURCE, SETTINGS, ("%s", text.c_str()), (nullptr));
}

void Engine::update(const Settings& settings, std::uint64_t generation) {
  const Settings old = s_;
  const bool first = !have_settings_;
  s_ = settings;
  // The mean-brightness baseline shares discard-frames with the search.
  s_.mean.settle_frames = s_.nm.settle_frames;
  // A command must get the time attribution can take (libcamera: up to
  // 4 x settle-frames + 8 frames) before the search resends it.
  if (s_.nm.command_timeout_frames != 0)
    s_.nm.command_timeout_frames = std::max(s_.nm.command_timeout_frames, 4 * s_.settle_frames + 10);
  generation_ = generation;
  have_settings_ = true;

  std::string bad;
  if (first || old.metric_serial != s_.metric_serial) {
    bad = s_.metric.validate();
    if (!bad.empty()) warn("metric parameters rejected, keeping the previous ones: " + bad);
    metric_.set_params(s_.metric);
  }

  if (first || old.controller != s_.controller) {
    rebuild_controller();
  } else {
    bad = s_.controller == ControllerKind::MeanBrightness ? s_.mean.validate()
          : s_.controller == ControllerKind::Ladder       ? ladder_params(s_, exact_tags_).validate()
                                                          : s_.nm.validate();
    if (!bad.empty()) warn("controller parameters rejected, keeping the previous ones: " + bad);
    if (auto* nm = dynamic_cast<NelderMeadController*>(controller_.get())) nm->set_params(s_.nm);
    if (auto* ls = dynamic_cast<LadderSearchController*>(controller_.get())) ls->set_params(ladder_params(s_, exact_tags_));
    if (auto* mb = dynamic_cast<MeanBrightnessController*>(controller_.get()))
      mb->set_params(s_.mean);
    if (!same_limits(old.limits, s_.limits)) apply_limits();
  }

  const HoldWatchParams w = watch_params(), cur = watch_.params();
  if (first || w.full_interval != cur.full_interval || w.warmup_frames != cur.warmup_frames ||
      w.reference_frames != cur.reference_frames || w.calm_frames != cur.calm_frames)
    watch_.set_params(w);

  // A different source description: find and classify the source again.
  if (!first && (old.camera != s_.camera || old.actuator != s_.actuator ||
                 (old.mode != s_.mode && s_.mode == Mode::Control && !actuator_))) {
    actuator_.reset();
    release_source();
    classified_ = prepared_ = degraded_ = false;
    have_pending_ = false;
  }
}

LadderSearchParams ladder_params(const Settings& s, bool exact_tags) {
  // The ladder shares the search properties whose meaning is the same for both searches.
  LadderSearchParams p;
  p.settle_frames = s.nm.settle_frames;
  // The settle-frames attribution may tag frames of new values with the old id, and it
  // follows one command at a time: repeats from the previous probe and pipelined probes
  // only when the source tags every frame with its command (the applied-controls meta).
  p.reuse_previous_frames = exact_tags;
  p.pipeline_probes = exact_tags;
  p.probe_frames = s.nm.average_frames;
  p.command_timeout_frames = s.nm.command_timeout_frames;
  p.usable_mean_min = s.nm.usable_mean_min;
  p.usable_mean_max = s.nm.usable_mean_max;
  p.usable_target_mean = s.nm.usable_target_mean;
  p.watch.change_mean = s.nm.scene_change_mean;
  p.watch.change_score = s.nm.scene_change_score;
  p.watch.change_frames = s.nm.scene_change_frames;
  p.watch.reference_frames = s.nm.reference_frames;
  return p;
}

void Engine::rebuild_controller() {
  // A new controller numbers its commands from 1 again: shift them past every
  // id already sent, so no frame of an old command can pass for a new one.
  id_offset_ = last_issued_id_;
  const char* name = s_.controller == ControllerKind::MeanBrightness ? "mean-brightness"
                     : s_.controller == ControllerKind::Ladder       ? "ladder"
                                                                     : "nelder-mead";
  controller_ = make_controller(name, s_.limits, s_.nm, s_.mean, ladder_params(s_, exact_tags_));
  apply_limits();
}

void Engine::set_video_info(const GstVideoInfo& info) {
  double interval = 0.0;
  if (GST_VIDEO_INFO_FPS_N(&info) > 0 && GST_VIDEO_INFO_FPS_D(&info) > 0)
    interval = 1e6 * GST_VIDEO_INFO_FPS_D(&info) / GST_VIDEO_INFO_FPS_N(&info);
  if (interval != frame_interval_us_) {
    frame_interval_us_ = interval;
    apply_limits();
  }
}

// The search box: the user's limits, narrowed to what the source can do and
// to the frame interval.  An axis the source cannot drive is pinned to its
// current value.
void Engine::apply_limits() {
  if (!controller_) return;
  ControlLimits l = s_.limits;
  if (actuator_ && prepared_ && !degraded_) {
    const ControlLimits r = actuator_->range();
    auto narrow = [this](double* lo, double* hi, double rlo, double rhi, bool lo_set, bool hi_set,
                         const char* what, const char* unit) {
      if (*lo > rhi || *hi < rlo) {
        warn(fmt("%s range %g..%g %s is outside what the source allows (%g..%g %s); using the "
                 "source's range",
                 what, *lo, *hi, unit, rlo, rhi, unit));
        *lo = rlo;
        *hi = rhi;
        return;
      }
      if (hi_set && *hi > rhi)
        warn(fmt("%s-max %g %s is above the source's maximum %g %s; using %g", what, *hi, unit, rhi,
                 unit, rhi));
      if (lo_set && *lo < rlo)
        warn(fmt("%s-min %g %s is below the source's minimum %g %s; using %g", what, *lo, unit, rlo,
                 unit, rlo));
      *lo = std::max(*lo, rlo);
      *hi = std::min(*hi, rhi);
    };
    if (actuator_->has_exposure())
      narrow(&l.exposure_min_us, &l.exposure_max_us, r.exposure_min_us, r.exposure_max_us,
             s_.limits_set.exposure_min, s_.limits_set.exposure_max, "exposure", "us");
    else  // pinned even when unknown (libcamerasrc 0.4 reads back 0): never search an undriven axis
      l.exposure_min_us = l.exposure_max_us = std::max(1.0, in_effect_.value.exposure_us);
    if (actuator_->has_gain())
      narrow(&l.gain_min_db, &l.gain_max_db, r.gain_min_db, r.gain_max_db, s_.limits_set.gain_min,
             s_.limits_set.gain_max, "gain", "dB");
    else
      l.gain_min_db = l.gain_max_db = in_effect_.value.gain_db;
  }
  l = sanitize_limits(response_.narrow(l), frame_interval_us_);
  if (!same_limits(l, controller_->limits())) {
    GST_INFO_OBJECT(owner_, "search box: exposure %g..%g us, gain %g..%g dB", l.exposure_min_us,
                    l.exposure_max_us, l.gain_min_db, l.gain_max_db);
    controller_->set_limits(l);
  }
}

void Engine::classify_source(GstElement* /*self*/, GstPad* sinkpad) {
  if (sinkpad_ == nullptr && sinkpad != nullptr) sinkpad_ = GST_PAD(gst_object_ref(sinkpad));
  if (s_.mode == Mode::Control && !classified_) resolve_actuator(false);
}

// Finds the source and picks its actuator.  `final`: nothing found is the
// answer (else, e.g. before linking, try again on the first frame).
void Engine::resolve_actuator(bool final) {
  actuator_.reset();
  forget_camera();
  release_source();
  prepared_ = degraded_ = false;
  std::string path;
  GstElement* source = s_.camera.empty() ? find_upstream_source(sinkpad_, &path)
                                         : find_element_by_name(owner_, s_.camera.c_str());
  if (source == nullptr) {
    if (!final) return;
    classified_ = true;
    degraded_ = true;
    warn(s_.camera.empty()
             ? std::string("no controllable source upstream (walked: ") +
                   (path.empty() ? "nothing linked" : path) + "); analysing only"
             : "camera '" + s_.camera + "' not found in the pipeline; analysing only");
    return;
  }
  classified_ = true;
  std::string why;
  actuator_ = make_actuator(source, s_.actuator, &why);
  if (!actuator_) {
    degraded_ = true;
    warn(why + "; analysing only");
  } else {
    GST_INFO_OBJECT(owner_, "driving %s with the %s actuator (path %s)",
                    GST_OBJECT_NAME(source), actuator_->kind(), path.c_str());
  }
  source_ = source;  // keeps the reference: compared on the next STREAM_START
}

void Engine::forget_camera() {
  response_.reset();  // ceilings, delays and the gain scale belong to one camera
  delay_.reset();
  gain_scale_.reset();
  learned_settle_ = 0;
}

void Engine::rebind_if_source_changed() {
  std::string path;
  GstElement* now = s_.camera.empty() ? find_upstream_source(sinkpad_, &path)
                                      : find_element_by_name(owner_, s_.camera.c_str());
  const bool same = now == source_;
  if (now != nullptr) gst_object_unref(now);
  if (same) return;
  gchar* old_name = source_ ? gst_object_get_name(GST_OBJECT(source_)) : nullptr;
  GST_INFO_OBJECT(owner_, "upstream source changed (was %s, now %s): classifying again",
                  old_name ? old_name : "none", path.empty() ? "none" : path.c_str());
  g_free(old_name);
  // Let go of the old source before anything else touches it, and start a
  // fresh search: the new camera's best point has nothing to do with the old one's.
  actuator_.reset();
  release_source();
  classified_ = prepared_ = degraded_ = false;
  have_pending_ = false;
  controls_known_ = false;
  upstream_live_ = -1;
  forget_exact_tags();
  in_effect_ = AppliedControls{};
  if (controller_) controller_->reset();
  resolve_actuator(true);
}

void Engine::check_source_range() {
  const ControlLimits r = actuator_->range();
  if (same_limits(r, source_range_)) return;
  auto axis = [](double lo0, double hi0, double lo1, double hi1, const char* what,
                 const char* unit) {
    return lo0 == lo1 && hi0 == hi1 ? std::string()
                                    : fmt("%s %g..%g %s -> %g..%g %s", what, lo0, hi0, unit, lo1,
                                          hi1, unit);
  };
  std::string change =
      (actuator_->has_exposure() ? axis(source_range_.exposure_min_us, source_range_.exposure_max_us,
                                        r.exposure_min_us, r.exposure_max_us, "exposure", "us")
                                 : std::string());
  const std::string gain = actuator_->has_gain() ? axis(source_range_.gain_min_db,
                                                        source_range_.gain_max_db, r.gain_min_db,
                                                        r.gain_max_db, "gain", "dB")
                                                 : std::string();
  if (!gain.empty()) change += (change.empty() ? "" : ", ") + gain;
  source_range_ = r;
  if (change.empty()) return;  // only an axis we do not drive moved
  warn("the source's control range changed (" + change + "); the search box follows it",
       "range-changed");
  apply_limits();
}

bool Engine::prepare_actuator() {
  prepared_ = true;
  const ActuatorStatus st = actuator_->prepare();
  if (!actuator_->has_exposure() && !actuator_->has_gain()) {
    // One warning that says both what failed and what follows.
    degraded_ = true;
    warn((st.ok ? std::string("the ") + actuator_->kind() +
                      " source offers no usable exposure or gain control"
                : st.error) +
         "; analysing only");
    return false;
  }
  if (!st.ok) warn(st.error);
  ExposureGain now;
  controls_known_ = actuator_->read(&now);
  in_effect_ = AppliedControls{now, 0};
  // The values read back are waited for like a command: they may have been set just
  // now (prepare() switched the camera's own AE off, someone set them while the
  // stream was off) and the first frames can still show earlier ones (nae-uvc-cam's
  // first frame after a restart showed the previous run's setting).  Sources that
  // report per frame end the wait on their first frame.  Id 0 marks it: process()
  // gives the search no frame while it settles.
  pending_ = in_effect_;
  have_pending_ = controls_known_;
  frames_since_command_ = 0;
  pending_rt_ = live_running_time_now();
  reassert_due_ = false;
  source_range_ = actuator_->range();
  apply_limits();
  return true;
}

void Engine::start() {
  have_last_ = false;
  last_posted_ = true;
  last_post_time_ = GST_CLOCK_TIME_NONE;
  frames_ = 0;
  if (s_.mode == Mode::Control && !classified_) resolve_actuator(false);
}

void Engine::before_source_start() {
  if (s_.mode == Mode::Control && !classified_) resolve_actuator(false);
  if (s_.mode == Mode::Control && actuator_) actuator_->before_source_start();
}

void Engine::stop() {
  upstream_live_ = -1;
  forget_camera();
  pending_rt_ = GST_CLOCK_TIME_NONE;
  actuator_.reset();
  release_source();
  recheck_source_ = false;
  classified_ = prepared_ = degraded_ = false;
  have_pending_ = false;
  controls_known_ = false;
  forget_exact_tags();
  warned_.clear();
  if (controller_) controller_->reset();
}

void Engine::forget_exact_tags() {
  // A new source may not tag its frames: one probe at a time until one does.
  if (!exact_tags_) return;
  exact_tags_ = false;
  if (auto* ls = dynamic_cast<LadderSearchController*>(controller_.get())) ls->set_params(ladder_params(s_, false));
}

void Engine::flush() { last_post_time_ = GST_CLOCK_TIME_NONE; }

GstClockTime Engine::live_running_time_now() {
  if (upstream_live_ < 0) {
    // Asked once per run: a live source stamps buffers with their capture time.
    GstQuery* q = gst_query_new_latency();
    gboolean live = FALSE;
    if (sinkpad_ != nullptr && gst_pad_peer_query(sinkpad_, q))
      gst_query_parse_latency(q, &live, nullptr, nullptr);
    gst_query_unref(q);
    upstream_live_ = live ? 1 : 0;
  }
  if (upstream_live_ == 0) return GST_CLOCK_TIME_NONE;
  GstClock* clock = gst_element_get_clock(owner_);
  if (clock == nullptr) return GST_CLOCK_TIME_NONE;
  const GstClockTime now = gst_clock_get_time(clock);
  gst_object_unref(clock);
  const GstClockTime base = gst_element_get_base_time(owner_);
  return GST_CLOCK_TIME_IS_VALID(now) && now >= base ? now - base : GST_CLOCK_TIME_NONE;
}

bool Engine::captured_after_command(GstClockTime frame_rt) const {
  return !GST_CLOCK_TIME_IS_VALID(pending_rt_) || !GST_CLOCK_TIME_IS_VALID(frame_rt) ||
         frame_rt >= pending_rt_;
}

// Sets the command in flight once more (Actuator::commands_may_be_dropped) and
// restarts its wait: whichever of the two sets reached the camera, the frames
// captured from now on, after settle-frames, show it.  Costs one frame per command.
void Engine::reassert_command() {
  if (!reassert_due_) return;
  reassert_due_ = false;
  if (!have_pending_) return;
  ExposureGain got = pending_.value;
  // A failure here was warned about at the first apply, or will be at the next.
  if (!actuator_->apply(pending_.value, pending_.command_id, &got).ok) return;
  frames_since_command_ = 0;
  pending_rt_ = live_running_time_now();
}

// Counts a frame captured after the pending command; true once enough have passed:
// settle_now() of them and, for a timed big step, the image has shown the command
// (or it waited max_wait_frames more for it).
bool Engine::counted_frame_settles(double frame_mean) {
  ++frames_since_command_;
  const bool shown = delay_.frame(frames_since_command_, frame_mean);
  learn_delay();
  const unsigned settle = settle_now();
  if (!shown && frames_since_command_ > settle + delay_.params().max_wait_frames) delay_.give_up();
  return frames_since_command_ > settle && !delay_.waiting();
}

void Engine::learn_delay() {
  const unsigned need = delay_.needed_settle();
  if (need <= settle_now()) return;
  warn(fmt("a command showed in the image only %u frames after it (the camera's delay, or "
           "frames queued upstream), later than settle-frames=%u allows: letting %u frames pass "
           "per command from now on (measured from the image; settle-frames=%u starts with it)",
           need + 1, settle_now(), need, need),
       fmt("settle:%u", need));
  learned_settle_ = need;
}

AppliedControls Engine::attribute(GstBuffer* buffer, GstClockTime frame_rt, double frame_mean,
                                  bool* known, bool* settling) {
  const NaeAppliedControlsMeta* meta = nae_buffer_get_applied_controls_meta(buffer);
  frame_had_meta_ = meta != nullptr;
  if (meta != nullptr) {
    // The source says what it applied: exact attribution.
    in_effect_ = AppliedControls{{finite(meta->exposure_us), finite(meta->gain_db)},
                                 meta->command_id};
    controls_known_ = true;
    if (have_pending_ && meta->command_id >= pending_.command_id) have_pending_ = false;
    if (!exact_tags_) {  // from now on frames are tagged exactly: the ladder may pipeline
      exact_tags_ = true;
      if (auto* ls = dynamic_cast<LadderSearchController*>(controller_.get())) ls->set_params(ladder_params(s_, true));
    }
  } else if (have_pending_ && captured_after_command(frame_rt) &&
             counted_frame_settles(frame_mean)) {
    if (actuator_ && actuator_->readback_confirms()) {
      // Wait until the camera reports the commanded values (within the
      // sensor's quantisation), but not forever: a camera that rounds
      // differently must not stall the search.
      ExposureGain now = pending_.value;
      const bool read = actuator_->read(&now);
      const bool close = read &&
                         std::fabs(now.exposure_us - pending_.value.exposure_us) <=
                             0.05 * pending_.value.exposure_us + 1.0 &&
                         std::fabs(now.gain_db - pending_.value.gain_db) <= 0.2;
      if (close || frames_since_command_ > 4 * settle_now() + 8) {
        in_effect_ = AppliedControls{read ? now : pending_.value, pending_.command_id};
        have_pending_ = false;
      }
    } else {
      in_effect_ = pending_;
      have_pending_ = false;
    }
  }
  *known = controls_known_;
  // A command in flight while the source reports nothing per frame: this frame
  // may show either the old or the new values (a driver may apply them at once).
  *settling = meta == nullptr && have_pending_;
  return in_effect_;
}

void Engine::process(GstVideoFrame* frame, const GstSegment* segment, Status* status,
                     std::vector<GstStructure*>* messages) {
  ++frames_;
  const bool control = s_.mode == Mode::Control;
  if (recheck_source_) {
    recheck_source_ = false;
    if (control && classified_) rebind_if_source_changed();
  }
  if (control && !classified_) resolve_actuator(true);
  if (control && actuator_ && !prepared_ && !degraded_) prepare_actuator();

  FramePlanes planes;
  std::string why;
  if (!frame_planes(frame, s_.roi, s_.downscale, &planes, &why)) {
    // One warning for the first bad frame; a stream of them must not flood the bus.
    warn("cannot analyse this frame: " + why + " (frames like it are skipped silently)",
         "frame-layout");
    fill_status(status);
    return;
  }

  const bool time_segment = segment != nullptr && segment->format == GST_FORMAT_TIME;
  const GstClockTime pts = GST_BUFFER_PTS(frame->buffer);
  const GstClockTime frame_rt = time_segment && GST_CLOCK_TIME_IS_VALID(pts)
                                    ? gst_segment_to_running_time(segment, GST_FORMAT_TIME, pts)
                                    : GST_CLOCK_TIME_NONE;
  if (control && actuator_ && prepared_ && !degraded_) reassert_command();
  // Only while a big step waits for the image: a subsampled mean, cheap, on the
  // full-range scale of the metric's mean (the reference taken at the command).
  double watch_mean = -1.0;
  if (delay_.waiting()) {
    const ImageView& plane = planes.rgb ? planes.g : planes.luma;
    watch_mean = summarize(plane, summary_step(plane.width, plane.height)).mean;
    if (planes.limited_range && !planes.rgb) watch_mean = limited_to_full_range(watch_mean);
  }
  bool known = false, settling = false;
  AppliedControls applied = attribute(frame->buffer, frame_rt, watch_mean, &known, &settling);
  const bool controlling = control && actuator_ && prepared_ && !degraded_ && controller_;
  // Holding: converged, and the hold command confirmed for this frame.
  const bool holding = controlling && controller_->state() == ControllerState::Converged &&
                       !settling && !have_pending_;

  const auto t0 = std::chrono::steady_clock::now();
  const bool full = need_full_metric(planes, holding);
  MetricResult r = last_;
  if (full) {
    if (planes.limited_range) planes.luma = expand_limited_range(planes.luma, range_buf_);
    const auto m0 = std::chrono::steady_clock::now();
    r = planes.rgb ? metric_.evaluate_rgb(planes.r, planes.g, planes.b)
                   : metric_.evaluate(planes.luma);
    const std::chrono::duration<double, std::micro> metric_time = std::chrono::steady_clock::now() - m0;
    const ImageView& timed = planes.rgb ? planes.g : planes.luma;
    metric_cost_.add(metric_time.count(), timed.width, timed.height);
    // The core promises finite values; a frame that breaks that is not scored.
    for (double* v : {&r.gradient, &r.entropy, &r.noise, &r.score, &r.mean}) {
      if (!std::isfinite(*v)) {
        *v = 0.0;
        r.valid = false;
      }
    }
    metric_frame_ = frames_;
  }
  const auto t1 = std::chrono::steady_clock::now();
  last_analysis_ns_ = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());
  last_full_ = full;

  ControllerOutput out;
  if (controlling) check_source_range();
  if (controlling && full && known && !settling) {
    watch_response(applied, r);
    // This frame too is in the measured unit from here on (the new search starts on it).
    applied.value.gain_db *= watch_gain_scale(applied, r);
  }
  if (controlling && settling && pending_.command_id == 0) {
    // Until the values read back at the start show: no measurement for the search.
    out.state = controller_->state();
  } else if (controlling && !full) {
    // Summary-only frame of the hold: nothing new for the controller.
    out.state = controller_->state();
    out.evaluations = last_out_.evaluations;
  } else if (controlling) {
    AppliedControls local = applied;  // in this controller's id space
    local.command_id = applied.command_id > id_offset_ ? applied.command_id - id_offset_ : 0;
    out = controller_->step(FrameMeasurement{r.score, r.mean, r.valid}, local);
    if (out.command) {
      out.command->id += id_offset_;
      last_issued_id_ = std::max(last_issued_id_, out.command->id);
      ExposureGain got = out.command->value;
      const ActuatorStatus st = actuator_->apply(out.command->value, out.command->id, &got);
      // One warning per kind of failure: a device failing every frame must not flood the bus.
      if (!st.ok)
        warn(st.error + " (repeats are logged at debug level only)",
             std::string("apply:") + actuator_->kind() + ":" + st.key);
      got.exposure_us = finite(got.exposure_us);
      got.gain_db = finite(got.gain_db);
      // A resend of the values still in flight (the search timed out waiting for
      // them) keeps their apply time and settle count: with a deep queue upstream,
      // restarting the wait on every resend would never let the command settle.
      const bool resend = have_pending_ && same_setting(got, pending_.value);
      if (!resend) {
        // Timed only from a settled setting whose frame mean is this frame's.
        const bool from_settled =
            s_.measure_delay && !have_pending_ && controls_known_ && !frame_had_meta_ && full;
        delay_.command(from_settled ? stops_between(in_effect_.value, got) : NAN, full ? r.mean : -1.0);
      }
      pending_ = AppliedControls{got, out.command->id};
      have_pending_ = true;
      if (!resend) {
        frames_since_command_ = 0;
        pending_rt_ = live_running_time_now();
        reassert_due_ = st.ok && actuator_->commands_may_be_dropped();
      }
      controls_known_ = true;
    }
  }

  // Bookkeeping for messages and properties.
  GstBuffer* buf = frame->buffer;
  last_ = r;
  last_applied_ = applied;
  last_known_ = known;
  last_settling_ = settling;
  last_out_ = out;
  last_controlling_ = controlling;
  have_last_ = true;
  last_width_ = static_cast<unsigned>(GST_VIDEO_FRAME_WIDTH(frame));
  last_height_ = static_cast<unsigned>(GST_VIDEO_FRAME_HEIGHT(frame));
  last_pts_ = pts;
  last_duration_ = GST_BUFFER_DURATION(buf);
  last_stream_time_ = time_segment && GST_CLOCK_TIME_IS_VALID(pts)
                          ? gst_segment_to_stream_time(segment, GST_FORMAT_TIME, pts)
                          : GST_CLOCK_TIME_NONE;
  last_running_time_ = frame_rt;

  if (s_.post_messages) {
    if (out.restarted) messages->push_back(event_structure("noiseawareae-restarted"));
    // Throttle on running time (like `level`); the wall clock for untimed buffers.
    GstClockTime t = GST_CLOCK_TIME_IS_VALID(last_running_time_)
                         ? last_running_time_
                         : static_cast<GstClockTime>(g_get_monotonic_time()) * GST_USECOND;
    if (!GST_CLOCK_TIME_IS_VALID(last_post_time_) || t < last_post_time_ ||
        t - last_post_time_ >= s_.interval_ns) {
      messages->push_back(frame_structure(r));
      last_post_time_ = t;
      last_posted_ = true;
    } else {
      last_posted_ = false;
    }
    if (out.converged) messages->push_back(event_structure("noiseawareae-converged"));
  }
  fill_status(status);
}

bool Engine::final_message(Status* status, std::vector<GstStructure*>* messages) {
  if (!have_last_ || last_posted_ || !s_.post_messages) return false;
  messages->push_back(frame_structure(last_));
  last_posted_ = true;
  fill_status(status);
  return true;
}

const char* Engine::state_name() const {
  if (!last_controlling_) return "analyzing";
  return to_string(last_out_.state);
}

unsigned Engine::hold_interval_in_effect() const {
  return s_.hold_interval > 0 ? s_.hold_interval : auto_hold_interval(metric_cost_.median_us());
}

HoldWatchParams Engine::watch_params() const {
  HoldWatchParams w;
  w.full_interval = hold_interval_in_effect();
  // Nelder-Mead and the ladder (its scene watch takes the same properties) take
  // their reference from the first reference-frames frames of the hold, then
  // need a full window.
  w.warmup_frames = s_.controller != ControllerKind::MeanBrightness
                        ? s_.nm.reference_frames + s_.nm.scene_change_frames
                        : w.reference_frames;
  w.calm_frames = s_.nm.scene_change_frames;
  return w;
}

bool Engine::need_full_metric(const FramePlanes& planes, bool holding) {
  summary_ = FrameSummary{};
  if (!holding || s_.hold_interval == 1) {
    watch_.reset();
    return true;
  }
  watch_.set_full_interval(hold_interval_in_effect());  // the automatic one follows the metric's time
  const ImageView& plane = planes.rgb ? planes.g : planes.luma;
  summary_ = summarize(plane, summary_step(plane.width, plane.height));
  return watch_.observe(summary_);
}

GstStructure* Engine::frame_structure(const MetricResult& r) const {
  return gst_structure_new(
      "noiseawareae", "timestamp", G_TYPE_UINT64, static_cast<guint64>(last_pts_), "stream-time",
      G_TYPE_UINT64, static_cast<guint64>(last_stream_time_), "running-time", G_TYPE_UINT64,
      static_cast<guint64>(last_running_time_), "duration", G_TYPE_UINT64,
      static_cast<guint64>(last_duration_), "gradient", G_TYPE_DOUBLE, r.gradient, "entropy",
      G_TYPE_DOUBLE, r.entropy, "noise", G_TYPE_DOUBLE, r.noise, "score", G_TYPE_DOUBLE, r.score,
      "mean", G_TYPE_DOUBLE, r.mean, "exposure-time", G_TYPE_DOUBLE,
      last_known_ ? finite(last_applied_.value.exposure_us) : 0.0, "gain", G_TYPE_DOUBLE,
      last_known_ ? finite(last_applied_.value.gain_db) : 0.0, "state", G_TYPE_STRING, state_name(), "evaluations",
      G_TYPE_UINT, last_out_.evaluations, "analysis-time", G_TYPE_UINT64,
      static_cast<guint64>(last_analysis_ns_), "valid", G_TYPE_BOOLEAN, r.valid ? TRUE : FALSE,
      "controls-known", G_TYPE_BOOLEAN, last_known_ ? TRUE : FALSE, "settling", G_TYPE_BOOLEAN,
      last_settling_ ? TRUE : FALSE, "command-id", G_TYPE_UINT64,
      static_cast<guint64>(last_applied_.command_id), "frame", G_TYPE_UINT64,
      static_cast<guint64>(frames_), "width", G_TYPE_UINT, last_width_, "height", G_TYPE_UINT,
      last_height_, "measured", G_TYPE_STRING, last_full_ ? "full" : "summary", "metric-frame",
      G_TYPE_UINT64, static_cast<guint64>(metric_frame_), "watch-mean", G_TYPE_DOUBLE,
      summary_.step > 0 ? finite(summary_.mean) : 0.0, "watch-step", G_TYPE_UINT,
      static_cast<guint>(summary_.step), "hold-interval", G_TYPE_UINT,
      hold_interval_in_effect(), "gain-unit",
      G_TYPE_STRING, gain_unit_name(), nullptr);
}

GstStructure* Engine::event_structure(const char* name) const {
  // Converged: the held point and its score; restarted: where the new search starts.
  ExposureGain at = last_applied_.value;
  double score = last_.score;
  if (std::string(name) == "noiseawareae-converged" && controller_) {
    at = controller_->best();
    if (auto* nm = dynamic_cast<const NelderMeadController*>(controller_.get()))
      score = nm->best_score();
    if (auto* ls = dynamic_cast<const LadderSearchController*>(controller_.get()))
      score = ls->best_score();
  }
  return gst_structure_new(
      name, "timestamp", G_TYPE_UINT64, static_cast<guint64>(last_pts_), "stream-time",
      G_TYPE_UINT64, static_cast<guint64>(last_stream_time_), "running-time", G_TYPE_UINT64,
      static_cast<guint64>(last_running_time_), "exposure-time", G_TYPE_DOUBLE,
      finite(at.exposure_us), "gain", G_TYPE_DOUBLE, finite(at.gain_db), "score", G_TYPE_DOUBLE,
      finite(score), "mean", G_TYPE_DOUBLE, finite(last_.mean), "evaluations", G_TYPE_UINT,
      last_out_.evaluations, nullptr);
}

void Engine::refuse_buffer(const std::string& why) {
  warn("buffer refused: " + why + " (buffers like it are passed on unanalysed, silently)",
       "buffer-size");
}

void Engine::watch_response(const AppliedControls& applied, const MetricResult& r) {
  // Only where frames are attributed by capture time (a live upstream): counted
  // attribution through a queue shows earlier settings' frames, which look flat.
  if (frame_had_meta_ || actuator_->applied_is_read_back() || upstream_live_ != 1) return;
  const double gain_before = response_.gain_ceiling_db();
  const double exposure_before = response_.exposure_ceiling_us();
  if (!response_.add(ResponseSample{applied.value, r.mean, r.high_clip_fraction}))
    return;
  // One warning per new ceiling (each restart of the search may find a lower one).
  if (response_.gain_ceiling_db() < gain_before && actuator_->has_gain())
    warn(fmt("gain above about %.1f dB changed nothing in the image (last step %.1f to %.1f dB): "
             "this camera applies no more than that whatever its properties allow; the search "
             "box now ends there",
             response_.gain_ceiling_db(), response_.last_flat_from(), response_.last_flat_to()),
         fmt("gain-ceiling:%.1f", response_.gain_ceiling_db()));
  if (response_.exposure_ceiling_us() < exposure_before && actuator_->has_exposure())
    warn(fmt("exposure above about %.0f us changed nothing in the image (last step %.0f to %.0f "
             "us): this camera applies no more than that whatever its properties allow; the "
             "search box now ends there",
             response_.exposure_ceiling_us(), response_.last_flat_from(),
             response_.last_flat_to()),
         fmt("exposure-ceiling:%.0f", response_.exposure_ceiling_us()));
  apply_limits();
}

const char* Engine::gain_unit_name() const {
  if (!actuator_ || degraded_ || !actuator_->gain_is_coded()) return "db";
  if (actuator_->gain_scale_stated()) return "stated";
  return gain_scale_.known() ? "measured" : "assumed";
}

double Engine::watch_gain_scale(const AppliedControls& applied, const MetricResult& r) {
  // Frames attributed by capture time only (as watch_response), from a source whose
  // gain is a code of assumed size.
  if (gain_scale_.known() || !actuator_->gain_is_coded() || actuator_->gain_scale_stated() ||
      frame_had_meta_)
    return 1.0;
  if (upstream_live_ < 0) live_running_time_now();  // asks once; the first frames count too
  if (upstream_live_ != 1) return 1.0;
  GST_LOG_OBJECT(owner_, "gain scale sample: %.0f us, %.3g dB, mean %.1f, clipped %.3f / %.3f",
                 applied.value.exposure_us, applied.value.gain_db, r.mean, r.low_clip_fraction,
                 r.high_clip_fraction);
  if (!gain_scale_.add(GainScaleSample{applied.value, r.mean, r.low_clip_fraction,
                                       r.high_clip_fraction}))
    return 1.0;
  const double before = actuator_->gain_db_per_unit();
  // Within the property's range, so that stating the value warned about works.
  const double k = std::clamp(gain_scale_.scale() * before, 1e-4, 100.0) / before;
  GST_INFO_OBJECT(owner_, "gain scale measured from %zu settings: %.4g dB per code (assumed %.4g)",
                  gain_scale_.estimates().size(), k * before, before);
  // Within the measurement's own spread the assumption stands (a restart would cost more).
  if (std::fabs(k - 1.0) <= gain_scale_.params().agreement) return 1.0;
  actuator_->set_gain_db_per_unit(k * before);
  warn(fmt("the camera's gain codes measured from the frames at %.3g dB each, not the assumed "
           "%.3g (gain-db-per-unit unset): gains are in the measured unit from now on and the "
           "search starts again; set gain-db-per-unit to state the camera's step",
           k * before, before),
       "gain-scale");
  // Every dB value held is (code - minimum) x the old step: rescale, then search again.
  in_effect_.value.gain_db *= k;
  pending_.value.gain_db *= k;
  response_.reset();
  source_range_ = actuator_->range();
  rebuild_controller();
  return k;
}

void Engine::fill_status(Status* status) const {
  status->exposure_us = last_known_ ? finite(last_applied_.value.exposure_us) : 0.0;
  status->gain_db = last_known_ ? finite(last_applied_.value.gain_db) : 0.0;
  status->score = finite(last_.score);
  status->state = have_last_ ? state_name() : (s_.mode == Mode::Control ? "idle" : "analyzing");
  status->from_frame = have_last_;
  status->evaluations = last_out_.evaluations;
  status->actuator = actuator_ && !degraded_ ? actuator_->kind() : "none";
}

}  // namespace nae::gst
