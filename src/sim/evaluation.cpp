#include "sim/evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "control/median.hpp"
#include "sim/random.hpp"

namespace nae::sim {

MetricResult evaluate_frame(QualityMetric& metric, const std::uint8_t* data, int width, int height,
                            std::ptrdiff_t stride, PixelFormat fmt) {
  switch (fmt) {
    case PixelFormat::GRAY8:
      return metric.evaluate(ImageView(data, width, height, stride, 1));
    case PixelFormat::RGB:
      return metric.evaluate_rgb(ImageView(data, width, height, stride, 3),
                                 ImageView(data + 1, width, height, stride, 3),
                                 ImageView(data + 2, width, height, stride, 3));
    case PixelFormat::BGR:
    case PixelFormat::BGRx: {
      const int ps = bytes_per_pixel(fmt);
      return metric.evaluate_rgb(ImageView(data + 2, width, height, stride, ps),
                                 ImageView(data + 1, width, height, stride, ps),
                                 ImageView(data, width, height, stride, ps));
    }
  }
  return {};
}

LoopSummary run_closed_loop(CameraSimulator& sim, QualityMetric& metric,
                            ExposureController& controller, const LoopOptions& options) {
  LoopSummary summary;
  const int bpp = bytes_per_pixel(options.format);
  const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(sim.width()) * bpp;
  std::vector<std::uint8_t> buffer(static_cast<std::size_t>(stride) * static_cast<std::size_t>(sim.height()));
  std::uint64_t last_command_id = sim.last_command_id();
  long converged_at = -1;
  summary.step_ns.reserve(options.frames);
  for (unsigned k = 0; k < options.frames; ++k) {
    if (options.before_frame) options.before_frame(sim.next_index(), sim);
    LoopFrame f;
    f.info = sim.render_next(buffer.data(), stride, options.format);
    f.metric = evaluate_frame(metric, buffer.data(), sim.width(), sim.height(), stride, options.format);
    FrameMeasurement m;
    m.score = f.metric.score;
    m.mean = f.metric.mean;
    m.valid = f.metric.valid;
    const auto t0 = std::chrono::steady_clock::now();
    f.output = controller.step(m, f.info.applied);
    const auto t1 = std::chrono::steady_clock::now();
    summary.step_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    f.stale_used = f.output.used_frame && f.info.applied.command_id != last_command_id;
    if (f.stale_used) ++summary.stale_used;
    if (f.output.command) {
      sim.command(*f.output.command);
      last_command_id = f.output.command->id;
      ++summary.commands;
      if (summary.converged && !f.output.converged) ++summary.commands_after_converged;
    }
    if (f.output.restarted) {
      ++summary.restarts;
      summary.commands_after_converged = 0;
    }
    if (f.output.converged) {
      if (!summary.converged) summary.frames_to_converge = static_cast<long>(k) + 1;
      summary.converged = true;
      converged_at = static_cast<long>(k);
      summary.commands_after_converged = 0;
    }
    summary.frames = k + 1;
    summary.last_applied = f.info.applied;
    summary.last_metric = f.metric;
    if (options.on_frame) options.on_frame(f);
    if (options.stop_after_converged > 0 && converged_at >= 0 &&
        static_cast<long>(k) - converged_at >= static_cast<long>(options.stop_after_converged))
      break;
  }
  summary.final_value = controller.best();
  return summary;
}

SweepPoint score_point(const CameraSimulator& sim, QualityMetric& metric, const ExposureGain& value,
                       unsigned seeds, PixelFormat format, unsigned first_seed) {
  const int bpp = bytes_per_pixel(format);
  const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(sim.width()) * bpp;
  std::vector<std::uint8_t> buffer(static_cast<std::size_t>(stride) * static_cast<std::size_t>(sim.height()));
  SweepPoint p;
  p.value = sim.clamp(value);
  p.valid = true;
  const unsigned n = std::max(1u, seeds);
  for (unsigned s = first_seed; s < first_seed + n; ++s) {
    sim.render(p.value, mix_seed(sim.params().seed ^ 0xabcdefULL, s), buffer.data(), stride, format);
    const MetricResult r = evaluate_frame(metric, buffer.data(), sim.width(), sim.height(), stride, format);
    p.score += r.score;
    p.gradient += r.gradient;
    p.entropy += r.entropy;
    p.noise += r.noise;
    p.mean += r.mean;
    p.valid = p.valid && r.valid;
  }
  p.score /= n;
  p.gradient /= n;
  p.entropy /= n;
  p.noise /= n;
  p.mean /= n;
  return p;
}

SweepResult sweep_surface(const CameraSimulator& sim, QualityMetric& metric, const SweepGrid& grid,
                          PixelFormat format) {
  SweepResult result;
  result.exposures = std::max(2u, grid.exposures);
  result.gains = std::max(1u, grid.gains);
  const ControlLimits& l = sim.params().limits;
  const double emin = l.exposure_min_us;
  const double emax = sim.max_exposure_us();
  for (unsigned gi = 0; gi < result.gains; ++gi) {
    const double g = result.gains == 1 ? l.gain_min_db
                                       : l.gain_min_db + (l.gain_max_db - l.gain_min_db) * gi / (result.gains - 1);
    for (unsigned ei = 0; ei < result.exposures; ++ei) {
      const double e = emin * std::pow(emax / emin, static_cast<double>(ei) / (result.exposures - 1));
      result.points.push_back(score_point(sim, metric, {e, g}, grid.seeds, format));
    }
  }
  // Range and optimum over valid points only: an invalid frame's score says nothing
  // about quality (and may be a sentinel).  All invalid: fall back to every point.
  bool any_valid = false;
  for (const SweepPoint& p : result.points) any_valid = any_valid || p.valid;
  bool first = true;
  for (const SweepPoint& p : result.points) {
    if (any_valid && !p.valid) continue;
    if (first || p.score > result.best.score) {
      result.best = p;
      result.best_index = static_cast<std::size_t>(&p - result.points.data());
    }
    result.min_score = first ? p.score : std::min(result.min_score, p.score);
    result.max_score = first ? p.score : std::max(result.max_score, p.score);
    first = false;
  }
  return result;
}

SweepPoint rescore_best(const CameraSimulator& sim, QualityMetric& metric, const SweepResult& sweep,
                        unsigned candidates, unsigned seeds, PixelFormat format) {
  std::vector<const SweepPoint*> ranked;
  for (const SweepPoint& p : sweep.points)
    if (p.valid) ranked.push_back(&p);
  if (ranked.empty())
    for (const SweepPoint& p : sweep.points) ranked.push_back(&p);
  const std::size_t k = std::min<std::size_t>(std::max(1u, candidates), ranked.size());
  std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(k), ranked.end(),
                    [](const SweepPoint* a, const SweepPoint* b) { return a->score > b->score; });
  SweepPoint best;
  for (std::size_t i = 0; i < k; ++i) {
    const SweepPoint p = score_point(sim, metric, ranked[i]->value, seeds, format, rescore_first_seed);
    if (i == 0 || p.score > best.score) best = p;
  }
  return best;
}

