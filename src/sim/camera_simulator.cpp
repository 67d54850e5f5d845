// EMVA 1288 sensor model and the frame-by-frame camera (delays, limits, flicker, blur).
#include "sim/camera_simulator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include "sim/random.hpp"

namespace nae::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double srgb_encode(double v) {
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

// Mean of the flickering light over [t0, t0 + e] (seconds).  Light level is
// 1 - depth * (1 - cos(w t)) / 2, w = 2 pi (2 f): lamps flicker at twice the mains frequency.
double flicker_factor(double hz, double depth, double t0_s, double e_s) {
  if (hz <= 0.0 || depth <= 0.0) return 1.0;
  const double w = 2.0 * kPi * 2.0 * hz;
  double mean_cos;
  if (e_s * w < 1e-6) {
    mean_cos = std::cos(w * t0_s);
  } else {
    mean_cos = (std::sin(w * (t0_s + e_s)) - std::sin(w * t0_s)) / (w * e_s);
  }
  return 1.0 - depth * 0.5 * (1.0 - mean_cos);
}

// Horizontal box blur of length `len` pixels (fractional ends), edges replicated.
void blur_rows(const Scene& scene, double len, std::vector<float>* out) {
  const int w = scene.width;
  const int h = scene.height;
  const int ch = scene.channels;
  out->assign(scene.radiance.size(), 0.0f);
  std::vector<double> prefix(static_cast<std::size_t>(w) + 1);
  const double half = 0.5 * len;
  for (int y = 0; y < h; ++y) {
    for (int c = 0; c < ch; ++c) {
      prefix[0] = 0.0;
      for (int x = 0; x < w; ++x) prefix[static_cast<std::size_t>(x) + 1] = prefix[static_cast<std::size_t>(x)] + scene.at(x, y, c);
      // Integral of the piecewise-constant row from 0 to position p (clamped, replicated).
      auto integral = [&](double p) {
        if (p <= 0.0) return p * scene.at(0, y, c);
        if (p >= w) return prefix[static_cast<std::size_t>(w)] + (p - w) * scene.at(w - 1, y, c);
        const int i = static_cast<int>(p);
        return prefix[static_cast<std::size_t>(i)] + (p - i) * scene.at(i, y, c);
      };
      for (int x = 0; x < w; ++x) {
        const double centre = x + 0.5;
        const double v = (integral(centre + half) - integral(centre - half)) / len;
        (*out)[(static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)) *
                   static_cast<std::size_t>(ch) + static_cast<std::size_t>(c)] = static_cast<float>(v);
      }
    }
  }
}

}  // namespace

int bytes_per_pixel(PixelFormat fmt) {
  switch (fmt) {
    case PixelFormat::GRAY8: return 1;
    case PixelFormat::RGB:
    case PixelFormat::BGR: return 3;
    case PixelFormat::BGRx: return 4;
  }
  return 1;
}

const char* to_string(PixelFormat fmt) {
  switch (fmt) {
    case PixelFormat::GRAY8: return "GRAY8";
    case PixelFormat::RGB: return "RGB";
    case PixelFormat::BGR: return "BGR";
    case PixelFormat::BGRx: return "BGRx";
  }
  return "unknown";
}

std::optional<PixelFormat> pixel_format_from_string(const std::string& name) {
  for (PixelFormat f : {PixelFormat::GRAY8, PixelFormat::RGB, PixelFormat::BGR, PixelFormat::BGRx}) {
    if (name == to_string(f)) return f;
  }
  return std::nullopt;
}

double SensorParams::k0() const {
  if (k0_dn_per_e > 0.0) return k0_dn_per_e;
  return (std::ldexp(1.0, adc_bits) - 1.0) / full_well_e;
}

