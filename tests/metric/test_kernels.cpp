#include <gtest/gtest.h>

#include <cstdlib>
#include <random>

#include "image/image_ops.hpp"
#include "metric/plane_scan.hpp"
#include "metric/quality_metric.hpp"
#include "metric_reference.hpp"

namespace nae {
namespace {

using test::Plane;

Plane random_plane(int w, int h, unsigned seed) {
  Plane p(w, h);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, 255);
  for (auto& v : p.px) v = static_cast<std::uint8_t>(u(rng));
  return p;
}

TEST(Kernels, SimdAndScalarAgree) {
  QualityMetric m;  // for a real LUT
  std::vector<std::uint16_t> lut(detail::kKeyCount);
  for (std::uint32_t k = 0; k < detail::kKeyCount; ++k)
    lut[k] = static_cast<std::uint16_t>(std::lround(m.mapped_gradient_lut(detail::key_first_m2(k)) * 65535.0));
  std::uint32_t zero_below = 0;  // this LUT's own gamma cut
  while (lut[zero_below] == 0) ++zero_below;
  ASSERT_GT(zero_below, 1000u);
  const int rb[] = {0, 5, 20}, cb[] = {0, 3, 9};
  for (int w : {3, 9, 10, 17, 18, 25, 33, 34, 35, 64, 66, 97, 130}) {
    for (unsigned seed : {1u, 2u}) {
      const Plane p = seed == 1 ? random_plane(w, 22, seed) : test::structured(w, 22, 3.0, seed);
      const int iw = w - 2;
      const int cbw[] = {0, std::min(cb[1], iw), std::min(cb[2], iw), iw};
      // Level 0 (scalar) is the reference for SSE2 (1), AVX2 (2) and AVX-512 (3);
      // levels the CPU lacks run the best it has, so they compare trivially.
      std::vector<std::uint64_t> cells0;
      std::vector<std::uint32_t> kh0, ih0, ks0, kb0;
      std::uint64_t below0 = 0, at_lo0 = 0;
      std::uint32_t lo = 0, hi = 0;
      for (int level : {0, 1, 2, 3}) {
        std::vector<std::uint64_t> cells(6, 0);
        std::vector<std::uint32_t> kh(detail::kKeyCount, 0), ih(256, 0), ks(detail::kSampleBins, 0);
        detail::GradientScan spec;
        spec.lut = lut.data();
        spec.lut_zero_below = level == 0 ? 0 : zero_below;  // skipping changes nothing
        spec.row_bounds = rb;
        spec.col_bounds = cbw;
        spec.grid_rows = 2;
        spec.grid_cols = 3;
        spec.cell_sums = cells.data();
        spec.key_hist = kh.data();
        spec.intensity_hist = ih.data();
        spec.key_sample = ks.data();
        spec.key_sample_row_step = 3;
        detail::Scratch scratch;
        detail::scan_gradient(p.view(), spec, scratch, level);
        // A bracket around the median key of this plane.
        if (level == 0) {
          std::uint64_t total = 0, cum = 0;
          for (std::uint32_t c : kh) total += c;
          for (std::uint32_t k = 0; k < detail::kKeyCount && cum * 2 < total; ++k) {
            cum += kh[k];
            lo = k;
          }
          lo = std::min(lo, detail::kNoise16MaxThreshold);
          hi = std::min(lo + 3000, detail::kNoise16MaxThreshold);
          lo = lo > 1000 ? lo - 1000 : 0;
        }
        detail::KeyBracket kb;
        kb.want_sums = true;  // AVX2 and AVX-512 also sum |I * M| (the fused noise pass)
        kb.tau_low = 15;
        kb.tau_high = 235;
        kb.reset(lo, hi);
        // The fused row kernels also make the keys the gradient's cell sums read,
        // and the AVX2 one counts the intensity histogram's rows.
        std::vector<std::uint64_t> bcells(6, 0);
        std::vector<std::uint32_t> bih(256, 0);
        detail::GradientScan bspec = spec;
        bspec.key_hist = nullptr;
        bspec.key_sample = nullptr;
        bspec.cell_sums = bcells.data();
        bspec.intensity_hist = bih.data();
        bspec.bracket = &kb;
        detail::scan_gradient(p.view(), bspec, scratch, level);
        EXPECT_EQ(bcells, cells) << w << " level " << level;
        EXPECT_EQ(bih, ih) << w << " level " << level;
        if (kb.has_sums) {
          // Cumulative sums up to key t are scan_noise's sums for threshold t.
          detail::NoiseSums s = kb.at_or_below;
          const detail::NoiseSums at_lo = detail::scan_noise(p.view(), kb.lo, 15, 235, scratch, 0);
          EXPECT_EQ(s.sum_abs, at_lo.sum_abs) << w << " level " << level;
          EXPECT_EQ(s.count, at_lo.count) << w << " level " << level;
          for (std::uint32_t k = kb.lo + 1; k <= kb.hi; ++k) {
            s.sum_abs += kb.bin_sums[k - kb.lo - 1];
            s.count += kb.bin_unsat[k - kb.lo - 1];
            if ((k - kb.lo) % 97 != 0 && k != kb.hi) continue;  // spot checks
            const detail::NoiseSums ref = detail::scan_noise(p.view(), k, 15, 235, scratch, 0);
            ASSERT_EQ(s.sum_abs, ref.sum_abs) << w << " key " << k << " level " << level;
            ASSERT_EQ(s.count, ref.count) << w << " key " << k << " level " << level;
          }
        } else {
          EXPECT_LT(std::min(level, detail::active_simd_level()), 2) << "AVX2/AVX-512 sum when the CPU has them";
        }
        // The bracket's counts are those of the full histogram.
        std::uint64_t below = 0;
        for (std::uint32_t k = 0; k < kb.lo; ++k) below += kh[k];
        EXPECT_EQ(kb.below, below) << w << " level " << level;
        EXPECT_EQ(kb.at_lo, kh[kb.lo]) << w << " level " << level;
        for (std::uint32_t k = kb.lo + 1; k <= kb.hi; ++k)
          ASSERT_EQ(kb.bins[k - kb.lo - 1], kh[k]) << w << " key " << k << " level " << level;
        if (level == 0) {
          cells0 = cells;
          kh0 = kh;
          ih0 = ih;
          ks0 = ks;
          below0 = kb.below;
          at_lo0 = kb.at_lo;
          kb0 = kb.bins;
        } else {
          EXPECT_EQ(cells, cells0) << w << " level " << level;
          EXPECT_EQ(kh, kh0) << w << " level " << level;
          EXPECT_EQ(ih, ih0) << w << " level " << level;
          EXPECT_EQ(ks, ks0) << w << " level " << level;
          EXPECT_EQ(kb.bins, kb0) << w << " level " << level;
          EXPECT_EQ(kb.below, below0) << w << " level " << level;
          EXPECT_EQ(kb.at_lo, at_lo0) << w << " level " << level;
        }
        for (std::uint32_t thr : {0u, 50u, 2000u, 32760u, 32761u, 100000u, detail::kMaxM2}) {
          const detail::NoiseSums n = detail::scan_noise(p.view(), thr, 15, 235, scratch, level);
          const detail::NoiseSums n0 = detail::scan_noise(p.view(), thr, 15, 235, scratch, 0);
          EXPECT_EQ(n.sum_abs, n0.sum_abs) << w << " thr=" << thr << " level " << level;
          EXPECT_EQ(n.count, n0.count) << w << " thr=" << thr << " level " << level;
        }
      }
    }
  }
}

// The run-time dispatch compiles out off x86-64 (aarch64: the scalar kernels,
// issue 17); on x86-64 SSE2 is always there.
TEST(Kernels, DispatchLevelFitsTheArchitecture) {
#if defined(__x86_64__)
  EXPECT_GE(detail::active_simd_level(), std::getenv("NAE_SIMD_LEVEL") ? 0 : 1);
  EXPECT_LE(detail::active_simd_level(), 3);
#elif defined(__aarch64__) && defined(__ARM_NEON)
  // NEON is part of aarch64: level 1 (the SSE2 level's kernels in NEON) unless capped.
  EXPECT_EQ(detail::active_simd_level(),
            std::getenv("NAE_SIMD_LEVEL") && std::getenv("NAE_SIMD_LEVEL")[0] == '0' ? 0 : 1);
#else
  EXPECT_EQ(detail::active_simd_level(), 0);
#endif
}

TEST(Kernels, NoiseSumsMatchBruteForce) {
  const Plane p = random_plane(41, 13, 5u);
  detail::Scratch scratch;
  for (std::uint32_t thr : {100u, 30000u, 500000u}) {
    std::uint64_t sum = 0, cnt = 0;
    for (int y = 1; y < 12; ++y)
      for (int x = 1; x < 40; ++x) {
        const int c = p.at(x, y);
        if (test::ref_sobel(p.view(), x, y).m2() <= thr && c >= 20 && c <= 200) {
          sum += static_cast<std::uint64_t>(std::abs(test::ref_immerkaer(p.view(), x, y)));
          ++cnt;
        }
      }
    const detail::NoiseSums n = detail::scan_noise(p.view(), thr, 20, 200, scratch);
    EXPECT_EQ(n.sum_abs, sum);
    EXPECT_EQ(n.count, cnt);
  }
}


// The intensity histogram against a plain count, in both of IntensityCounter's
// modes (sub-histograms below kPairMinPixels, the pair table from there), at
// every level and through each path that counts it: the histogram-only scan,
// the key pass and the fused bracket pass (AVX2 counts in its column loop).
// Odd widths leave a pixel without a pair partner; flat runs take the one-bin
// shortcut; a second scan with the same scratch checks the table was cleared.
TEST(Kernels, IntensityHistogramCountsEveryPixel) {
  struct Size {
    int w, h;
  };
  const std::size_t pair_min = detail::IntensityCounter::kPairMinPixels;
  ASSERT_LT(std::size_t{362} * 362, pair_min);
  ASSERT_GE(std::size_t{64} * 2050, pair_min);
  // Below, just above (odd width) and just above (narrow) kPairMinPixels = 2^17.
  for (const Size s : {Size{9, 7}, Size{362, 362}, Size{1025, 129}, Size{64, 2050}}) {
    const bool pair_mode = static_cast<std::size_t>(s.w) * s.h >= pair_min;
    for (unsigned seed : {3u, 4u}) {
      Plane p = random_plane(s.w, s.h, seed);
      // Flat runs, an alternating two-value run and a clipped band.
      for (int y = 0; y < s.h; y += 3)
        for (int x = 0; x < s.w; ++x) p.at(x, y) = y % 2 ? 255 : static_cast<std::uint8_t>(x % 2 ? 7 : 200);
      for (int x = 0; x < s.w / 2; ++x) p.at(x, s.h / 2) = 0;
      std::vector<std::uint32_t> expect(256, 0);
      for (std::uint8_t v : p.px) ++expect[v];
      // The same pixels through a view whose row stride exceeds its width.
      const int stride = s.w + 5;
      std::vector<std::uint8_t> padded(static_cast<std::size_t>(stride) * s.h, 99);
      for (int y = 0; y < s.h; ++y)
        std::copy(p.px.begin() + static_cast<std::ptrdiff_t>(y) * s.w,
                  p.px.begin() + static_cast<std::ptrdiff_t>(y + 1) * s.w,
                  padded.begin() + static_cast<std::ptrdiff_t>(y) * stride);
      const ImageView views[] = {p.view(), ImageView(padded.data(), s.w, s.h, stride, 1)};
      for (int level : {0, 1, 2, 3}) {
        detail::Scratch scratch;
        for (int path = 0; path < 3; ++path)
          for (const ImageView& v : views) {
            std::vector<std::uint32_t> ih(256, 0), kh(detail::kKeyCount, 0);
            detail::GradientScan spec;
            spec.intensity_hist = ih.data();
            detail::KeyBracket kb;
            if (path == 1) spec.key_hist = kh.data();
            if (path == 2) {
              kb.want_sums = true;
              kb.tau_low = 15;
              kb.tau_high = 235;
              kb.reset(100, 400);
              spec.bracket = &kb;
            }
            detail::scan_gradient(v, spec, scratch, level);
            EXPECT_EQ(scratch.intensity.pairs(), pair_mode) << s.w << "x" << s.h;
            ASSERT_EQ(ih, expect) << s.w << "x" << s.h << " seed " << seed << " level " << level
                                  << " path " << path << " stride " << v.row_stride;
          }
      }
    }
  }
}
TEST(ImageOps, DownscaleBoxMeansAndStrides) {
  Plane p(5, 4);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) p.at(x, y) = static_cast<std::uint8_t>(10 * x + y);
  std::vector<std::uint8_t> out;
  const ImageView d = downscale_box(p.view(), 2, out);
  ASSERT_TRUE(d.valid());
  EXPECT_EQ(d.width, 2);
  EXPECT_EQ(d.height, 2);
  // Block (0,0): 0,10,1,11 -> 5.5 rounds to 6; block (1,1): 20,30,22,32... -> 26.5 -> 27
  EXPECT_EQ(d.at(0, 0), 6);
  EXPECT_EQ(d.at(1, 0), 26);
  EXPECT_EQ(d.at(0, 1), 8);
  EXPECT_EQ(d.at(1, 1), 28);
  // Same through a strided view.
  std::vector<std::uint8_t> inter(5u * 4u * 2u, 99);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) inter[static_cast<std::size_t>(y * 10 + x * 2)] = p.at(x, y);
  std::vector<std::uint8_t> out2;
  const ImageView d2 = downscale_box(ImageView(inter.data(), 5, 4, 10, 2), 2, out2);
  EXPECT_EQ(out, out2);
  EXPECT_EQ(d2.row_stride, 2);
  EXPECT_FALSE(downscale_box(p.view(), 0, out).valid());
  EXPECT_FALSE(downscale_box(p.view(), 5, out).valid());
  const ImageView same = downscale_box(p.view(), 1, out);
  EXPECT_EQ(out, p.px);
  EXPECT_EQ(same.width, 5);
}

