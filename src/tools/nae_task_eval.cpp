// nae-task-eval: the task-level check of the paper's Table II (Shin et al., IROS 2019,
// Sec. V-B) on simulated scenes.  For each scene the simulator renders an exposure x
// gain sweep; every metric selects its best grid point; at that point two views of the
// scene (the second warped by a known homography, independent noise) are rendered and
// ORB features are matched; the table reports N_feat, N_correct/N_init,
// N_correct/N_feat and the error of the homography fitted to the matches.
// --closed-loop instead runs each controller from the same starts and checks the
// frame it converged to the same way.  Protocol: docs/algorithm.md (task-level check).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "control/gradient_ascent_controller.hpp"
#include "control/make_controller.hpp"
#include "metric/quality_metric.hpp"
#include "sim/camera_simulator.hpp"
#include "sim/evaluation.hpp"
#include "sim/random.hpp"
#include "sim/two_view.hpp"

namespace {

using namespace nae;
using namespace nae::sim;

struct Case {
  std::string label;
  std::string path;  // empty: procedural
  double illumination = 1.0;
  std::uint64_t seed = 1;
};

struct Options {
  std::vector<Case> cases;
  std::string data_dir;  // adds the default photo cases
  std::string hdr_dir;   // adds the default HDR cases
  bool procedural = false;
  int width = 320, height = 240;
  unsigned exposures = 13, gains = 9, seeds = 1, pairs = 3;
  double shift_x = 6.0, shift_y = 4.0, angle_deg = 2.0, scale = 1.02;
  std::vector<std::string> metrics;
  bool closed_loop = false;
  unsigned starts = 2, frames = 150;
  std::vector<std::string> controllers;
  bool per_case = true;
  SensorParams sensor;              // IMX174-like defaults; black level / response by flag
  double frame_interval_us = 33333.0;  // also the exposure limit
};

void usage(std::FILE* f) {
  std::fputs(
      "usage: nae-task-eval [options]\n"
      "  --procedural            add the default procedural cases (4 seeds, bright..very dim)\n"
      "  --data DIR              add the default photo cases from DIR (tests/data)\n"
      "  --hdr DIR               add the default HDR cases from DIR (blender studiolights/world)\n"
      "  --case LABEL,PATH,ILLUM,SEED  one case; PATH 'procedural' for the procedural scene\n"
      "  --width N --height N    frame size (320x240)\n"
      "  --exposures N --gains N --seeds N   sweep grid (13 x 9, 1 noise seed)\n"
      "  --pairs N               view pairs (noise realisations) per selected point (3)\n"
      "  --shift X,Y --angle DEG --scale S   second view's homography (6,4 px, 2 deg, 1.02)\n"
      "  --metric A,B,...        metrics (default: noise-aware, gradient, gradient-entropy,\n"
      "                          noise-aware-robust, mean, shim2014, zhang2017, kim2018)\n"
      "  --closed-loop           run the controllers instead of selecting from the sweep\n"
      "  --controller A,B,...    closed loop: nm:METRIC, ladder:METRIC, mean-ae, ga:METRIC\n"
      "                          (default nm:noise-aware,mean-ae,nm:shim2014,nm:zhang2017,ga:zhang2017)\n"
      "  --starts N --frames N   closed loop: random starts per case (2), frames per run (150)\n"
      "  --black-level DN --black-residual DN   ADC pedestal and what the ISP leaves (0 0)\n"
      "  --gamma G | --linear    camera response (default sRGB)\n"
      "  --frame-interval US     frame interval = longest exposure (33333)\n"
      "  --summary-only          print only the summary tables\n",
      f);
}

bool parse_double(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end && end != s.c_str() && *end == '\0' && std::isfinite(v);
}

std::vector<std::string> split(const std::string& s, char sep = ',') {
  std::vector<std::string> v;
  std::size_t a = 0;
  while (true) {
    const std::size_t b = s.find(sep, a);
    v.push_back(s.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return v;
}

[[noreturn]] void die(const std::string& msg, int code = 2) {
  std::fprintf(stderr, "nae-task-eval: %s\n", msg.c_str());
  std::exit(code);
}

// Averages of the ORB check over the view pairs at one setting.
struct TaskStats {
  double features = 0, ratio = 0, per_feature = 0, h_error = 0;
  unsigned h_ok = 0, pairs = 0;
};

class Evaluator {
 public:
  Evaluator(const Scene& scene, const SimParams& sp, const Options& o) : o_(o) {
    const Homography h = similarity_homography(o.shift_x, o.shift_y, o.angle_deg, o.scale,
                                               0.5 * (scene.width - 1), 0.5 * (scene.height - 1));
    truth_ = h;
    Scene second = warp_scene(scene, h);
    if (second.empty()) die("bad view homography", 1);
    view1_ = std::make_unique<CameraSimulator>(scene, sp);
    view2_ = std::make_unique<CameraSimulator>(std::move(second), sp);
    view1_->set_illumination(sp.illumination);
    view2_->set_illumination(sp.illumination);
  }
  const CameraSimulator& view1() const { return *view1_; }

  TaskStats task(const ExposureGain& value) {
    const ExposureGain v = view1_->clamp(value);
    const auto key = std::make_pair(v.exposure_us, v.gain_db);
    const auto hit = cache_.find(key);
    if (hit != cache_.end()) return hit->second;
    const int w = view1_->width(), h = view1_->height();
    std::vector<std::uint8_t> a(static_cast<std::size_t>(w) * h), b(a.size());
    TaskStats t;
    for (unsigned p = 0; p < o_.pairs; ++p) {
      // Noise seeds unrelated to the sweep's, the same for every metric.
      view1_->render(v, mix_seed(0x7a5c, 2 * p), a.data(), w, PixelFormat::GRAY8);
      view2_->render(v, mix_seed(0x7a5c, 2 * p + 1), b.data(), w, PixelFormat::GRAY8);
      const OrbTaskResult r = orb_task_check(ImageView(a.data(), w, h, w, 1),
                                             ImageView(b.data(), w, h, w, 1), truth_);
      if (!r.error.empty()) die(r.error, 1);
      t.features += 0.5 * (r.features1 + r.features2);
      t.ratio += r.correct_ratio;
      t.per_feature += r.correct_per_feature;
      if (r.homography_ok) {
        t.h_error += r.homography_error_px;
        ++t.h_ok;
      }
      ++t.pairs;
    }
    t.features /= t.pairs;
    t.ratio /= t.pairs;
    t.per_feature /= t.pairs;
    if (t.h_ok) t.h_error /= t.h_ok;
    cache_[key] = t;
    return t;
  }

 private:
  const Options& o_;
  Homography truth_{};
  std::unique_ptr<CameraSimulator> view1_, view2_;
  std::map<std::pair<double, double>, TaskStats> cache_;
};

// Homography errors are capped for the averages: a failed fit (tens of px) would
// otherwise dominate every mean.
constexpr double kHErrorCap = 20.0;

struct Row {  // one method on one case
  double gain = 0, exposure = 0, mean = 0, sigma = 0, na_score = 0;
  TaskStats t;
  bool converged = true;
  double frames = 0;
};

struct Summary {
  std::vector<double> gain, ratio, per_feature, features, h_error, frames, na_gap;
  unsigned h_fail = 0, converged = 0, runs = 0;
  unsigned dim_cases = 0;
  std::vector<double> dim_ratio, dim_gain;
  void add(const Row& r, bool dim, double na_gap_value) {
    gain.push_back(r.gain);
    ratio.push_back(r.t.ratio);
    per_feature.push_back(r.t.per_feature);
    features.push_back(r.t.features);
    h_error.push_back(r.t.h_ok ? std::min(r.t.h_error, kHErrorCap) : kHErrorCap);
    h_fail += r.t.pairs - r.t.h_ok;
    na_gap.push_back(na_gap_value);
    ++runs;
    if (r.converged) {
      ++converged;
      frames.push_back(r.frames);
    }
    if (dim) {
      dim_ratio.push_back(r.t.ratio);
      dim_gain.push_back(r.gain);
    }
  }
};

double mean_of(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Dim: the sweep's noise-aware optimum needs gain, or the scene is at least as dark
// as that (illumination below 0.05 of the default scene brightness).
bool is_dim(const Case& c) { return c.illumination <= 0.05; }

std::unique_ptr<ExposureController> make_named_controller(const std::string& name,
                                                          const ControlLimits& limits,
                                                          MetricKind* metric) {
  const auto colon = name.find(':');
  const std::string kind = name.substr(0, colon);
  const std::string mname = colon == std::string::npos ? "noise-aware" : name.substr(colon + 1);
  const auto mk = metric_kind_from_string(mname);
  if (!mk) return nullptr;
  *metric = *mk;
  if (kind == "nm") {
    // NelderMeadParams::score_tolerance is relative to max(1, |f_best|): right for the
    // noise-aware score (order 1), but the baseline scores are 1e-4..1e-1, so the
    // simplex would count as converged at once.  Baselines stop on simplex size or budget.
    NelderMeadParams nm;
    if (baseline_kind_of(*mk)) nm.score_tolerance = 0.0;
    return make_controller("noise-aware", limits, nm);
  }
  if (kind == "mean-ae") return make_controller("mean", limits);
  if (kind == "ladder") return make_controller("ladder", limits);  // issue 15
  if (kind == "ga") return std::make_unique<GradientAscentController>(limits);
  return nullptr;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) die(a + " needs a value");
      return argv[++i];
    };
    auto num = [&]() {
      const std::string s = next();
      double v = 0;
      if (!parse_double(s, v)) die("bad number for " + a + ": " + s);
      return v;
    };
    auto count = [&](double lo, double hi) {
      const double v = num();
      if (v < lo || v > hi) die(a + " must be in " + std::to_string(lo) + ".." + std::to_string(hi));
      return static_cast<unsigned>(v);
    };
    if (a == "-h" || a == "--help") {
      usage(stdout);
      return 0;
    } else if (a == "--procedural") {
      o.procedural = true;
    } else if (a == "--data") {
      o.data_dir = next();
    } else if (a == "--hdr") {
      o.hdr_dir = next();
    } else if (a == "--case") {
      const std::vector<std::string> f = split(next());
      double ill = 0, seed = 0;
      if (f.size() != 4 || f[0].empty() || !parse_double(f[2], ill) || ill < 0 ||
          !parse_double(f[3], seed) || seed < 0)
        die("--case needs LABEL,PATH,ILLUMINATION,SEED");
      o.cases.push_back({f[0], f[1] == "procedural" ? "" : f[1], ill, static_cast<std::uint64_t>(seed)});
    } else if (a == "--width") {
      o.width = static_cast<int>(count(32, 4096));
    } else if (a == "--height") {
      o.height = static_cast<int>(count(32, 4096));
    } else if (a == "--exposures") {
      o.exposures = count(2, 200);
    } else if (a == "--gains") {
      o.gains = count(1, 200);
    } else if (a == "--seeds") {
      o.seeds = count(1, 50);
    } else if (a == "--pairs") {
      o.pairs = count(1, 50);
    } else if (a == "--shift") {
      const std::vector<std::string> f = split(next());
      if (f.size() != 2 || !parse_double(f[0], o.shift_x) || !parse_double(f[1], o.shift_y))
        die("--shift needs X,Y");
    } else if (a == "--angle") {
      o.angle_deg = num();
    } else if (a == "--scale") {
      o.scale = num();
      if (o.scale < 0.5 || o.scale > 2.0) die("--scale must be in 0.5..2");
    } else if (a == "--metric") {
      o.metrics = split(next());
    } else if (a == "--closed-loop") {
      o.closed_loop = true;
    } else if (a == "--controller") {
      o.controllers = split(next());
    } else if (a == "--starts") {
      o.starts = count(1, 100);
    } else if (a == "--frames") {
      o.frames = count(10, 100000);
    } else if (a == "--summary-only") {
      o.per_case = false;
    } else if (a == "--black-level") {
      o.sensor.black_level_dn = num();
    } else if (a == "--black-residual") {
      o.sensor.black_residual_dn = num();
    } else if (a == "--gamma") {
      o.sensor.response = ResponseCurve::Gamma;
      o.sensor.gamma = num();
    } else if (a == "--linear") {
      o.sensor.response = ResponseCurve::Linear;
    } else if (a == "--frame-interval") {
      o.frame_interval_us = num();
    } else {
      usage(stderr);
      die("unknown option " + a);
    }
  }
  if (o.procedural) {
    o.cases.push_back({"proc-s1-bright", "", 1.0, 1});
    o.cases.push_back({"proc-s2-mid", "", 0.1, 2});
    o.cases.push_back({"proc-s3-dim", "", 0.02, 3});
    o.cases.push_back({"proc-s4-vdim", "", 0.005, 4});
  }
  if (!o.data_dir.empty()) {
    const std::pair<const char*, double> photos[] = {
        {"camera.png", 0.05}, {"coffee.png", 1.0}, {"brick.png", 0.01}, {"chelsea.png", 0.2}};
    for (const auto& [file, ill] : photos)
      o.cases.push_back({std::string(file).substr(0, std::strlen(file) - 4) +
                             (ill <= 0.05 ? "-dim" : "-bright"),
                         o.data_dir + "/" + file, ill, 11});
  }
  if (!o.hdr_dir.empty()) {
    // HDR values of 1.0 map to the white radiance; these maps are mostly < 1.
    const std::pair<const char*, double> maps[] = {
        {"interior.exr", 0.05}, {"courtyard.exr", 1.0}, {"night.exr", 0.5}, {"forest.exr", 0.02}};
    for (const auto& [file, ill] : maps)
      o.cases.push_back({std::string("hdr-") + std::string(file).substr(0, std::strlen(file) - 4) +
                             (ill <= 0.05 ? "-dim" : "-bright"),
                         o.hdr_dir + "/" + file, ill, 21});
  }
  if (o.cases.empty()) {
    usage(stderr);
    die("no cases: give --procedural, --data DIR, --hdr DIR or --case");
  }
  if (o.metrics.empty())
    o.metrics = {"noise-aware", "gradient", "gradient-entropy", "noise-aware-robust",
                 "mean",        "shim2014", "zhang2017",        "kim2018"};
  if (o.controllers.empty())
    o.controllers = {"nm:noise-aware", "mean-ae", "nm:shim2014", "nm:zhang2017", "ga:zhang2017"};
  std::vector<MetricKind> kinds;
  std::vector<std::string> methods;
  if (o.closed_loop) {
    for (const std::string& c : o.controllers) {
      MetricKind k;
      if (!make_named_controller(c, {}, &k)) die("unknown controller '" + c + "'");
      kinds.push_back(k);
      methods.push_back(c);
    }
  } else {
    for (const std::string& m : o.metrics) {
      const auto k = metric_kind_from_string(m);
      if (!k) die("unknown metric '" + m + "'");
      kinds.push_back(*k);
      methods.push_back(to_string(*k));
    }
  }

  const std::size_t nm = methods.size();
  std::vector<Summary> sums(nm);
  std::vector<unsigned> na_beats(nm, 0), na_ties(nm, 0);
  std::size_t na_index = nm;
  for (std::size_t m = 0; m < nm; ++m)
    if (kinds[m] == MetricKind::NoiseAware && (o.closed_loop ? methods[m].rfind("nm:", 0) == 0 : true))
      na_index = std::min(na_index, m);

  std::printf("# nae-task-eval: %s, %zu cases, %dx%d, %s, %u view pairs, second view: shift %.1f,%.1f px, "
              "rotation %.1f deg, scale %.3f; correct match: < 3 px from the true position\n",
              o.closed_loop ? "closed loop" : "sweep selection", o.cases.size(), o.width, o.height,
              o.closed_loop ? (std::to_string(o.starts) + " starts x " + std::to_string(o.frames) + " frames").c_str()
                            : (std::to_string(o.exposures) + "x" + std::to_string(o.gains) + " grid, " +
                               std::to_string(o.seeds) + " seed(s)").c_str(),
              o.pairs, o.shift_x, o.shift_y, o.angle_deg, o.scale);
  Rng start_rng(mix_seed(99, 77));
  for (const Case& c : o.cases) {
    SceneLoadOptions so;
    so.width = o.width;
    so.height = o.height;
    SceneLoadResult loaded = load_or_make_scene(c.path, so, c.seed);
    if (!loaded.ok()) die(c.label + ": " + loaded.error, 1);
    SimParams sp;
    sp.illumination = c.illumination;
    sp.seed = c.seed;
    sp.sensor = o.sensor;
    sp.frame_interval_us = o.frame_interval_us;
    sp.limits.exposure_max_us = o.frame_interval_us;
    if (const std::string err = sp.validate(); !err.empty()) die(err);
    Evaluator ev(loaded.scene, sp, o);
    const ControlLimits limits = sanitize_limits(sp.limits, sp.frame_interval_us);
    MetricParams nap;
    QualityMetric na_metric(nap);
    SweepGrid grid;
    grid.exposures = o.exposures;
    grid.gains = o.gains;
    grid.seeds = o.seeds;
    const SweepResult na_sweep = sweep_surface(ev.view1(), na_metric, grid);
    const double na_range = std::max(1e-9, na_sweep.max_score - na_sweep.min_score);
    std::vector<Row> rows(nm);
    std::vector<std::vector<Row>> runs(nm);
    if (!o.closed_loop) {
      for (std::size_t m = 0; m < nm; ++m) {
        MetricParams mp;
        mp.kind = kinds[m];
        QualityMetric metric(mp);
        const SweepResult s = kinds[m] == MetricKind::NoiseAware ? na_sweep : sweep_surface(ev.view1(), metric, grid);
        Row r;
        r.gain = s.best.value.gain_db;
        r.exposure = s.best.value.exposure_us;
        const SweepPoint na = score_point(ev.view1(), na_metric, s.best.value, 2);
        r.mean = na.mean;
        r.sigma = na.noise;
        r.na_score = na.score;
        r.t = ev.task(s.best.value);
        runs[m].push_back(r);
      }
    } else {
      std::vector<ExposureGain> starts;
      for (unsigned s = 0; s < o.starts; ++s) {
        const double u = start_rng.uniform(), v = start_rng.uniform();
        starts.push_back({limits.exposure_min_us * std::pow(limits.exposure_max_us / limits.exposure_min_us, u),
                          limits.gain_min_db + v * (limits.gain_max_db - limits.gain_min_db)});
      }
      for (std::size_t m = 0; m < nm; ++m) {
        for (unsigned s = 0; s < o.starts; ++s) {
          MetricKind k;
          auto ctrl = make_named_controller(methods[m], limits, &k);
          MetricParams mp;
          mp.kind = k;
          QualityMetric metric(mp);
          SimParams run_sp = sp;
          run_sp.initial = starts[s];
          run_sp.seed = mix_seed(c.seed, 1000 + s);
          CameraSimulator cam(ev.view1().scene(), run_sp);
          LoopOptions lo;
          lo.frames = o.frames;
          const LoopSummary ls = run_closed_loop(cam, metric, *ctrl, lo);
          Row r;
          const ExposureGain fin = ls.converged ? ls.final_value : ls.last_applied.value;
          r.gain = ev.view1().clamp(fin).gain_db;
          r.exposure = ev.view1().clamp(fin).exposure_us;
          const SweepPoint na = score_point(ev.view1(), na_metric, fin, 2);
          r.mean = na.mean;
          r.sigma = na.noise;
          r.na_score = na.score;
          r.converged = ls.converged;
          r.frames = static_cast<double>(ls.frames_to_converge);
          r.t = ev.task(fin);
          runs[m].push_back(r);
        }
      }
    }
    if (o.per_case) {
      std::printf("\n## %s (%s, illumination %g): noise-aware sweep optimum %.1f dB, %.0f us\n", c.label.c_str(),
                  c.path.empty() ? "procedural" : c.path.c_str(), c.illumination, na_sweep.best.value.gain_db,
                  na_sweep.best.value.exposure_us);
      std::printf("%-20s %7s %9s %6s %6s %8s %7s %7s %7s %7s%s\n", "method", "gain_dB", "exp_us", "mean",
                  "sigma", "NA_score", "N_feat", "Nc/Ni", "Nc/Nf", "H_err",
                  o.closed_loop ? "  frames" : "");
    }
    for (std::size_t m = 0; m < nm; ++m) {
      for (const Row& r : runs[m]) {
        sums[m].add(r, is_dim(c), (na_sweep.best.score - r.na_score) / na_range);
        if (o.per_case) {
          char h[32];
          if (r.t.h_ok) std::snprintf(h, sizeof h, "%7.2f", r.t.h_error);
          else std::snprintf(h, sizeof h, "%7s", "fail");
          std::printf("%-20s %7.1f %9.0f %6.1f %6.2f %8.3f %7.0f %7.3f %7.3f %s", methods[m].c_str(), r.gain,
                      r.exposure, r.mean, r.sigma, r.na_score, r.t.features, r.t.ratio, r.t.per_feature, h);
          if (o.closed_loop) {
            if (r.converged) std::printf("  %6.0f", r.frames);
            else std::printf("  %6s", "no");
          }
          std::printf("\n");
        }
      }
    }
    if (na_index < nm)
      for (std::size_t m = 0; m < nm; ++m) {
        if (m == na_index) continue;
        double a = 0, b = 0;
        for (const Row& r : runs[na_index]) a += r.t.ratio;
        for (const Row& r : runs[m]) b += r.t.ratio;
        a /= static_cast<double>(runs[na_index].size());
        b /= static_cast<double>(runs[m].size());
        if (std::abs(a - b) < 1e-9) ++na_ties[m];
        else if (a > b) ++na_beats[m];
      }
    std::fflush(stdout);
  }

  unsigned dim = 0;
  for (const Case& c : o.cases) dim += is_dim(c) ? 1 : 0;
  std::printf("\n## Summary over %zu cases (%u dim: illumination <= 0.05)%s\n", o.cases.size(), dim,
              o.closed_loop ? ", all starts" : "");
  std::printf("%-20s %7s %7s %7s %7s %7s %7s %7s %9s %9s%s\n", "method", "gain_dB", "N_feat", "Nc/Ni", "Nc/Nf",
              "H_err", "NA_gap", "H_fail", "dim_gain", "dim_Nc/Ni", o.closed_loop ? "  conv  frames_med" : "  NA>it");
  for (std::size_t m = 0; m < nm; ++m) {
    const Summary& s = sums[m];
    std::printf("%-20s %7.1f %7.0f %7.3f %7.3f %7.2f %7.3f %7u %9.1f %9.3f", methods[m].c_str(), mean_of(s.gain),
                mean_of(s.features), mean_of(s.ratio), mean_of(s.per_feature), mean_of(s.h_error),
                mean_of(s.na_gap), s.h_fail, mean_of(s.dim_gain), mean_of(s.dim_ratio));
    if (o.closed_loop) {
      std::printf("  %u/%u %6.0f\n", s.converged, s.runs, median_of(s.frames));
    } else if (m == na_index) {
      std::printf("  -\n");
    } else {
      std::printf("  %u/%zu%s\n", na_beats[m], o.cases.size(),
                  na_ties[m] ? (" (" + std::to_string(na_ties[m]) + " ties)").c_str() : "");
    }
  }
  std::printf("# Nc/Ni = N_correct/N_init (cross-checked matches), Nc/Nf = N_correct/N_feat; H_err: mean corner "
              "error of the LMedS homography, px, capped at %.0f (H_fail: pairs without a fit); NA_gap: "
              "(best noise-aware sweep score - noise-aware score of the chosen setting) / sweep range; %s\n",
              kHErrorCap,
              o.closed_loop ? "frames_med: median frames to converge (converged runs)"
                            : "NA>it: cases where noise-aware has the higher Nc/Ni");
  return 0;
}