std::string SensorParams::validate() const {
  auto bad = [](double v) { return !std::isfinite(v); };
  if (bad(full_well_e) || full_well_e < 1.0) return "full_well_e must be >= 1";
  if (bad(read_noise_e) || read_noise_e < 0.0) return "read_noise_e must be >= 0";
  if (bad(dark_current_e_per_s) || dark_current_e_per_s < 0.0) return "dark_current_e_per_s must be >= 0";
  if (bad(quantum_efficiency) || quantum_efficiency <= 0.0 || quantum_efficiency > 1.0)
    return "quantum_efficiency must be in (0, 1]";
  if (adc_bits < 8 || adc_bits > 16) return "adc_bits must be in 8..16";
  if (bad(k0_dn_per_e)) return "k0_dn_per_e must be finite";
  if (bad(gamma) || gamma <= 0.0) return "gamma must be > 0";
  if (bad(black_level_dn) || black_level_dn < 0.0 || black_level_dn > std::ldexp(1.0, adc_bits) / 4.0)
    return "black_level_dn must be in [0, 2^adc_bits / 4]";
  if (bad(black_residual_dn) || black_residual_dn < 0.0 || black_residual_dn > black_level_dn)
    return "black_residual_dn must be in [0, black_level_dn]";
  return {};
}

double Scene::mean_radiance() const {
  if (radiance.empty()) return 0.0;
  double sum = 0.0;
  for (float v : radiance) sum += v;
  return sum / static_cast<double>(radiance.size());
}

std::string SimParams::validate() const {
  const std::string s = sensor.validate();
  if (!s.empty()) return "sensor: " + s;
  auto bad = [](double v) { return !std::isfinite(v); };
  if (delay_frames > 64) return "delay_frames must be <= 64";
  if (bad(frame_interval_us) || frame_interval_us <= 0.0) return "frame_interval_us must be > 0";
  if (bad(exposure_quantum_us) || exposure_quantum_us < 0.0) return "exposure_quantum_us must be >= 0";
  if (bad(gain_quantum_db) || gain_quantum_db < 0.0) return "gain_quantum_db must be >= 0";
  if (bad(motion_blur_px_per_s) || motion_blur_px_per_s < 0.0) return "motion_blur_px_per_s must be >= 0";
  if (bad(flicker_hz) || flicker_hz < 0.0) return "flicker_hz must be >= 0";
  if (bad(flicker_depth) || flicker_depth < 0.0 || flicker_depth > 1.0)
    return "flicker_depth must be in [0, 1]";
  if (bad(illumination) || illumination < 0.0) return "illumination must be >= 0";
  if (bad(limits.exposure_min_us) || bad(limits.exposure_max_us) || bad(limits.gain_min_db) ||
      bad(limits.gain_max_db) || limits.exposure_min_us <= 0.0 ||
      limits.exposure_max_us < limits.exposure_min_us || limits.gain_max_db < limits.gain_min_db)
    return "limits must be finite with 0 < exposure_min_us <= exposure_max_us, gain_min_db <= gain_max_db";
  return {};
}

CameraSimulator::CameraSimulator(Scene scene, const SimParams& params)
    : scene_(std::move(scene)), params_(params) {
  const std::string err = params_.validate();
  if (!err.empty()) {
    error_ = "invalid simulator parameters (" + err + "), using defaults";
    const SimParams def;
    if (!params_.sensor.validate().empty()) params_.sensor = def.sensor;
    if (!params_.validate().empty()) params_ = def;
  }
  const bool bad_scene = scene_.empty() || (scene_.channels != 1 && scene_.channels != 3) ||
                         scene_.radiance.size() != static_cast<std::size_t>(scene_.width) *
                                                       static_cast<std::size_t>(scene_.height) *
                                                       static_cast<std::size_t>(scene_.channels);
  if (bad_scene) {
    error_ += error_.empty() ? "" : "; ";
    error_ += "invalid scene, using a procedural 320x240 scene";
    scene_ = make_procedural_scene({});
  }
  for (float& v : scene_.radiance) {
    if (!std::isfinite(v) || v < 0.0f) v = 0.0f;
  }
  illumination_ = params_.illumination;
  current_.value = clamp(params_.initial);
  current_.command_id = 0;
}

void CameraSimulator::set_illumination(double illumination) {
  if (std::isfinite(illumination) && illumination >= 0.0) illumination_ = illumination;
}

