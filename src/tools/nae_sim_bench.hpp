// nae-sim --bench: convergence statistics over many scenes x starts.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "control/exposure.hpp"
#include "control/nelder_mead_controller.hpp"
#include "metric/quality_metric.hpp"

namespace nae::tools {

struct BenchOptions {
  unsigned scenes = 10;           // procedural scenes (seeds 1..N), brightness log-spaced
  unsigned starts = 2;            // random starts per scene
  std::vector<std::string> files; // extra scene files (photos), each with `starts` starts
  int width = 160;
  int height = 120;
  unsigned delay = 2;
  unsigned frames = 200;          // per run
  ControlLimits limits;
  double frame_interval_us = 33333.0;
  MetricKind metric = MetricKind::NoiseAware;
  NoiseMethod noise_method = NoiseMethod::Masked;
  std::string controller = "noise-aware";
  std::uint64_t seed = 1;
  bool quiet = false;             // summary only
  NelderMeadParams nm;
};

// Prints one JSON line per run and a final summary line; returns the exit code.
int run_bench(const BenchOptions& options);

}  // namespace nae::tools
