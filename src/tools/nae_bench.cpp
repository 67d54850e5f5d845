// nae-bench: single-threaded timings of the metric terms (paper Table IV) and,
// in the same run, a plain read of every frame byte from cache and from DRAM
// (the two floors).  Prints the
// Google Benchmark table, then medians and metric/floor ratios.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "metric/noise_estimator.hpp"
#include "metric/plane_scan.hpp"
#include "metric/quality_metric.hpp"

namespace {

struct Size {
  int w, h;
};
const Size kGraySizes[] = {{640, 480}, {800, 600}, {1280, 720}, {1600, 1200}, {1920, 1080}};
const Size kRgbSizes[] = {{800, 600}, {1600, 1200}};

// Photo-like content: smooth shading, edges, texture patches, sensor noise.
std::vector<std::uint8_t> make_frame(int w, int h, int channels, unsigned seed) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * channels);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 4.0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c) {
        double v = 120 + 70 * std::sin(x * 0.011 + c) * std::cos(y * 0.017);
        if ((x / 97 + y / 61) % 3 == 0) v += 50;
        if ((x / 5 + y / 7) % 11 == 0) v -= 35;
        v += noise(rng);
        px[(static_cast<std::size_t>(y) * w + x) * channels + c] =
            static_cast<std::uint8_t>(std::lround(std::fmin(255.0, std::fmax(0.0, v))));
      }
  return px;
}

// The floor must be a fast read, or the ratios flatter the metric: SSE2
// psadbw sums 16 bytes per instruction, which keeps up with memory bandwidth.
std::uint64_t read_all(const std::uint8_t* p, std::size_t n) {
  std::uint64_t total = 0;
  std::size_t i = 0;
#if defined(__SSE2__)
  __m128i acc0 = _mm_setzero_si128(), acc1 = _mm_setzero_si128();
  const __m128i zero = _mm_setzero_si128();
  for (; i + 32 <= n; i += 32) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i + 16));
    acc0 = _mm_add_epi64(acc0, _mm_sad_epu8(a, zero));
    acc1 = _mm_add_epi64(acc1, _mm_sad_epu8(b, zero));
  }
  const __m128i acc = _mm_add_epi64(acc0, acc1);
  total = static_cast<std::uint64_t>(_mm_cvtsi128_si64(acc)) +
          static_cast<std::uint64_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(acc, acc)));
#endif
  for (; i < n; ++i) total += p[i];
  return total;
}

// DRAM pool: copies of the frame filling g_pool_mib MiB (default 256, `--pool_mib=N`),
// cycled so that each call reads a frame that is not in any cache, as a fresh
// camera frame would be.  The pool must exceed the last-level cache the core can
// use: on the 2-vCPU EPYC VM `getconf LEVEL3_CACHE_SIZE` reports the host's 512 MB,
// but a byte-read over 16 MiB still runs at in-cache speed (46 GB/s) and over 64,
// 256 and 1024 MiB at 35, 24 and 24 GB/s, so 256 MiB reads from DRAM.  One pool
// is shared by all benchmarks and refilled per frame, so memory stays at one pool.
std::size_t g_pool_mib = 256;

const std::vector<std::uint8_t>& cold_pool(const std::vector<std::uint8_t>& frame, std::size_t& frames) {
  static std::vector<std::uint8_t> pool;
  frames = std::max<std::size_t>(4, (g_pool_mib << 20) / frame.size());
  const bool same = pool.size() == frames * frame.size() &&
                    std::equal(frame.begin(), frame.end(), pool.begin());
  if (!same) {
    pool.resize(frames * frame.size());
    for (std::size_t i = 0; i < frames; ++i)
      std::copy(frame.begin(), frame.end(), pool.begin() + static_cast<std::ptrdiff_t>(i * frame.size()));
  }
  return pool;
}

enum class Part { Floor, Gradient, Entropy, Noise, Full, FloorCold, FullCold };
const char* part_name(Part p) {
  switch (p) {
    case Part::Floor: return "floor";
    case Part::Gradient: return "gradient";
    case Part::Entropy: return "entropy";
    case Part::Noise: return "noise";
    case Part::Full: return "full";
    case Part::FloorCold: return "floor_cold";
    case Part::FullCold: return "full_cold";
  }
  return "?";
}

