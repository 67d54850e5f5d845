// The emulated webcam's sensor: camera simulator -> limited-range YUYV + stamp.
#include "uvc/uvc_camera.hpp"

#include <cmath>

namespace nae::uvc {

std::string UvcCameraParams::validate() const {
  std::string e = format.validate();
  if (e.empty()) e = controls.validate();
  if (e.empty() && format.width < kStampMinWidth)
    e = "frame width must be >= " + std::to_string(kStampMinWidth) + " for the stamp";
  if (e.empty() && !(gain_db_per_code > 0.0 && gain_db_per_code <= 10.0))
    e = "gain dB per code must be in (0, 10]";
  if (e.empty() && (delay_frames < 1 || delay_frames > 8)) e = "delay must be 1..8 frames";
  if (e.empty()) e = sensor.validate();
  return e;
}

sim::SimParams simulator_params(const UvcCameraParams& p) {
  sim::SimParams s;
  s.sensor = p.sensor;
  s.delay_frames = p.delay_frames;
  s.frame_interval_us = p.format.frame_interval_100ns / 10.0;
  s.limits.exposure_min_us = 100.0 * p.controls.exposure_min;
  s.limits.exposure_max_us = 100.0 * p.controls.exposure_max;
  s.limits.gain_min_db = p.gain_db_per_code * p.controls.gain_min;
  s.limits.gain_max_db = p.gain_db_per_code * p.controls.gain_max;
  s.seed = p.noise_seed;
  s.initial = {100.0 * p.controls.exposure_def, p.gain_db_per_code * p.controls.gain_def};
  return s;
}

void UvcCamera::scene_size(const StreamFormat& f, int* width, int* height) {
  *width = f.width;
  *height = f.height - kStampRows;
}

UvcCamera::UvcCamera(sim::Scene scene, const UvcCameraParams& params)
    : params_(params), sim_(std::move(scene), simulator_params(params)) {
  last_exposure_ = params.controls.exposure_def;
  last_gain_ = params.controls.gain_def;
}

void UvcCamera::set_controls(const CameraControlValues& v) {
  // In an auto mode the driver cannot set the exposure time (the control stalls),
  // so the value the controls hold is the one in use either way.
  if (v.exposure_100us == last_exposure_ && v.gain_code == last_gain_) return;
  last_exposure_ = v.exposure_100us;
  last_gain_ = v.gain_code;
  ControlCommand c;
  c.id = ++command_id_;
  c.value = {100.0 * v.exposure_100us, params_.gain_db_per_code * v.gain_code};
  sim_.command(c);
}

UvcFrame UvcCamera::render(std::uint64_t index) {
  while (sim_.next_index() < index) sim_.render_next(nullptr, 0, sim::PixelFormat::GRAY8);
  const int w = params_.format.width;
  const int rows = params_.format.height - kStampRows;
  gray_.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(rows));
  const sim::FrameInfo info = sim_.render_next(gray_.data(), w, sim::PixelFormat::GRAY8);
  UvcFrame f;
  f.yuyv.resize(params_.format.frame_bytes());
  gray_to_limited_yuyv(gray_.data(), w, rows, f.yuyv.data());
  f.truth.frame = static_cast<std::uint32_t>(info.index);
  f.truth.exposure_100us = static_cast<std::uint16_t>(std::lround(info.applied.value.exposure_us / 100.0));
  f.truth.gain_code = static_cast<std::uint16_t>(
      std::lround(info.applied.value.gain_db / params_.gain_db_per_code));
  stamp_yuyv(f.truth, f.yuyv.data(), w, params_.format.height);
  double sum = 0.0;
  for (std::size_t i = 0; i < gray_.size(); ++i) sum += f.yuyv[2 * i];
  f.mean_luma = gray_.empty() ? 0.0 : sum / static_cast<double>(gray_.size());
  return f;
}

}  // namespace nae::uvc