TEST(ImageOps, SplitPlanesAndLumaMatchPerChannelGathers) {
  std::mt19937 rng(77);
  std::uniform_int_distribution<int> u(0, 255);
  for (int ps : {3, 4}) {
    for (int w : {1, 5, 15, 16, 17, 33, 70}) {
      const int h = 3;
      const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(w) * ps + 7;
      std::vector<std::uint8_t> buf(static_cast<std::size_t>(stride * h));
      for (auto& v : buf) v = static_cast<std::uint8_t>(u(rng));
      // RGB order and BGR order (OpenCV) over the same bytes; xRGB for 4 bytes.
      for (int order = 0; order < 3; ++order) {
        if (order == 2 && ps != 4) continue;
        const bool bgr = order == 1;
        const std::uint8_t* d = buf.data() + (order == 2 ? 1 : 0);
        const ImageView c0(d, w, h, stride, ps), c1(d + 1, w, h, stride, ps), c2(d + 2, w, h, stride, ps);
        const ImageView& r = bgr ? c2 : c0;
        const ImageView& b = bgr ? c0 : c2;
        std::vector<std::uint8_t> out[3];
        ImageView planes[3];
        ASSERT_TRUE(split_planes(r, c1, b, out, planes));
        std::vector<std::uint8_t> ref;
        const ImageView* in[3] = {&r, &c1, &b};
        for (int c = 0; c < 3; ++c) {
          pack_copy(*in[c], ref);
          EXPECT_EQ(out[c], ref) << "ps=" << ps << " w=" << w << " c=" << c;
          EXPECT_TRUE(planes[c].packed());
        }
        // Planar (SIMD) luma equals strided (scalar) luma bit for bit.
        std::vector<std::uint8_t> l_strided, l_planar;
        luma_bt601(r, c1, b, l_strided);
        luma_bt601(planes[0], planes[1], planes[2], l_planar);
        EXPECT_EQ(l_strided, l_planar) << "ps=" << ps << " w=" << w;
      }
    }
  }
  std::vector<std::uint8_t> out[3];
  ImageView planes[3];
  Plane a(4, 4), b(5, 4);
  EXPECT_FALSE(split_planes(a.view(), b.view(), a.view(), out, planes));
}

}  // namespace
}  // namespace nae
