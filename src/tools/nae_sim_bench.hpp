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
  // More controllers run on the same scenes and starts (sharing the sweep); empty: controller.
  std::vector<std::string> controllers;
  // Fixed starts run on every scene before the random ones (issue 15: 200 us / 0 dB,
  // 1 ms / 24 dB, 60 ms / 0 dB, 5 ms / 12 dB with --bench-issue-starts).
  std::vector<ExposureGain> fixed_starts;
  unsigned parity = 0;            // procedural scenes: 0 all, 1 odd seeds only, 2 even seeds only
  std::uint64_t seed = 1;
  bool quiet = false;             // summary only
  NelderMeadParams nm;
  // Second yardstick (0 seeds: off): the sweep's top `rescore_candidates` points and every
  // held setting re-scored on `rescore_seeds` noise seeds the sweep did not use
  // (nae::sim::rescore_best), which removes the sweep best's winner's-curse bias.
  unsigned rescore_candidates = 8;
  unsigned rescore_seeds = 24;
};

// The issue-15 starts (see BenchOptions::fixed_starts).
std::vector<ExposureGain> issue15_starts();

// Prints one JSON line per run and a summary line per controller; returns the exit code.
// Per run: frames to converge, held setting, the gap as a fraction of the swept score range
// and of (swept best - swept median of valid points), and the extreme ratios of a frame
// mean to the converged mean (mean of the run's last 10 frames) from frame 10 on; with
// rescore_seeds, both gaps again against the re-scored best (fields *_rescored).
int run_bench(const BenchOptions& options);

}  // namespace nae::tools
