// nae-robust-eval: issue 9 evidence.  For each scene brightness, sweeps the
// exposure x gain surface with several metric kinds, takes each kind's optimum,
// and checks the frame rendered there against the noiseless render at the same
// settings (fraction of pixels within 1 DN, SNR) and against the scene radiance
// (scene SNR).  Prints one markdown table row per (scene, brightness, metric);
// --surface-dir also writes each sweep surface as CSV (docs/plot_surface.py).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "metric/quality_metric.hpp"
#include "sim/camera_simulator.hpp"
#include "sim/evaluation.hpp"

using namespace nae;
using namespace nae::sim;

namespace {

double srgb_decode(double y) {
  return y <= 0.04045 ? y / 12.92 : std::pow((y + 0.055) / 1.055, 2.4);
}

// GRAY8 radiance the simulator renders from (Rec. 709 luminance of a colour scene).
double luminance(const Scene& sc, int x, int y) {
  return sc.channels == 3 ? 0.2126 * sc.at(x, y, 0) + 0.7152 * sc.at(x, y, 1) + 0.0722 * sc.at(x, y, 2)
                          : sc.at(x, y, 0);
}

// Radiance (e-/us) a calibrated algorithm would read back from an 8-bit code at these
// settings: inverse response, black level, gain and exposure undone.
std::vector<double> code_to_radiance(const CameraSimulator& sim, const ExposureGain& v) {
  const SensorParams& s = sim.params().sensor;
  const double k = s.k0() * std::pow(10.0, v.gain_db / 20.0);
  const double adc_max = std::ldexp(1.0, s.adc_bits) - 1.0;
  const double subtract = s.black_level_dn - s.black_residual_dn;
  const double dark_e = s.dark_current_e_per_s * v.exposure_us * 1e-6;
  std::vector<double> lut(256);
  for (int c = 0; c < 256; ++c) {
    const double yv = c / 255.0;
    double x = yv;
    if (s.response == ResponseCurve::SRGB) x = srgb_decode(yv);
    if (s.response == ResponseCurve::Gamma) x = std::pow(yv, s.gamma);
    const double dn = x * (adc_max - subtract) + subtract - s.black_level_dn;
    lut[static_cast<std::size_t>(c)] = (dn / k - dark_e) / (sim.illumination() * v.exposure_us);
  }
  return lut;
}

struct Task {
  double within_1dn = 0.0;  // fraction of pixels |noisy - noiseless| <= 1, mean over seeds
  double mean_dn = 0.0;     // mean of the noiseless frame
  double clipped = 0.0;     // fraction of noiseless pixels at 0 or 255
  // Gain-neutral check: 20 log10(std of the noiseless frame / rms error), so a gain
  // that scales signal and noise alike does not change it (the 1-DN fraction does).
  double snr_db = 0.0;
  // Scene-referred check: 20 log10(std of the true radiance / rms(radiance read back
  // - true radiance)).  Counts noise, quantisation and clipping against the scene itself,
  // so frames at different settings are compared on one reference.
  double scene_snr_db = 0.0;
  double rms_noise_dn = 0.0;  // rms(frame - noiseless): the noise really in the frame
};

Task task_check(const CameraSimulator& sim, const ExposureGain& v, unsigned seeds) {
  Task t;
  const std::size_t n = static_cast<std::size_t>(sim.width()) * static_cast<std::size_t>(sim.height());
  std::vector<std::uint8_t> ref(n);
  sim.render_noiseless(v, ref.data(), sim.width(), PixelFormat::GRAY8);
  std::vector<std::uint8_t> frame(n);
  std::vector<double> truth(n);
  double truth_mean = 0.0;
  for (int y = 0; y < sim.height(); ++y)
    for (int x = 0; x < sim.width(); ++x) {
      const double r = luminance(sim.scene(), x, y);
      truth[static_cast<std::size_t>(y) * static_cast<std::size_t>(sim.width()) + static_cast<std::size_t>(x)] = r;
      truth_mean += r;
    }
  truth_mean /= static_cast<double>(n);
  double truth_var = 0.0;
  for (double r : truth) truth_var += (r - truth_mean) * (r - truth_mean);
  truth_var /= static_cast<double>(n);
  const std::vector<double> back = code_to_radiance(sim, v);
  double scene_err2 = 0.0;
  for (std::uint8_t p : ref) {
    t.mean_dn += p;
    if (p == 0 || p == 255) t.clipped += 1.0;
  }
  t.mean_dn /= static_cast<double>(n);
  t.clipped /= static_cast<double>(n);
  double var_ref = 0.0;
  for (std::uint8_t p : ref) var_ref += (p - t.mean_dn) * (p - t.mean_dn);
  var_ref /= static_cast<double>(n);
  double err2 = 0.0;
  for (unsigned s = 0; s < seeds; ++s) {
    sim.render(v, 9000 + s, frame.data(), sim.width(), PixelFormat::GRAY8);
    std::size_t ok = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const int d = int(frame[i]) - int(ref[i]);
      ok += std::abs(d) <= 1;
      err2 += static_cast<double>(d) * d;
      const double e = back[frame[i]] - truth[i];
      scene_err2 += e * e;
    }
    t.within_1dn += static_cast<double>(ok) / static_cast<double>(n);
  }
  t.within_1dn /= seeds;
  err2 /= static_cast<double>(n) * seeds;
  t.rms_noise_dn = std::sqrt(err2);
  // Floors keep a flat or perfect frame finite (no NaN/inf in the table).
  t.snr_db = 10.0 * std::log10(std::max(var_ref, 1e-6) / std::max(err2, 1e-6));
  scene_err2 /= static_cast<double>(n) * seeds;
  t.scene_snr_db = 10.0 * std::log10(std::max(truth_var, 1e-30) / std::max(scene_err2, 1e-30));
  return t;
}