void bench_gray(benchmark::State& state, Size s, Part part) {
  const std::vector<std::uint8_t> px = make_frame(s.w, s.h, 1, 42);
  const nae::ImageView v(px.data(), s.w, s.h, s.w, 1);
  nae::QualityMetric metric;
  nae::NoiseEstimator noise;
  std::size_t frames = 0;
  const bool cold = part == Part::FloorCold || part == Part::FullCold;
  const std::uint8_t* pool = cold ? cold_pool(px, frames).data() : nullptr;
  std::size_t next = 0;
  auto cold_frame = [&] { return pool + (next++ % frames) * px.size(); };  // next frame of the DRAM pool
  for (auto _ : state) {
    switch (part) {
      case Part::FloorCold: benchmark::DoNotOptimize(read_all(cold_frame(), px.size())); break;
      case Part::FullCold: {
        const std::uint8_t* f = cold_frame();
        benchmark::DoNotOptimize(metric.evaluate(nae::ImageView(f, s.w, s.h, s.w, 1)).score);
        break;
      }
      case Part::Floor: benchmark::DoNotOptimize(read_all(px.data(), px.size())); break;
      case Part::Gradient: benchmark::DoNotOptimize(metric.gradient_term(v)); break;
      case Part::Entropy: benchmark::DoNotOptimize(metric.entropy_term(v)); break;
      case Part::Noise: benchmark::DoNotOptimize(noise.estimate(v).sigma); break;
      case Part::Full: benchmark::DoNotOptimize(metric.evaluate(v).score); break;
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(px.size()));
}

void bench_rgb(benchmark::State& state, Size s, Part part) {
  const std::vector<std::uint8_t> px = make_frame(s.w, s.h, 3, 43);
  const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(s.w) * 3;
  const nae::ImageView r(px.data(), s.w, s.h, stride, 3), g(px.data() + 1, s.w, s.h, stride, 3),
      b(px.data() + 2, s.w, s.h, stride, 3);
  nae::QualityMetric metric;
  nae::NoiseEstimator noise;
  std::size_t frames = 0;
  const bool cold = part == Part::FloorCold || part == Part::FullCold;
  const std::uint8_t* pool = cold ? cold_pool(px, frames).data() : nullptr;
  std::size_t next = 0;
  auto cold_frame = [&] { return pool + (next++ % frames) * px.size(); };  // next frame of the DRAM pool
  for (auto _ : state) {
    switch (part) {
      case Part::FloorCold: benchmark::DoNotOptimize(read_all(cold_frame(), px.size())); break;
      case Part::FullCold: {
        const std::uint8_t* f = cold_frame();
        benchmark::DoNotOptimize(metric
                                     .evaluate_rgb(nae::ImageView(f, s.w, s.h, stride, 3),
                                                   nae::ImageView(f + 1, s.w, s.h, stride, 3),
                                                   nae::ImageView(f + 2, s.w, s.h, stride, 3))
                                     .score);
        break;
      }
      case Part::Floor: benchmark::DoNotOptimize(read_all(px.data(), px.size())); break;
      case Part::Noise:
        benchmark::DoNotOptimize(noise.estimate(r).sigma + noise.estimate(g).sigma +
                                 noise.estimate(b).sigma);
        break;
      default: benchmark::DoNotOptimize(metric.evaluate_rgb(r, g, b).score); break;
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(px.size()));
}

// Collects median aggregates (CPU time of this single thread, so other load on
// a shared machine inflates them less than wall time) while printing as usual.
class MedianCollector : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> median_ms;
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const double ms =
          r.GetAdjustedCPUTime() / benchmark::GetTimeUnitMultiplier(r.time_unit) * 1e3;
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median")
        median_ms[r.run_name.function_name] = ms;
      else if (r.run_type == Run::RT_Iteration && r.repetitions <= 1)
        median_ms[r.run_name.function_name] = ms;  // no repetitions: the single run
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

std::string name(const char* fmt, Size s, Part p) {
  return std::string(fmt) + "/" + std::to_string(s.w) + "x" + std::to_string(s.h) + "/" + part_name(p);
}

}  // namespace

int main(int argc, char** argv) {
  const Part parts[] = {Part::Floor, Part::Gradient, Part::Entropy, Part::Noise,
                        Part::Full,  Part::FloorCold, Part::FullCold};
  for (Size s : kGraySizes)
    for (Part p : parts)
      benchmark::RegisterBenchmark(name("gray8", s, p).c_str(), bench_gray, s, p)
          ->Unit(benchmark::kMillisecond);
  for (Size s : kRgbSizes)
    for (Part p : {Part::Floor, Part::Noise, Part::Full, Part::FloorCold, Part::FullCold})
      benchmark::RegisterBenchmark(name("rgb", s, p).c_str(), bench_rgb, s, p)
          ->Unit(benchmark::kMillisecond);
  // Our one flag, taken out before Google Benchmark sees the arguments.
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--pool_mib=", 0) == 0) {
      const long mib = std::strtol(a.c_str() + 11, nullptr, 10);
      if (mib < 1 || mib > 65536) {
        std::fprintf(stderr, "nae-bench: --pool_mib must be 1..65536, got '%s'\n", a.c_str() + 11);
        return 1;
      }
      g_pool_mib = static_cast<std::size_t>(mib);
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  MedianCollector reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

#if defined(__aarch64__)
  static const char* const kLevelNames[] = {"scalar", "NEON", "AVX2", "AVX-512"};
#else
  static const char* const kLevelNames[] = {"scalar", "SSE2", "AVX2", "AVX-512"};
#endif
  std::printf("\nkernels: %s (NAE_SIMD_LEVEL=0..3 caps it)\n", kLevelNames[nae::detail::active_simd_level()]);
  std::printf("\nmedian CPU time of this thread.  Two floors, each a plain read of every frame byte:\n"
              "  floor      = the same frame re-read, so it sits in L2/L3 (an in-cache floor);\n"
              "  floor_cold = frames cycled through a %zu MiB pool, so each read comes from DRAM\n"
              "               (the memory-bandwidth floor).\n"
              "*_cold rows time the metric on the same pool and are compared with floor_cold;\n"
              "the other rows with the in-cache floor.  Like for like: full/floor, full_cold/floor_cold.\n",
              g_pool_mib);
  std::printf("%-28s %10s %10s %8s  %s\n", "frame/part", "median ms", "floor ms", "x floor", "floor kind");
  for (const auto& [key, ms] : reporter.median_ms) {
    const std::size_t slash = key.rfind('/');
    const std::string base = key.substr(0, slash);
    const bool cold = key.size() >= 5 && key.compare(key.size() - 5, 5, "_cold") == 0;
    const auto floor_it = reporter.median_ms.find(base + (cold ? "/floor_cold" : "/floor"));
    if (floor_it == reporter.median_ms.end() || key == floor_it->first) continue;
    std::printf("%-28s %10.3f %10.3f %8.1f  %s\n", key.c_str(), ms, floor_it->second,
                floor_it->second > 0 ? ms / floor_it->second : 0.0, cold ? "DRAM" : "in-cache");
  }
  return 0;
}
