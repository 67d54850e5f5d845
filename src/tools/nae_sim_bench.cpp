#include "nae_sim_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "control/make_controller.hpp"
#include "sim/camera_simulator.hpp"
#include "sim/evaluation.hpp"
#include "sim/random.hpp"

namespace nae::tools {

namespace {

std::string num(double v) {
  if (!std::isfinite(v)) v = 0.0;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double t = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - t) + v[i + 1] * t : v[i];
}

}  // namespace

int run_bench(const BenchOptions& o) {
  using namespace nae::sim;
  MetricParams mp;
  mp.kind = o.metric;
  mp.noise_method = o.noise_method;
  QualityMetric metric(mp);
  const ControlLimits limits = sanitize_limits(o.limits, o.frame_interval_us);

  struct SceneSpec {
    std::string file;
    std::uint64_t seed;
    double brightness;
  };
  std::vector<SceneSpec> specs;
  for (unsigned i = 0; i < o.scenes; ++i) {
    // Dim to bright: 0.3 .. 30 e-/us for a white surface.
    const double t = o.scenes > 1 ? static_cast<double>(i) / (o.scenes - 1) : 0.5;
    specs.push_back({"", o.seed + i, 0.3 * std::pow(100.0, t)});
  }
  for (std::size_t i = 0; i < o.files.size(); ++i) specs.push_back({o.files[i], o.seed + 100 + i, 8.0});

  std::vector<double> frames, gaps, step_ns;
  unsigned runs = 0, converged = 0, stale = 0;
  Rng start_rng(mix_seed(o.seed, 77));
  for (const SceneSpec& spec : specs) {
    SceneLoadOptions so;
    so.width = o.width;
    so.height = o.height;
    so.brightness_e_per_us = spec.brightness;
    SceneLoadResult loaded = load_or_make_scene(spec.file, so, spec.seed);
    if (!loaded.ok()) {
      std::fprintf(stderr, "nae-sim: %s\n", loaded.error.c_str());
      return 1;
    }
    SimParams sp;
    sp.delay_frames = o.delay;
    sp.frame_interval_us = o.frame_interval_us;
    sp.limits = limits;
    sp.seed = spec.seed;
    const Scene scene = loaded.scene;
    const CameraSimulator probe(scene, sp);
    const SweepResult truth = sweep_surface(probe, metric, SweepGrid{});
    const double range = std::max(1e-9, truth.max_score - truth.min_score);
    for (unsigned s = 0; s < o.starts; ++s) {
      // Random start over the whole box, log-uniform exposure.
      const double u = start_rng.uniform();
      const double v = start_rng.uniform();
      sp.initial.exposure_us = limits.exposure_min_us * std::pow(limits.exposure_max_us / limits.exposure_min_us, u);
      sp.initial.gain_db = limits.gain_min_db + v * (limits.gain_max_db - limits.gain_min_db);
      sp.seed = mix_seed(spec.seed, s);
      CameraSimulator sim(scene, sp);
      auto ctrl = make_controller(o.controller, limits, o.nm);
      LoopOptions lo;
      lo.frames = o.frames;
      const LoopSummary r = run_closed_loop(sim, metric, *ctrl, lo);
      const SweepPoint held = score_point(probe, metric, r.final_value, SweepGrid{}.seeds);
      const double gap = (truth.best.score - held.score) / range;
      ++runs;
      if (r.converged) {
        ++converged;
        frames.push_back(static_cast<double>(r.frames_to_converge));
      }
      gaps.push_back(gap);
      stale += r.stale_used;
      step_ns.insert(step_ns.end(), r.step_ns.begin(), r.step_ns.end());
      if (!o.quiet) {
        std::printf("{\"scene\":\"%s\",\"seed\":%llu,\"brightness\":%s,\"start_exposure_us\":%s,"
                    "\"start_gain_db\":%s,\"converged\":%s,\"frames_to_converge\":%ld,\"exposure_us\":%s,"
                    "\"gain_db\":%s,\"score\":%s,\"best_exposure_us\":%s,\"best_gain_db\":%s,\"best_score\":%s,"
                    "\"gap\":%s,\"restarts\":%u,\"stale_frames_used\":%u}\n",
                    spec.file.empty() ? "procedural" : spec.file.c_str(),
                    static_cast<unsigned long long>(spec.seed), num(spec.brightness).c_str(),
                    num(sp.initial.exposure_us).c_str(), num(sp.initial.gain_db).c_str(),
                    r.converged ? "true" : "false", r.frames_to_converge, num(r.final_value.exposure_us).c_str(),
                    num(r.final_value.gain_db).c_str(), num(held.score).c_str(),
                    num(truth.best.value.exposure_us).c_str(), num(truth.best.value.gain_db).c_str(),
                    num(truth.best.score).c_str(), num(gap).c_str(), r.restarts, r.stale_used);
        std::fflush(stdout);
      }
    }
  }
  const double worst_frames = frames.empty() ? 0.0 : *std::max_element(frames.begin(), frames.end());
  const double worst_gap = gaps.empty() ? 0.0 : *std::max_element(gaps.begin(), gaps.end());
  std::printf("{\"bench\":true,\"controller\":\"%s\",\"runs\":%u,\"converged\":%u,\"delay\":%u,"
              "\"frames_median\":%s,\"frames_p90\":%s,\"frames_worst\":%s,\"gap_median\":%s,\"gap_worst\":%s,"
              "\"stale_frames_used\":%u,\"step_ns_median\":%s,\"width\":%d,\"height\":%d}\n",
              o.controller.c_str(), runs, converged, o.delay, num(percentile(frames, 0.5)).c_str(),
              num(percentile(frames, 0.9)).c_str(), num(worst_frames).c_str(), num(percentile(gaps, 0.5)).c_str(),
              num(worst_gap).c_str(), stale, num(percentile(step_ns, 0.5)).c_str(), o.width, o.height);
  return 0;
}

}  // namespace nae::tools