double median_valid_score(const SweepResult& sweep) {
  std::vector<double> v;
  for (const SweepPoint& p : sweep.points)
    if (p.valid) v.push_back(p.score);
  if (v.empty()) return sweep.min_score;
  return median_in_place(v.data(), v.size());
}

double best_neighbour_drop(const SweepResult& sweep, double median_score) {
  if (sweep.points.size() != static_cast<std::size_t>(sweep.exposures) * sweep.gains ||
      sweep.best_index >= sweep.points.size())
    return 0.0;
  const double spread = sweep.best.score - median_score;
  if (!(spread > 0.0)) return 0.0;
  const long ne = sweep.exposures, ng = sweep.gains;
  const long bi = static_cast<long>(sweep.best_index);
  const long be = bi % ne, bg = bi / ne;
  double drop = 0.0;
  for (long dg = -1; dg <= 1; ++dg)
    for (long de = -1; de <= 1; ++de) {
      const long e = be + de, g = bg + dg;
      if ((de == 0 && dg == 0) || e < 0 || e >= ne || g < 0 || g >= ng) continue;
      const SweepPoint& p = sweep.points[static_cast<std::size_t>(g * ne + e)];
      const bool unrankable = !p.valid && sweep.best.valid;
      drop = std::max(drop, unrankable ? 1.0 : (sweep.best.score - p.score) / spread);
    }
  return drop;
}

}  // namespace nae::sim
