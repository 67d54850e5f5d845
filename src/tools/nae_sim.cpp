// nae-sim: closed-loop run of the camera simulator with an exposure controller, or a
// metric surface sweep (--sweep).  Output: JSON lines; the last line is a summary.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "control/make_controller.hpp"
#include "metric/quality_metric.hpp"
#include "nae_sim_bench.hpp"
#include "sim/camera_simulator.hpp"
#include "sim/evaluation.hpp"

namespace {

using namespace nae;
using namespace nae::sim;

struct Options {
  std::string scene;
  std::uint64_t seed = 1;
  unsigned delay = 2;
  double start_exposure_us = 1000.0;
  double start_gain_db = 0.0;
  ControlLimits limits;
  std::string metric = "noise-aware";
  std::string noise_method = "masked";
  std::string controller = "noise-aware";
  unsigned frames = 300;
  int width = 320;
  int height = 240;
  int channels = 1;
  double brightness = 8.0;
  double illumination = 1.0;
  long step_frame = -1;          // --illumination-step FRAME:FACTOR
  double step_factor = 1.0;
  double frame_interval_us = 33333.0;
  double blur_px_per_s = 0.0;
  double flicker_hz = 0.0;
  double flicker_depth = 0.0;
  unsigned settle = 0;
  unsigned average = 1;
  unsigned polish = 1;
  unsigned confirms = 3;
  unsigned max_evaluations = 30;
  bool sweep = false;
  unsigned sweep_exposures = 41;
  unsigned sweep_gains = 25;
  unsigned sweep_seeds = 3;
  std::string surface_csv;
  std::vector<ExposureGain> score_at;  // --score-at US:DB (repeatable)
  bool quiet = false;
  unsigned stop_after = 0;
  unsigned bench_scenes = 0;     // --bench N: N procedural scenes x --bench-starts
  unsigned bench_starts = 2;
  std::vector<std::string> bench_files;
  std::vector<std::string> bench_controllers;
  bool bench_issue_starts = false;
  unsigned bench_parity = 0;
  unsigned bench_rescore_seeds = 24;
  SensorParams sensor;           // IMX174-like defaults; black level and response by flag
};

void usage(std::FILE* out) {
  std::fputs(
      "usage: nae-sim [options]\n"
      "  --scene FILE            photo (png/jpg) or HDR (.exr/.hdr); default procedural\n"
      "  --seed N                scene and noise seed (1)\n"
      "  --width N --height N    frame size (320x240); --channels 1|3 (1)\n"
      "  --brightness E          radiance of a white pixel, e-/us (8)\n"
      "  --illumination X        illumination factor (1)\n"
      "  --illumination-step K:F multiply illumination by F from frame K\n"
      "  --delay N               control delay in frames (2)\n"
      "  --frame-interval US     frame interval, caps exposure (33333)\n"
      "  --start-exposure US     initial exposure (1000)\n"
      "  --start-gain DB         initial gain (0)\n"
      "  --exposure-min US --exposure-max US --gain-min DB --gain-max DB   search box\n"
      "  --metric NAME           noise-aware | gradient | entropy | gradient-entropy |\n"
      "                          noise-aware-robust | mean | shim2014 | zhang2017 | kim2018\n"
      "  --noise-method NAME     masked (the paper) | pca (patch PCA)\n"
      "  --controller NAME       nelder-mead (alias noise-aware) | ladder | mean | gradient-ascent\n"
      "  --settle N --average N  frames discarded / averaged per evaluation (0 / 1)\n"
      "  --polish N --confirms N --max-evaluations N   Nelder-Mead options (1 / 3 / 30)\n"
      "  --blur PX_PER_S --flicker HZ --flicker-depth D\n"
      "  --black-level DN --black-residual DN   ADC pedestal and what the ISP leaves of it (0 0)\n"
      "  --gamma G | --linear    camera response (default sRGB)\n"
      "  --frames N              frames to run (300)\n"
      "  --stop-after N          stop N frames after convergence (0: run all)\n"
      "  --quiet                 summary line only\n"
      "  --sweep                 metric surface instead of a run\n"
      "  --sweep-exposures N --sweep-gains N --sweep-seeds N   grid (41 x 25, 3 seeds)\n"
      "  --surface-csv FILE      write the sweep surface as CSV\n"
      "  --score-at US:DB        score of one setting, averaged like a sweep point (repeatable;\n"
      "                          printed before the sweep's lines, or instead of a run)\n"
      "  --bench N               convergence statistics: N procedural scenes (dim..bright)\n"
      "  --bench-starts N        random starts per scene (2); --bench-file FILE adds a photo\n"
      "  --bench-controllers A,B run several controllers on the same scenes and starts\n"
      "  --bench-issue-starts    add issue 15's starts (200us/0dB 1ms/24dB 60ms/0dB 5ms/12dB)\n"
      "  --bench-parity odd|even procedural scenes with odd (development) or even (held-out) seeds\n"
      "  --bench-rescore-seeds N also measure gaps against the sweep's top 8 points re-scored on\n"
      "                          N unused noise seeds (24; 0: off), see docs/benchmarks.md\n",
      out);
}

bool parse_double(const char* s, double* out) {
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool parse_unsigned(const char* s, unsigned long long* out) {
  char* end = nullptr;
  if (*s == '-') return false;
  const unsigned long long v = std::strtoull(s, &end, 10);
  if (end == s || *end != '\0') return false;
  *out = v;
  return true;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::size_t from = 0;
  while (from <= s.size()) {
    const std::size_t comma = std::min(s.find(',', from), s.size());
    if (comma > from) out.push_back(s.substr(from, comma - from));
    from = comma + 1;
  }
  return out;
}

bool parse_parity(const std::string& v, unsigned* out) {
  if (v == "odd") *out = 1;
  else if (v == "even") *out = 2;
  else if (v == "all") *out = 0;
  else return false;
  return true;
}

// Returns false (after printing why) on bad arguments.
bool parse(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      usage(stdout);
      std::exit(0);
    }
    if (a == "--sweep") { o->sweep = true; continue; }
    if (a == "--quiet") { o->quiet = true; continue; }
    if (a == "--bench-issue-starts") { o->bench_issue_starts = true; continue; }
    if (a == "--linear") { o->sensor.response = ResponseCurve::Linear; continue; }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "nae-sim: unknown option or missing value: %s\n", a.c_str());
      return false;
    }
    const char* v = argv[++i];
    double d = 0.0;
    unsigned long long u = 0;
    bool ok = true;
    auto dbl = [&](double* dst) { ok = parse_double(v, &d); if (ok) *dst = d; };
    auto uns = [&](unsigned* dst) { ok = parse_unsigned(v, &u) && u <= 100000000ULL; if (ok) *dst = static_cast<unsigned>(u); };
    auto sint = [&](int* dst) { ok = parse_unsigned(v, &u) && u <= 16384ULL; if (ok) *dst = static_cast<int>(u); };
    if (a == "--scene") o->scene = v;
    else if (a == "--seed") { ok = parse_unsigned(v, &u); if (ok) o->seed = u; }
    else if (a == "--delay") uns(&o->delay);
    else if (a == "--start-exposure") dbl(&o->start_exposure_us);
    else if (a == "--start-gain") dbl(&o->start_gain_db);
    else if (a == "--exposure-min") dbl(&o->limits.exposure_min_us);
    else if (a == "--exposure-max") dbl(&o->limits.exposure_max_us);
    else if (a == "--gain-min") dbl(&o->limits.gain_min_db);
    else if (a == "--gain-max") dbl(&o->limits.gain_max_db);
    else if (a == "--metric") o->metric = v;
    else if (a == "--noise-method") o->noise_method = v;
    else if (a == "--controller") o->controller = v;
    else if (a == "--frames") uns(&o->frames);
    else if (a == "--stop-after") uns(&o->stop_after);
    else if (a == "--width") sint(&o->width);
    else if (a == "--height") sint(&o->height);
    else if (a == "--channels") sint(&o->channels);
    else if (a == "--brightness") dbl(&o->brightness);
    else if (a == "--illumination") dbl(&o->illumination);
    else if (a == "--illumination-step") {
      const char* colon = std::strchr(v, ':');
      ok = colon != nullptr;
      if (ok) {
        const std::string k(v, colon);
        ok = parse_unsigned(k.c_str(), &u) && parse_double(colon + 1, &o->step_factor) && o->step_factor >= 0.0;
        o->step_frame = static_cast<long>(u);
      }
    } else if (a == "--frame-interval") dbl(&o->frame_interval_us);
    else if (a == "--blur") dbl(&o->blur_px_per_s);
    else if (a == "--flicker") dbl(&o->flicker_hz);
    else if (a == "--flicker-depth") dbl(&o->flicker_depth);
    else if (a == "--black-level") dbl(&o->sensor.black_level_dn);
    else if (a == "--black-residual") dbl(&o->sensor.black_residual_dn);
    else if (a == "--gamma") {
      o->sensor.response = ResponseCurve::Gamma;
      dbl(&o->sensor.gamma);
    }
    else if (a == "--settle") uns(&o->settle);
    else if (a == "--average") uns(&o->average);
    else if (a == "--polish") uns(&o->polish);
    else if (a == "--confirms") uns(&o->confirms);
    else if (a == "--max-evaluations") uns(&o->max_evaluations);
    else if (a == "--sweep-exposures") uns(&o->sweep_exposures);
    else if (a == "--sweep-gains") uns(&o->sweep_gains);
    else if (a == "--sweep-seeds") uns(&o->sweep_seeds);
    else if (a == "--score-at") {
      const std::string at = v;
      const std::size_t colon = at.find(':');
      ExposureGain p;
      ok = colon != std::string::npos && parse_double(at.substr(0, colon).c_str(), &p.exposure_us) &&
           parse_double(at.substr(colon + 1).c_str(), &p.gain_db);
      if (ok) o->score_at.push_back(p);
    }
    else if (a == "--surface-csv") o->surface_csv = v;
    else if (a == "--bench") uns(&o->bench_scenes);
    else if (a == "--bench-starts") uns(&o->bench_starts);
    else if (a == "--bench-file") o->bench_files.push_back(v);
    else if (a == "--bench-controllers") o->bench_controllers = split_list(v);
    else if (a == "--bench-parity") ok = parse_parity(v, &o->bench_parity);
    else if (a == "--bench-rescore-seeds") uns(&o->bench_rescore_seeds);
    else {
      std::fprintf(stderr, "nae-sim: unknown option %s\n", a.c_str());
      return false;
    }
    if (!ok) {
      std::fprintf(stderr, "nae-sim: bad value for %s: %s\n", a.c_str(), v);
      return false;
    }
  }
  if (o->width < 8 || o->height < 8) {
    std::fprintf(stderr, "nae-sim: width and height must be >= 8\n");
    return false;
  }
  if (o->channels != 1 && o->channels != 3) {
    std::fprintf(stderr, "nae-sim: --channels must be 1 or 3\n");
    return false;
  }
  if (o->brightness < 0.0 || o->illumination < 0.0) {
    std::fprintf(stderr, "nae-sim: brightness and illumination must be >= 0\n");
    return false;
  }
  if (o->average < 1) {
    std::fprintf(stderr, "nae-sim: --average must be >= 1\n");
    return false;
  }
  return true;
}