double CameraSimulator::max_exposure_us() const {
  return std::max(params_.limits.exposure_min_us,
                  std::min(params_.limits.exposure_max_us, params_.frame_interval_us));
}

ExposureGain CameraSimulator::clamp(const ExposureGain& requested) const {
  const ControlLimits& l = params_.limits;
  ExposureGain v = requested;
  const double emax = max_exposure_us();
  if (!std::isfinite(v.exposure_us)) v.exposure_us = l.exposure_min_us;
  if (!std::isfinite(v.gain_db)) v.gain_db = l.gain_min_db;
  v.exposure_us = std::min(emax, std::max(l.exposure_min_us, v.exposure_us));
  v.gain_db = std::min(l.gain_max_db, std::max(l.gain_min_db, v.gain_db));
  if (params_.exposure_quantum_us > 0.0) {
    const double q = params_.exposure_quantum_us;
    double e = std::floor(v.exposure_us / q) * q;
    if (e < l.exposure_min_us) e = std::ceil(l.exposure_min_us / q) * q;
    if (e > emax) e = emax;  // only when no multiple fits
    v.exposure_us = e;
  }
  if (params_.gain_quantum_db > 0.0) {
    const double q = params_.gain_quantum_db;
    double g = std::round(v.gain_db / q) * q;
    g = std::min(l.gain_max_db, std::max(l.gain_min_db, g));
    v.gain_db = g;
  }
  return v;
}

void CameraSimulator::command(const ControlCommand& cmd) {
  const unsigned delay = std::max(1u, params_.delay_frames);
  const std::uint64_t effective = index_ + delay - 1;
  while (!pending_.empty() && pending_.back().effective_index >= effective) pending_.pop_back();
  Pending p;
  p.effective_index = effective;
  p.controls.value = clamp(cmd.value);
  p.controls.command_id = cmd.id;
  pending_.push_back(p);
  last_command_id_ = cmd.id;
}

AppliedControls CameraSimulator::next_applied() const {
  AppliedControls a = current_;
  for (const Pending& p : pending_) {
    if (p.effective_index <= index_) a = p.controls;
  }
  return a;
}

FrameInfo CameraSimulator::render_next(std::uint8_t* dst, std::ptrdiff_t stride, PixelFormat fmt) {
  while (!pending_.empty() && pending_.front().effective_index <= index_) {
    current_ = pending_.front().controls;
    pending_.pop_front();
  }
  FrameInfo info;
  info.index = index_;
  info.applied = current_;
  info.timestamp_us = static_cast<double>(index_) * params_.frame_interval_us;
  info.illumination = illumination_;
  render(current_.value, mix_seed(params_.seed, index_), dst, stride, fmt, info.timestamp_us);
  ++index_;
  return info;
}

void CameraSimulator::render(const ExposureGain& requested, std::uint64_t noise_seed,
                             std::uint8_t* dst, std::ptrdiff_t stride, PixelFormat fmt,
                             double timestamp_us) const {
  render_impl(requested, noise_seed, false, dst, stride, fmt, timestamp_us);
}

void CameraSimulator::render_noiseless(const ExposureGain& requested, std::uint8_t* dst,
                                       std::ptrdiff_t stride, PixelFormat fmt,
                                       double timestamp_us) const {
  render_impl(requested, 0, true, dst, stride, fmt, timestamp_us);
}

