// libFuzzer target: both exposure controllers' step() fed random measurements
// (finite, NaN, +-inf, huge), applied values that lag, get lost, come back clamped
// or non-finite, limit changes and resets.  Aborts when a command or best() is not
// finite, leaves the limits, or a command id does not increase.
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>

#include "control/make_controller.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace nae::fuzz;

double pick_double(FuzzedDataProvider& in, double lo, double hi) {
  switch (in.ConsumeIntegralInRange(0, 15)) {
    case 0: return std::numeric_limits<double>::quiet_NaN();
    case 1: return std::numeric_limits<double>::infinity();
    case 2: return -std::numeric_limits<double>::infinity();
    case 3: return in.ConsumeFloatingPoint<double>();  // any finite double, huge too
    case 4: {
      const auto bits = in.ConsumeIntegral<std::uint64_t>();  // any bit pattern
      double v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
    default: return in.ConsumeFloatingPointInRange(lo, hi);
  }
}

nae::ControlLimits pick_limits(FuzzedDataProvider& in) {
  nae::ControlLimits l;
  if (in.ConsumeBool()) return l;
  l.exposure_min_us = pick_double(in, 0.0, 1e5);
  l.exposure_max_us = pick_double(in, 0.0, 1e6);
  l.gain_min_db = pick_double(in, -20.0, 40.0);
  l.gain_max_db = pick_double(in, -20.0, 60.0);
  // The element's properties bound these; keep the fuzzer to physical magnitudes.
  auto physical = [](double v, double bound) { return std::isfinite(v) && std::fabs(v) > bound ? bound : v; };
  l.exposure_min_us = physical(l.exposure_min_us, 1e7);
  l.exposure_max_us = physical(l.exposure_max_us, 1e7);
  l.gain_min_db = physical(l.gain_min_db, 100.0);
  l.gain_max_db = physical(l.gain_max_db, 100.0);
  return l;
}

void check_value(const nae::ExposureGain& v, const nae::ControlLimits& raw, const char* what) {
  require_finite(v.exposure_us, what);
  require_finite(v.gain_db, what);
  const nae::ControlLimits l = nae::sanitize_limits(raw);
  const double tol = 1e-9;
  require(v.exposure_us >= l.exposure_min_us * (1 - tol) && v.exposure_us <= l.exposure_max_us * (1 + tol),
          "exposure within limits");
  require(v.gain_db >= l.gain_min_db - tol * (1 + std::fabs(l.gain_min_db)) &&
              v.gain_db <= l.gain_max_db + tol * (1 + std::fabs(l.gain_max_db)),
          "gain within limits");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  nae::ControlLimits limits = pick_limits(in);
  static const char* const kNames[] = {"noise-aware", "mean", "ladder"};
  std::unique_ptr<nae::ExposureController> ctrl =
      nae::make_controller(kNames[in.ConsumeIntegralInRange<int>(0, 2)], limits);
  require(ctrl != nullptr, "make_controller");

  nae::AppliedControls applied;
  applied.value.exposure_us = pick_double(in, 0.0, 1e5);
  applied.value.gain_db = pick_double(in, -10.0, 40.0);
  nae::ControlCommand pending;
  bool have_pending = false;
  unsigned delay = 0;
  std::uint64_t last_id = 0;

  for (int frame = 0; frame < 4000 && in.remaining_bytes() > 0; ++frame) {
    const auto op = in.ConsumeIntegral<std::uint8_t>();
    if (op == 0) {
      limits = pick_limits(in);
      ctrl->set_limits(limits);
    } else if (op == 1) {
      ctrl->reset();
    }
    // The camera: a command lands after 0-3 frames, sometimes clamped, sometimes lost.
    if (have_pending && delay-- == 0) {
      have_pending = false;
      switch (in.ConsumeIntegralInRange(0, 7)) {
        case 0: break;  // lost
        case 1: applied = {{pick_double(in, 0.0, 1e5), pick_double(in, -10.0, 40.0)}, pending.id}; break;
        default: applied = {pending.value, pending.id}; break;
      }
    }
    nae::FrameMeasurement m;
    m.score = pick_double(in, -5.0, 5.0);
    m.mean = pick_double(in, -1.0, 256.0);
    m.valid = in.ConsumeIntegralInRange(0, 7) != 0;

    const nae::ControllerOutput out = ctrl->step(m, applied);
    if (out.command) {
      check_value(out.command->value, limits, "command");
      require(out.command->id > last_id, "command ids strictly increase");
      last_id = out.command->id;
      pending = *out.command;
      have_pending = true;
      delay = in.ConsumeIntegralInRange(0u, 3u);
    }
    require_finite(ctrl->best().exposure_us, "best().exposure_us");
    require_finite(ctrl->best().gain_db, "best().gain_db");
  }
  return 0;
}
