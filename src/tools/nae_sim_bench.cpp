#include "nae_sim_bench.hpp"

#include <algorithm>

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

struct RunFigures {
  nae::sim::LoopSummary loop;
  nae::sim::SweepPoint held;
  double gap_range = 0.0;   // (best - held) / (max - min) of the sweep
  double gap_median = 0.0;  // (best - held) / (best - median of valid points)
  nae::sim::SweepPoint held_rescored;
  double gap_range_rescored = 0.0;   // the same against the re-scored best (rescore_best)
  double gap_median_rescored = 0.0;
  double converged_mean = 0.0;
  double max_mean_ratio = 1.0;  // over frames 10.. of frame mean / converged mean
  double min_mean_ratio = 1.0;
};

struct Tally {
  std::vector<double> frames, gaps_range, gaps_median, gaps_range_rescored, gaps_median_rescored, step_ns;
  double max_ratio = 1.0, min_ratio = 1.0;
  unsigned runs = 0, converged = 0, stale = 0, within_gaps = 0, within_flash = 0, moved_after = 0;
  unsigned within_gaps_rescored = 0;
};

// The sweep's figures of one scene: the truth the runs are measured against.
struct Truth {
  nae::sim::SweepResult sweep;
  double median = 0.0;              // of valid points
  double neighbour_drop = 0.0;      // best_neighbour_drop()
  nae::sim::SweepPoint rescored;    // rescore_best(); unset when rescore_seeds is 0
};

bool within_goal(double gap_range, double gap_median) { return gap_range <= 0.02 && gap_median <= 0.10; }

double worst(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }

RunFigures run_one(nae::sim::CameraSimulator& sim, QualityMetric& metric, ExposureController& ctrl, unsigned frames,
                   const nae::sim::CameraSimulator& probe, const Truth& t, const BenchOptions& o) {
  using namespace nae::sim;
  RunFigures f;
  std::vector<double> means;
  LoopOptions lo;
  lo.frames = frames;
  lo.on_frame = [&means](const LoopFrame& fr) { means.push_back(fr.metric.mean); };
  f.loop = run_closed_loop(sim, metric, ctrl, lo);
  const SweepResult& truth = t.sweep;
  f.held = score_point(probe, metric, f.loop.final_value, SweepGrid{}.seeds);
  f.gap_range = (truth.best.score - f.held.score) / std::max(1e-9, truth.max_score - truth.min_score);
  f.gap_median = (truth.best.score - f.held.score) / std::max(1e-9, truth.best.score - t.median);
  if (o.rescore_seeds > 0) {
    const double best = t.rescored.score;
    f.held_rescored = score_point(probe, metric, f.loop.final_value, o.rescore_seeds, PixelFormat::GRAY8,
                                  rescore_first_seed);
    f.gap_range_rescored = (best - f.held_rescored.score) / std::max(1e-9, best - truth.min_score);
    f.gap_median_rescored = (best - f.held_rescored.score) / std::max(1e-9, best - t.median);
  }
  const std::size_t tail = std::min<std::size_t>(10, means.size());
  double sum = 0.0;
  for (std::size_t i = means.size() - tail; i < means.size(); ++i) sum += means[i];
  f.converged_mean = tail ? sum / static_cast<double>(tail) : 0.0;
  const double ref = std::max(1.0, f.converged_mean);
  for (std::size_t i = 10; i < means.size(); ++i) {
    f.max_mean_ratio = std::max(f.max_mean_ratio, means[i] / ref);
    f.min_mean_ratio = std::min(f.min_mean_ratio, means[i] / ref);
  }
  return f;
}