// Same columns as nae-sim --surface-csv (docs/plot_surface.py reads either).
void write_surface(const std::string& dir, const std::string& scene, double brightness,
                   const char* label, const SweepResult& r) {
  char name[512];
  std::snprintf(name, sizeof name, "%s/%s_%g_%s.csv", dir.c_str(), scene.c_str(), brightness,
                label);
  std::FILE* f = std::fopen(name, "w");
  if (!f) {
    std::fprintf(stderr, "nae-robust-eval: cannot write %s\n", name);
    return;
  }
  std::fputs("exposure_us,gain_db,score,gradient,entropy,noise,mean,valid\n", f);
  for (const SweepPoint& p : r.points)
    std::fprintf(f, "%.3f,%.3f,%.6f,%.6f,%.6f,%.6f,%.3f,%d\n", p.value.exposure_us, p.value.gain_db,
                 p.score, p.gradient, p.entropy, p.noise, p.mean, p.valid ? 1 : 0);
  std::fclose(f);
}

void usage() {
  std::fputs(
      "usage: nae-robust-eval [--scene FILE] [--width N --height N] [--exposures N --gains N --seeds N]\n"
      "                       [--frame-interval US] [--black-level DN --black-residual DN]\n"
      "                       [--adc-bits N] [--gamma G | --linear] [--surface-dir DIR] BRIGHTNESS...\n"
      "  --width 0 --height 0 keeps a photo's own size.  Sensor defaults: camera_simulator.hpp.\n"
      "  Sweeps noise-aware, gradient and noise-aware-robust on each brightness (e-/us of a white\n"
      "  pixel) and prints a markdown table: optimum and fraction of pixels within 1 DN of the\n"
      "  noiseless render there, and scene SNR (radiance read back vs the true radiance).\n",
      stderr);
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path;
  int width = 160, height = 120;
  SweepGrid grid;
  grid.exposures = 13;
  grid.gains = 9;
  grid.seeds = 2;
  double frame_interval_us = 67000.0;
  std::vector<double> levels;
  SensorParams sensor;
  std::string surface_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) { usage(); std::exit(2); }
      return argv[++i];
    };
    if (a == "--scene") scene_path = next();
    else if (a == "--width") width = std::atoi(next());
    else if (a == "--height") height = std::atoi(next());
    else if (a == "--exposures") grid.exposures = static_cast<unsigned>(std::atoi(next()));
    else if (a == "--gains") grid.gains = static_cast<unsigned>(std::atoi(next()));
    else if (a == "--seeds") grid.seeds = static_cast<unsigned>(std::atoi(next()));
    else if (a == "--frame-interval") frame_interval_us = std::atof(next());
    else if (a == "--black-level") sensor.black_level_dn = std::atof(next());
    else if (a == "--black-residual") sensor.black_residual_dn = std::atof(next());
    else if (a == "--adc-bits") sensor.adc_bits = std::atoi(next());
    else if (a == "--gamma") { sensor.response = ResponseCurve::Gamma; sensor.gamma = std::atof(next()); }
    else if (a == "--linear") sensor.response = ResponseCurve::Linear;
    else if (a == "--surface-dir") surface_dir = next();
    else if (a == "-h" || a == "--help") { usage(); return 0; }
    else {
      char* end = nullptr;
      const double b = std::strtod(a.c_str(), &end);
      if (end == a.c_str() || *end != '\0' || !std::isfinite(b) || b <= 0.0) {
        std::fprintf(stderr, "nae-robust-eval: bad argument '%s'\n", a.c_str());
        usage();
        return 2;
      }
      levels.push_back(b);
    }
  }
  // Width and height 0 keep a photo's own size.
  const bool native = width == 0 && height == 0 && !scene_path.empty();
  if (levels.empty() || (!native && (width < 8 || height < 8)) || grid.exposures < 2 ||
      grid.gains < 1 || grid.seeds < 1 || !(frame_interval_us > 0.0)) {
    usage();
    return 2;
  }
  if (const std::string err = sensor.validate(); !err.empty()) {
    std::fprintf(stderr, "nae-robust-eval: sensor: %s\n", err.c_str());
    return 2;
  }
  std::printf("| scene | white e-/us | metric | exposure ms | gain dB | sigma DN | L_gradient | "
              "rms noise DN | within 1 DN | SNR dB | scene SNR dB | mean DN | clipped |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  struct Variant {
    const char* label;
    MetricKind kind;
    double robust_z;  // <= 0: MetricParams default
  };
  // "robust-z3.72" is the first version of the variant (1 in 1000), kept for comparison.
  const Variant variants[] = {{"noise-aware", MetricKind::NoiseAware, 0.0},
                              {"gradient", MetricKind::GradientOnly, 0.0},
                              {"robust-z3.72", MetricKind::NoiseAwareRobust, 3.7169221888498383},
                              {"noise-aware-robust", MetricKind::NoiseAwareRobust, 0.0}};
  for (double b : levels) {
    SceneLoadOptions so;
    so.width = width;
    so.height = height;
    so.channels = 1;
    so.brightness_e_per_us = b;
    SceneLoadResult loaded = load_or_make_scene(scene_path, so, 1);
    if (!loaded.ok()) {
      std::fprintf(stderr, "nae-robust-eval: %s\n", loaded.error.c_str());
      return 1;
    }
    SimParams sp;
    sp.sensor = sensor;
    sp.frame_interval_us = frame_interval_us;
    sp.limits.exposure_min_us = 1000.0;
    sp.limits.exposure_max_us = frame_interval_us;
    CameraSimulator sim(std::move(loaded.scene), sp);
    for (const Variant& var : variants) {
      MetricParams mp;
      mp.kind = var.kind;
      if (var.robust_z > 0.0) mp.robust_noise_z = var.robust_z;
      QualityMetric metric(mp);
      const SweepResult r = sweep_surface(sim, metric, grid, PixelFormat::GRAY8);
      const Task t = task_check(sim, r.best.value, 4);
      const std::string name =
          scene_path.empty() ? "procedural" : scene_path.substr(scene_path.find_last_of('/') + 1);
      std::printf("| %s | %g | %s | %.1f | %.0f | %.2f | %.2f | %.2f | %.3f | %.1f | %.1f | %.1f | %.3f |\n",
                  name.c_str(), b, var.label, r.best.value.exposure_us / 1000.0,
                  r.best.value.gain_db, r.best.noise, r.best.gradient, t.rms_noise_dn, t.within_1dn, t.snr_db,
                  t.scene_snr_db, t.mean_dn, t.clipped);
      if (!surface_dir.empty()) write_surface(surface_dir, name, b, var.label, r);
      std::fflush(stdout);
    }
  }
  return 0;
}