void CameraSimulator::render_impl(const ExposureGain& requested, std::uint64_t noise_seed,
                                  bool noiseless, std::uint8_t* dst, std::ptrdiff_t stride,
                                  PixelFormat fmt, double timestamp_us) const {
  const int w = scene_.width;
  const int h = scene_.height;
  const int bpp = bytes_per_pixel(fmt);
  if (dst == nullptr || stride < static_cast<std::ptrdiff_t>(w) * bpp) return;

  const SensorParams& s = params_.sensor;
  const ExposureGain v = clamp(requested);
  const double e_us = v.exposure_us;
  const double light = illumination_ * flicker_factor(params_.flicker_hz, params_.flicker_depth,
                                                      timestamp_us * 1e-6, e_us * 1e-6);
  const double dark_e = s.dark_current_e_per_s * e_us * 1e-6;
  const double k = s.k0() * std::pow(10.0, v.gain_db / 20.0);  // DN per electron
  const double adc_max = std::ldexp(1.0, s.adc_bits) - 1.0;

  // Black level: the ISP subtracts all but the residual and rescales so that the ADC's
  // full scale stays white (the usual black-level stage ahead of an ISP's gamma).
  const double black = s.black_level_dn;
  const double subtract = black - s.black_residual_dn;
  // Camera response as a table over ADC codes.
  std::vector<std::uint8_t> lut(static_cast<std::size_t>(adc_max) + 1);
  for (std::size_t i = 0; i < lut.size(); ++i) {
    const double x = std::max(0.0, static_cast<double>(i) - subtract) / (adc_max - subtract);
    double y = x;
    if (s.response == ResponseCurve::SRGB) y = srgb_encode(x);
    if (s.response == ResponseCurve::Gamma) y = std::pow(x, 1.0 / s.gamma);
    lut[i] = static_cast<std::uint8_t>(std::min(255.0, std::max(0.0, std::round(255.0 * y))));
  }

  const std::vector<float>* rad = &scene_.radiance;
  const double blur_px = params_.motion_blur_px_per_s * e_us * 1e-6;
  if (blur_px >= 0.5) {
    blur_rows(scene_, blur_px, &blur_scratch_);
    rad = &blur_scratch_;
  }

  // A mono sensor looking at a colour scene sees its luminance; a colour output from a
  // mono scene replicates the plane.
  const bool mono_out = fmt == PixelFormat::GRAY8;
  const int planes = mono_out ? 1 : scene_.channels;
  Rng rng(noise_seed);
  std::uint8_t px[3] = {0, 0, 0};
  for (int y = 0; y < h; ++y) {
    std::uint8_t* row = dst + static_cast<std::ptrdiff_t>(y) * stride;
    for (int x = 0; x < w; ++x) {
      const std::size_t base = (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                                static_cast<std::size_t>(x)) * static_cast<std::size_t>(scene_.channels);
      for (int c = 0; c < planes; ++c) {
        double r;
        if (mono_out && scene_.channels == 3) {
          r = 0.2126 * (*rad)[base] + 0.7152 * (*rad)[base + 1] + 0.0722 * (*rad)[base + 2];
        } else {
          r = (*rad)[base + static_cast<std::size_t>(c)];
        }
        const double mu = r * light * e_us + dark_e;
        double dn;
        if (noiseless) {
          dn = std::round(std::min(s.full_well_e, mu) * k + black);
        } else if (black > 0.0) {
          // Read noise is a voltage on top of the collected charge: with a pedestal its
          // negative half reaches the ADC instead of being clipped at 0 electrons.
          const double charge = std::min(s.full_well_e, rng.poisson(mu));
          dn = std::round((charge + s.read_noise_e * rng.normal()) * k + black);
        } else {
          double electrons = rng.poisson(mu);
          electrons += s.read_noise_e * rng.normal();
          electrons = std::min(s.full_well_e, std::max(0.0, electrons));
          dn = std::round(electrons * k);
        }
        dn = std::min(adc_max, std::max(0.0, dn));
        px[c] = lut[static_cast<std::size_t>(dn)];
      }
      if (planes == 1) px[1] = px[2] = px[0];
      std::uint8_t* p = row + static_cast<std::ptrdiff_t>(x) * bpp;
      switch (fmt) {
        case PixelFormat::GRAY8: p[0] = px[0]; break;
        case PixelFormat::RGB: p[0] = px[0]; p[1] = px[1]; p[2] = px[2]; break;
        case PixelFormat::BGR: p[0] = px[2]; p[1] = px[1]; p[2] = px[0]; break;
        case PixelFormat::BGRx: p[0] = px[2]; p[1] = px[1]; p[2] = px[0]; p[3] = 0xff; break;
      }
    }
  }
}

}  // namespace nae::sim