void print_summary(const std::string& name, const Tally& t, const BenchOptions& o) {
  const double worst_frames = worst(t.frames);
  const double worst_gap = worst(t.gaps_range);
  const double worst_gap_m = worst(t.gaps_median);
  std::printf("{\"bench\":true,\"controller\":\"%s\",\"runs\":%u,\"converged\":%u,\"delay\":%u,"
              "\"frames_median\":%s,\"frames_p90\":%s,\"frames_worst\":%s,\"gap_median\":%s,\"gap_worst\":%s,"
              "\"gap_vs_median_median\":%s,\"gap_vs_median_worst\":%s,\"within_both_gaps\":%u,"
              "\"mean_ratio_max\":%s,\"mean_ratio_min\":%s,\"within_flash_band\":%u,\"moved_after_converged\":%u,"
              "\"stale_frames_used\":%u,\"step_ns_median\":%s,\"width\":%d,\"height\":%d",
              name.c_str(), t.runs, t.converged, o.delay, num(percentile(t.frames, 0.5)).c_str(),
              num(percentile(t.frames, 0.9)).c_str(), num(worst_frames).c_str(),
              num(percentile(t.gaps_range, 0.5)).c_str(), num(worst_gap).c_str(),
              num(percentile(t.gaps_median, 0.5)).c_str(), num(worst_gap_m).c_str(), t.within_gaps,
              num(t.max_ratio).c_str(), num(t.min_ratio).c_str(), t.within_flash, t.moved_after, t.stale,
              num(percentile(t.step_ns, 0.5)).c_str(), o.width, o.height);
  if (o.rescore_seeds > 0)
    std::printf(",\"rescore_seeds\":%u,\"rescore_candidates\":%u,\"gap_median_rescored\":%s,\"gap_worst_rescored\":%s,"
                "\"gap_vs_median_median_rescored\":%s,\"gap_vs_median_worst_rescored\":%s,"
                "\"within_both_gaps_rescored\":%u",
                o.rescore_seeds, o.rescore_candidates, num(percentile(t.gaps_range_rescored, 0.5)).c_str(),
                num(worst(t.gaps_range_rescored)).c_str(), num(percentile(t.gaps_median_rescored, 0.5)).c_str(),
                num(worst(t.gaps_median_rescored)).c_str(), t.within_gaps_rescored);
  std::printf("}\n");
}

}  // namespace

std::vector<ExposureGain> issue15_starts() {
  return {{200.0, 0.0}, {1000.0, 24.0}, {60000.0, 0.0}, {5000.0, 12.0}};
}

