// Analytic stand-in for a camera + metric: objective and mean intensity are closed-form
// functions of the applied (exposure, gain), with a command delay like a real sensor.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <functional>
#include <random>

#include "control/controller.hpp"
#include "control/exposure.hpp"

namespace nae::test {

struct FakeFrame {
  FrameMeasurement m;
  AppliedControls applied;
};

class FakeCamera {
 public:
  FakeCamera(const ControlLimits& l, ExposureGain start, unsigned delay) : limits_(l), delay_(delay) {
    applied_.value = start;
  }

  // Objective in normalised coordinates (u = log-exposure, v = gain), higher is better.
  std::function<double(double u, double v)> objective = [](double u, double v) {
    return 1.0 - ((u - 0.6) * (u - 0.6) + (v - 0.2) * (v - 0.2)) / 0.2;
  };
  double noise = 0.0;            // Gaussian score noise (std)
  double brightness_scale = 1.0;  // multiplies the light (scene change)
  double exposure_quantum_us = 0.0;
  bool drop_commands = false;
  bool invalid_when_dark = false;  // frames with mean < 10 are metric-invalid
  // Frames with a mean outside [valid_mean_min, valid_mean_max) are metric-invalid too (a
  // low-contrast scene whose edges pass the gamma cut only when bright).
  double valid_mean_min = 0.0;
  double valid_mean_max = 256.0;

  double u(const ExposureGain& v) const {
    return std::log(v.exposure_us / limits_.exposure_min_us) /
           std::log(limits_.exposure_max_us / limits_.exposure_min_us);
  }
  double v(const ExposureGain& x) const {
    return (x.gain_db - limits_.gain_min_db) / (limits_.gain_max_db - limits_.gain_min_db);
  }
  // A fraction of the pixels (a lamp, a window) lamp_ratio times brighter than the rest:
  // the mean then saturates slowly, like an indoor HDR scene's (0: one uniform surface).
  double lamp_fraction = 0.0;
  double lamp_ratio = 50.0;

  double mean_of(const ExposureGain& x) const {
    const double light = brightness_scale * x.exposure_us * std::pow(10.0, x.gain_db / 20.0) / 20000.0;
    auto code = [](double l) { return 255.0 * std::min(1.0, std::pow(std::max(0.0, l), 1.0 / 2.2)); };
    return (1.0 - lamp_fraction) * code(light) + lamp_fraction * code(lamp_ratio * light);
  }

  FakeFrame next() {
    while (!pending_.empty() && pending_.front().first <= index_) {
      applied_ = pending_.front().second;
      pending_.pop_front();
    }
    FakeFrame f;
    f.applied = applied_;
    f.m.mean = mean_of(applied_.value);
    f.m.score = objective(u(applied_.value), v(applied_.value)) + noise * gauss_(rng_);
    f.m.valid = !(invalid_when_dark && f.m.mean < 10.0) && f.m.mean >= valid_mean_min &&
                f.m.mean < valid_mean_max;
    if (!f.m.valid) f.m.score = 0.0;
    ++index_;
    return f;
  }

  void command(const ControlCommand& c) {
    if (drop_commands) return;
    AppliedControls a;
    a.command_id = c.id;
    a.value.exposure_us = std::min(limits_.exposure_max_us, std::max(limits_.exposure_min_us, c.value.exposure_us));
    a.value.gain_db = std::min(limits_.gain_max_db, std::max(limits_.gain_min_db, c.value.gain_db));
    if (exposure_quantum_us > 0.0)
      a.value.exposure_us = std::max(limits_.exposure_min_us,
                                     std::floor(a.value.exposure_us / exposure_quantum_us) * exposure_quantum_us);
    pending_.push_back({index_ + std::max(1u, delay_) - 1, a});
  }

  std::uint64_t index() const { return index_; }
  const AppliedControls& applied() const { return applied_; }

 private:
  ControlLimits limits_;
  unsigned delay_;
  std::uint64_t index_ = 0;
  AppliedControls applied_;
  std::deque<std::pair<std::uint64_t, AppliedControls>> pending_;
  std::mt19937 rng_{42};
  std::normal_distribution<double> gauss_{0.0, 1.0};
};

// Feeds frames until convergence or max_frames; returns frames used (-1: never converged).
struct RunResult {
  long frames_to_converge = -1;
  unsigned commands = 0;
  unsigned stale_used = 0;
  bool out_of_box = false;
};

inline RunResult run(ExposureController& c, FakeCamera& cam, unsigned max_frames,
                     const ControlLimits& l, bool stop_at_convergence = true) {
  RunResult r;
  std::uint64_t last_id = 0;
  for (unsigned k = 0; k < max_frames; ++k) {
    const FakeFrame f = cam.next();
    const ControllerOutput out = c.step(f.m, f.applied);
    if (out.used_frame && f.applied.command_id != last_id) ++r.stale_used;
    if (out.command) {
      const ExposureGain& v = out.command->value;
      if (!(v.exposure_us >= l.exposure_min_us - 1e-9 && v.exposure_us <= l.exposure_max_us + 1e-9 &&
            v.gain_db >= l.gain_min_db - 1e-9 && v.gain_db <= l.gain_max_db + 1e-9))
        r.out_of_box = true;
      cam.command(*out.command);
      last_id = out.command->id;
      ++r.commands;
    }
    if (out.converged && r.frames_to_converge < 0) {
      r.frames_to_converge = static_cast<long>(k) + 1;
      if (stop_at_convergence) break;
    }
  }
  return r;
}

}  // namespace nae::test