// JSON number that is never NaN/inf.
std::string num(double v, int prec = 6) {
  if (!std::isfinite(v)) v = 0.0;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v);
  return buf;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!parse(argc, argv, &o)) {
    usage(stderr);
    return 2;
  }
  const auto kind = metric_kind_from_string(o.metric);
  if (!kind) {
    std::fprintf(stderr, "nae-sim: unknown metric '%s'\n", o.metric.c_str());
    return 2;
  }
  const auto noise_method = noise_method_from_string(o.noise_method);
  if (!noise_method) {
    std::fprintf(stderr, "nae-sim: unknown noise method '%s' (masked or pca)\n", o.noise_method.c_str());
    return 2;
  }
  MetricParams mp;
  mp.kind = *kind;
  mp.noise_method = *noise_method;
  QualityMetric metric(mp);

  if (o.bench_scenes > 0 || !o.bench_files.empty()) {
    tools::BenchOptions b;
    b.scenes = o.bench_scenes;
    b.starts = o.bench_issue_starts ? o.bench_starts : std::max(1u, o.bench_starts);  // 0: fixed starts only
    b.files = o.bench_files;
    b.width = o.width;
    b.height = o.height;
    b.delay = o.delay;
    b.frames = o.frames;
    b.limits = o.limits;
    b.frame_interval_us = o.frame_interval_us;
    b.metric = *kind;
    b.noise_method = *noise_method;
    b.controller = o.controller;
    b.controllers = o.bench_controllers;
    if (o.bench_issue_starts) b.fixed_starts = tools::issue15_starts();
    b.parity = o.bench_parity;
    b.rescore_seeds = o.bench_rescore_seeds;
    b.seed = o.seed;
    b.quiet = o.quiet;
    b.nm.settle_frames = o.settle;
    b.nm.average_frames = o.average;
    b.nm.polish_restarts = o.polish;
    b.nm.max_confirms = o.confirms;
    b.nm.max_evaluations = o.max_evaluations;
    if (!b.nm.validate().empty()) {
      std::fprintf(stderr, "nae-sim: %s\n", b.nm.validate().c_str());
      return 2;
    }
    return tools::run_bench(b);
  }

  SceneLoadOptions so;
  so.width = o.width;
  so.height = o.height;
  so.channels = o.channels;
  so.brightness_e_per_us = o.brightness;
  SceneLoadResult loaded = load_or_make_scene(o.scene, so, o.seed);
  if (!loaded.ok()) {
    std::fprintf(stderr, "nae-sim: %s\n", loaded.error.c_str());
    return 1;
  }

  SimParams sp;
  sp.delay_frames = o.delay;
  sp.frame_interval_us = o.frame_interval_us;
  sp.limits = sanitize_limits(o.limits, o.frame_interval_us);
  sp.motion_blur_px_per_s = o.blur_px_per_s;
  sp.flicker_hz = o.flicker_hz;
  sp.flicker_depth = o.flicker_depth;
  sp.illumination = o.illumination;
  sp.seed = o.seed;
  sp.initial = {o.start_exposure_us, o.start_gain_db};
  sp.sensor = o.sensor;
  const std::string perr = sp.validate();
  if (!perr.empty()) {
    std::fprintf(stderr, "nae-sim: %s\n", perr.c_str());
    return 2;
  }
  CameraSimulator sim(std::move(loaded.scene), sp);
  const PixelFormat fmt = o.channels == 3 ? PixelFormat::RGB : PixelFormat::GRAY8;

  for (const ExposureGain& at : o.score_at) {
    const SweepPoint p = score_point(sim, metric, sim.clamp(at), std::max(1u, o.sweep_seeds), fmt);
    std::printf("{\"score_at\":true,\"exposure_us\":%s,\"gain_db\":%s,\"score\":%s,\"mean\":%s,"
                "\"valid\":%s}\n",
                num(p.value.exposure_us).c_str(), num(p.value.gain_db).c_str(), num(p.score).c_str(),
                num(p.mean).c_str(), p.valid ? "true" : "false");
  }
  if (!o.score_at.empty() && !o.sweep) return 0;

  if (o.sweep) {
    SweepGrid grid;
    grid.exposures = std::max(2u, o.sweep_exposures);
    grid.gains = std::max(1u, o.sweep_gains);
    grid.seeds = std::max(1u, o.sweep_seeds);
    const SweepResult r = sweep_surface(sim, metric, grid, fmt);
    std::FILE* csv = nullptr;
    if (!o.surface_csv.empty()) {
      csv = std::fopen(o.surface_csv.c_str(), "w");
      if (!csv) {
        std::fprintf(stderr, "nae-sim: cannot write %s\n", o.surface_csv.c_str());
        return 1;
      }
      std::fputs("exposure_us,gain_db,score,gradient,entropy,noise,mean,valid\n", csv);
    }
    for (const SweepPoint& p : r.points) {
      if (!o.quiet) {
        std::printf("{\"exposure_us\":%s,\"gain_db\":%s,\"score\":%s,\"gradient\":%s,\"entropy\":%s,"
                    "\"noise\":%s,\"mean\":%s,\"valid\":%s}\n",
                    num(p.value.exposure_us).c_str(), num(p.value.gain_db).c_str(), num(p.score).c_str(),
                    num(p.gradient).c_str(), num(p.entropy).c_str(), num(p.noise).c_str(),
                    num(p.mean).c_str(), p.valid ? "true" : "false");
      }
      if (csv) {
        std::fprintf(csv, "%s,%s,%s,%s,%s,%s,%s,%d\n", num(p.value.exposure_us).c_str(),
                     num(p.value.gain_db).c_str(), num(p.score).c_str(), num(p.gradient).c_str(),
                     num(p.entropy).c_str(), num(p.noise).c_str(), num(p.mean).c_str(), p.valid ? 1 : 0);
      }
    }
    if (csv) std::fclose(csv);
    std::printf("{\"sweep\":true,\"metric\":\"%s\",\"exposures\":%u,\"gains\":%u,\"seeds\":%u,"
                "\"best_exposure_us\":%s,\"best_gain_db\":%s,\"best_score\":%s,\"min_score\":%s,"
                "\"max_score\":%s}\n",
                to_string(mp.kind), r.exposures, r.gains, grid.seeds, num(r.best.value.exposure_us).c_str(),
                num(r.best.value.gain_db).c_str(), num(r.best.score).c_str(), num(r.min_score).c_str(),
                num(r.max_score).c_str());
    return 0;
  }

  NelderMeadParams nm;
  nm.settle_frames = o.settle;
  nm.average_frames = o.average;
  nm.polish_restarts = o.polish;
  nm.max_confirms = o.confirms;
  nm.max_evaluations = o.max_evaluations;
  if (!nm.validate().empty()) {
    std::fprintf(stderr, "nae-sim: %s\n", nm.validate().c_str());
    return 2;
  }
  MeanBrightnessParams mb;
  mb.settle_frames = o.settle;
  std::unique_ptr<ExposureController> ctrl = make_controller(o.controller, sp.limits, nm, mb);
  if (!ctrl) {
    std::fprintf(stderr, "nae-sim: unknown controller '%s' (nelder-mead | noise-aware | ladder | mean | gradient-ascent)\n", o.controller.c_str());
    return 2;
  }

  LoopOptions lo;
  lo.frames = o.frames;
  lo.format = fmt;
  lo.stop_after_converged = o.stop_after;
  if (o.step_frame >= 0) {
    const long at = o.step_frame;
    const double f = o.step_factor * o.illumination;
    lo.before_frame = [at, f](std::uint64_t index, CameraSimulator& s) {
      if (static_cast<long>(index) == at) s.set_illumination(f);
    };
  }
  if (!o.quiet) {
    lo.on_frame = [](const LoopFrame& f) {
      std::printf("{\"frame\":%llu,\"exposure_us\":%s,\"gain_db\":%s,\"command_id\":%llu,\"score\":%s,"
                  "\"gradient\":%s,\"entropy\":%s,\"noise\":%s,\"mean\":%s,\"valid\":%s,\"state\":\"%s\","
                  "\"used\":%s,\"evaluations\":%u,\"illumination\":%s",
                  static_cast<unsigned long long>(f.info.index), num(f.info.applied.value.exposure_us).c_str(),
                  num(f.info.applied.value.gain_db).c_str(),
                  static_cast<unsigned long long>(f.info.applied.command_id), num(f.metric.score).c_str(),
                  num(f.metric.gradient).c_str(), num(f.metric.entropy).c_str(), num(f.metric.noise).c_str(),
                  num(f.metric.mean).c_str(), f.metric.valid ? "true" : "false", to_string(f.output.state),
                  f.output.used_frame ? "true" : "false", f.output.evaluations, num(f.info.illumination).c_str());
      if (f.output.command) {
        std::printf(",\"command_exposure_us\":%s,\"command_gain_db\":%s",
                    num(f.output.command->value.exposure_us).c_str(), num(f.output.command->value.gain_db).c_str());
      }
      std::printf("}\n");
    };
  }
  const LoopSummary s = run_closed_loop(sim, metric, *ctrl, lo);
  const SweepPoint held = score_point(sim, metric, s.final_value, 3, fmt);
  std::printf("{\"summary\":true,\"controller\":\"%s\",\"metric\":\"%s\",\"converged\":%s,"
              "\"frames_to_converge\":%ld,\"frames\":%u,\"exposure_us\":%s,\"gain_db\":%s,\"score\":%s,"
              "\"last_frame_score\":%s,\"commands\":%u,\"restarts\":%u,\"stale_frames_used\":%u,"
              "\"commands_after_converged\":%u,\"step_ns_median\":%s}\n",
              ctrl->name(), to_string(mp.kind), s.converged ? "true" : "false", s.frames_to_converge, s.frames,
              num(s.final_value.exposure_us).c_str(), num(s.final_value.gain_db).c_str(), num(held.score).c_str(),
              num(s.last_metric.score).c_str(), s.commands, s.restarts, s.stale_used,
              s.commands_after_converged, num(median(s.step_ns)).c_str());
  return 0;
}