int run_bench(const BenchOptions& o) {
  using namespace nae::sim;
  MetricParams mp;
  mp.kind = o.metric;
  mp.noise_method = o.noise_method;
  QualityMetric metric(mp);
  const ControlLimits limits = sanitize_limits(o.limits, o.frame_interval_us);
  const std::vector<std::string> controllers =
      o.controllers.empty() ? std::vector<std::string>{o.controller} : o.controllers;
  for (const std::string& c : controllers) {
    if (!make_controller(c)) {
      std::fprintf(stderr, "nae-sim: unknown controller '%s'\n", c.c_str());
      return 2;
    }
  }

  struct SceneSpec {
    std::string file;
    std::uint64_t seed;
    double brightness;
  };
  std::vector<SceneSpec> specs;
  for (unsigned i = 0; i < o.scenes; ++i) {
    // Dim to bright: 0.3 .. 30 e-/us for a white surface.
    const double t = o.scenes > 1 ? static_cast<double>(i) / (o.scenes - 1) : 0.5;
    const std::uint64_t seed = o.seed + i;
    if ((o.parity == 1 && seed % 2 == 0) || (o.parity == 2 && seed % 2 == 1)) continue;
    specs.push_back({"", seed, 0.3 * std::pow(100.0, t)});
  }
  for (std::size_t i = 0; i < o.files.size(); ++i) specs.push_back({o.files[i], o.seed + 100 + i, 8.0});

  std::vector<Tally> tallies(controllers.size());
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
    Truth truth;
    truth.sweep = sweep_surface(probe, metric, SweepGrid{});
    truth.median = median_valid_score(truth.sweep);
    truth.neighbour_drop = best_neighbour_drop(truth.sweep, truth.median);
    if (o.rescore_seeds > 0)
      truth.rescored = rescore_best(probe, metric, truth.sweep, o.rescore_candidates, o.rescore_seeds);
    std::vector<ExposureGain> starts = o.fixed_starts;
    for (unsigned s = 0; s < o.starts; ++s) {
      // Random start over the whole box, log-uniform exposure.
      const double u = start_rng.uniform();
      const double v = start_rng.uniform();
      starts.push_back({limits.exposure_min_us * std::pow(limits.exposure_max_us / limits.exposure_min_us, u),
                        limits.gain_min_db + v * (limits.gain_max_db - limits.gain_min_db)});
    }
    for (std::size_t s = 0; s < starts.size(); ++s) {
      sp.initial = starts[s];
      sp.seed = mix_seed(spec.seed, s);
      for (std::size_t c = 0; c < controllers.size(); ++c) {
        CameraSimulator sim(scene, sp);
        auto ctrl = make_controller(controllers[c], limits, o.nm);
        const RunFigures f = run_one(sim, metric, *ctrl, o.frames, probe, truth, o);
        const LoopSummary& r = f.loop;
        Tally& t = tallies[c];
        ++t.runs;
        if (r.converged) {
          ++t.converged;
          t.frames.push_back(static_cast<double>(r.frames_to_converge));
        }
        t.gaps_range.push_back(f.gap_range);
        t.gaps_median.push_back(f.gap_median);
        if (within_goal(f.gap_range, f.gap_median)) ++t.within_gaps;
        if (o.rescore_seeds > 0) {
          t.gaps_range_rescored.push_back(f.gap_range_rescored);
          t.gaps_median_rescored.push_back(f.gap_median_rescored);
          if (within_goal(f.gap_range_rescored, f.gap_median_rescored)) ++t.within_gaps_rescored;
        }
        if (f.max_mean_ratio <= 1.6 && f.min_mean_ratio >= 0.6) ++t.within_flash;
        if (r.commands_after_converged > 0 || r.restarts > 0) ++t.moved_after;
        t.max_ratio = std::max(t.max_ratio, f.max_mean_ratio);
        t.min_ratio = std::min(t.min_ratio, f.min_mean_ratio);
        t.stale += r.stale_used;
        t.step_ns.insert(t.step_ns.end(), r.step_ns.begin(), r.step_ns.end());
        if (o.quiet) continue;
        std::printf("{\"controller\":\"%s\",\"scene\":\"%s\",\"seed\":%llu,\"brightness\":%s,\"start_exposure_us\":%s,"
                    "\"start_gain_db\":%s,\"converged\":%s,\"frames_to_converge\":%ld,\"exposure_us\":%s,"
                    "\"gain_db\":%s,\"score\":%s,\"best_exposure_us\":%s,\"best_gain_db\":%s,\"best_score\":%s,"
                    "\"gap\":%s,\"gap_vs_median\":%s,\"converged_mean\":%s,\"mean_ratio_max\":%s,"
                    "\"mean_ratio_min\":%s,\"restarts\":%u,\"commands_after_converged\":%u,\"stale_frames_used\":%u",
                    controllers[c].c_str(), spec.file.empty() ? "procedural" : spec.file.c_str(),
                    static_cast<unsigned long long>(spec.seed), num(spec.brightness).c_str(),
                    num(sp.initial.exposure_us).c_str(), num(sp.initial.gain_db).c_str(),
                    r.converged ? "true" : "false", r.frames_to_converge, num(r.final_value.exposure_us).c_str(),
                    num(r.final_value.gain_db).c_str(), num(f.held.score).c_str(),
                    num(truth.sweep.best.value.exposure_us).c_str(), num(truth.sweep.best.value.gain_db).c_str(),
                    num(truth.sweep.best.score).c_str(), num(f.gap_range).c_str(), num(f.gap_median).c_str(),
                    num(f.converged_mean).c_str(), num(f.max_mean_ratio).c_str(), num(f.min_mean_ratio).c_str(),
                    r.restarts, r.commands_after_converged, r.stale_used);
        if (o.rescore_seeds > 0)
          std::printf(",\"score_rescored\":%s,\"best_rescored_exposure_us\":%s,\"best_rescored_gain_db\":%s,"
                      "\"best_score_rescored\":%s,\"gap_rescored\":%s,\"gap_vs_median_rescored\":%s",
                      num(f.held_rescored.score).c_str(), num(truth.rescored.value.exposure_us).c_str(),
                      num(truth.rescored.value.gain_db).c_str(), num(truth.rescored.score).c_str(),
                      num(f.gap_range_rescored).c_str(), num(f.gap_median_rescored).c_str());
        std::printf(",\"best_mean\":%s,\"best_neighbour_drop\":%s}\n", num(truth.sweep.best.mean).c_str(),
                    num(truth.neighbour_drop).c_str());
        std::fflush(stdout);
      }
    }
  }
  for (std::size_t c = 0; c < controllers.size(); ++c) print_summary(controllers[c], tallies[c], o);
  return 0;
}

}  // namespace nae::tools
