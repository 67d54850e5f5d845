// The row kernels are written to auto-vectorise; GCC only does that from -O3
// (or -O2 with the dynamic cost model), so ask for it here whatever the buildtype.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("tree-vectorize", "vect-cost-model=dynamic")
#endif

#include "metric/plane_scan.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <cstring>

// Table lookups the vectoriser would turn into emulated gathers stay scalar.
#if defined(__GNUC__) && !defined(__clang__)
#define NAE_SCALAR_ONLY __attribute__((optimize("no-tree-vectorize")))
#else
#define NAE_SCALAR_ONLY
#endif

#if defined(__SSE2__)
#include <emmintrin.h>
#elif defined(__ARM_NEON) && defined(__aarch64__)
#include <arm_neon.h>
// Level 1 on aarch64 (NEON is part of the base architecture): the 8-lane kernels of the
// SSE2 level in NEON (Sobel keys, the bracket's counts, the noise pass).
#define NAE_HAVE_NEON_KERNELS 1
#endif
// AVX2 kernels are compiled with a target attribute and picked at run time, so
// the library still runs on any x86-64 (and builds on other architectures).
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define NAE_HAVE_AVX2_KERNELS 1
// GCC 12's AVX-512 intrinsics pass _mm512_undefined_epi32() as a don't-care
// operand, which -W(maybe-)uninitialized reports inside the header when inlined
// (GCC PR 105593); the warnings are silenced for the header's lines only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <immintrin.h>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#define NAE_AVX2 __attribute__((target("avx2")))
// AVX-512 (BW for 16-bit lanes, VBMI2 for vpcompressw), also picked at run time.
#define NAE_HAVE_AVX512_KERNELS 1
#define NAE_AVX512 __attribute__((target("avx512f,avx512bw,avx512vl,avx512vbmi2,popcnt")))
#endif

namespace nae::detail {
namespace {

// Hands out rows as packed byte pointers: straight from memory when the view is
// packed, otherwise gathered once into a 3-row ring, so strided views run the
// same kernel and give bit-identical results.
class RowSource {
 public:
  RowSource(const ImageView& v, Scratch& s) : v_(v), packed_(v.pixel_stride == 1) {
    if (!packed_) s.rows.resize(3 * static_cast<std::size_t>(v.width));
    ring_ = s.rows.data();
  }
  const std::uint8_t* get(int y) {
    if (packed_) return v_.row(y);
    std::uint8_t* dst = ring_ + static_cast<std::size_t>(y % 3) * static_cast<std::size_t>(v_.width);
    if (loaded_[y % 3] != y) {
      const std::uint8_t* src = v_.row(y);
      const std::ptrdiff_t ps = v_.pixel_stride;
      for (int x = 0; x < v_.width; ++x) dst[x] = src[x * ps];
      loaded_[y % 3] = y;
    }
    return dst;
  }

 private:
  const ImageView& v_;
  bool packed_;
  std::uint8_t* ring_ = nullptr;
  int loaded_[3] = {-1, -1, -1};
};

// True when the 16 bytes at p all equal p[0].
inline bool uniform16(const std::uint8_t* p) {
#if defined(__SSE2__)
  const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  return _mm_movemask_epi8(_mm_cmpeq_epi8(v, _mm_set1_epi8(static_cast<char>(p[0])))) == 0xFFFF;
#else
  std::uint8_t d = 0;
  for (int j = 1; j < 16; ++j) d |= static_cast<std::uint8_t>(p[j] ^ p[0]);
  return d == 0;
#endif
}

// True when the 16 keys at k all equal k[0].
inline bool uniform16(const std::uint16_t* k) {
#if defined(__SSE2__)
  const __m128i s = _mm_set1_epi16(static_cast<short>(k[0]));
  const __m128i a = _mm_cmpeq_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(k)), s);
  const __m128i b = _mm_cmpeq_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(k + 8)), s);
  return _mm_movemask_epi8(_mm_and_si128(a, b)) == 0xFFFF;
#else
  std::uint16_t d = 0;
  for (int j = 1; j < 16; ++j) d |= static_cast<std::uint16_t>(k[j] ^ k[0]);
  return d == 0;
#endif
}

// The two bytes at p as one pair-table index.  Either byte order works: the fold
// counts an entry for both of its bytes.
inline std::uint32_t pair_index(const std::uint8_t* p) {
  std::uint16_t w;
  std::memcpy(&w, p, sizeof w);
  return w;
}

// 16 pixels into an IntensityCounter's bins: a flat run as one increment into
// the sub-histograms h4[0..1023], else 8 pair increments (pairs, in pair mode)
// or 16 sub-histogram ones.
inline void histogram16(const std::uint8_t* __restrict p, std::uint32_t* __restrict h4,
                        std::uint32_t* __restrict pairs) {
  if (uniform16(p)) {
    h4[p[0]] += 16;
    return;
  }
  if (pairs) {
    for (int j = 0; j < 16; j += 2) ++pairs[pair_index(p + j)];
    return;
  }
  for (int j = 0; j < 16; j += 4) {
    ++h4[p[j]];
    ++h4[256 + p[j + 1]];
    ++h4[512 + p[j + 2]];
    ++h4[768 + p[j + 3]];
  }
}

void histogram_row(const std::uint8_t* __restrict p, int w, std::uint32_t* __restrict h4,
                   std::uint32_t* __restrict pairs) {
  std::uint32_t* h0 = h4;
  std::uint32_t* h1 = h4 + 256;
  std::uint32_t* h2 = h4 + 512;
  std::uint32_t* h3 = h4 + 768;
  int x = 0;
  for (; x + 16 <= w; x += 16) histogram16(p + x, h4, pairs);
  for (; x + 4 <= w; x += 4) {
    ++h0[p[x]];
    ++h1[p[x + 1]];
    ++h2[p[x + 2]];
    ++h3[p[x + 3]];
  }
  for (; x < w; ++x) ++h0[p[x]];
}

#if defined(__SSE2__)
// 8 pixels of one row as int16: columns i, i+1, i+2 (x-1, x, x+1).
struct Taps {
  __m128i l, m, r;
};
inline Taps load_taps(const std::uint8_t* p) {
  const __m128i z = _mm_setzero_si128();
  return {_mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)), z),
          _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + 1)), z),
          _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + 2)), z)};
}
inline void sobel16(const Taps& a, const Taps& b, const Taps& c, __m128i& gx, __m128i& gy) {
  const __m128i right = _mm_add_epi16(_mm_add_epi16(a.r, c.r), _mm_add_epi16(b.r, b.r));
  const __m128i left = _mm_add_epi16(_mm_add_epi16(a.l, c.l), _mm_add_epi16(b.l, b.l));
  const __m128i bottom = _mm_add_epi16(_mm_add_epi16(c.l, c.r), _mm_add_epi16(c.m, c.m));
  const __m128i top = _mm_add_epi16(_mm_add_epi16(a.l, a.r), _mm_add_epi16(a.m, a.m));
  gx = _mm_sub_epi16(right, left);
  gy = _mm_sub_epi16(bottom, top);
}
// key_of() on 4 int32 m2: min(m2, 32768 + ((m2 - 32768) >> 6)).
inline __m128i key32(__m128i m2) {
  const __m128i off = _mm_set1_epi32(static_cast<int>(kKeyExact));
  const __m128i t = _mm_add_epi32(_mm_srai_epi32(_mm_sub_epi32(m2, off), kKeyShift), off);
  const __m128i gt = _mm_cmpgt_epi32(m2, t);
  return _mm_or_si128(_mm_and_si128(gt, t), _mm_andnot_si128(gt, m2));
}
#endif

#if defined(NAE_HAVE_NEON_KERNELS)
// The SSE2 helpers in NEON: 8 pixels of one row as int16 at columns i, i+1, i+2.
struct TapsNeon {
  int16x8_t l, m, r;
};
inline TapsNeon load_taps_neon(const std::uint8_t* p) {
  return {vreinterpretq_s16_u16(vmovl_u8(vld1_u8(p))),
          vreinterpretq_s16_u16(vmovl_u8(vld1_u8(p + 1))),
          vreinterpretq_s16_u16(vmovl_u8(vld1_u8(p + 2)))};
}
inline void sobel_neon(const TapsNeon& a, const TapsNeon& b, const TapsNeon& c, int16x8_t& gx,
                       int16x8_t& gy) {
  const int16x8_t right = vaddq_s16(vaddq_s16(a.r, c.r), vaddq_s16(b.r, b.r));
  const int16x8_t left = vaddq_s16(vaddq_s16(a.l, c.l), vaddq_s16(b.l, b.l));
  const int16x8_t bottom = vaddq_s16(vaddq_s16(c.l, c.r), vaddq_s16(c.m, c.m));
  const int16x8_t top = vaddq_s16(vaddq_s16(a.l, a.r), vaddq_s16(a.m, a.m));
  gx = vsubq_s16(right, left);
  gy = vsubq_s16(bottom, top);
}
// key_of() on 4 int32 m2: min(m2, 32768 + ((m2 - 32768) >> 6)), as key32.
inline uint32x4_t key_neon(int32x4_t m2) {
  const int32x4_t off = vdupq_n_s32(static_cast<int>(kKeyExact));
  const int32x4_t t = vaddq_s32(vshrq_n_s32(vsubq_s32(m2, off), kKeyShift), off);
  return vreinterpretq_u32_s32(vminq_s32(m2, t));
}
// Immerkaer's |I * M| (eq. 5) of 8 pixels; at most 16 * 255, so int16 holds it.
inline int16x8_t immerkaer_neon(const TapsNeon& a, const TapsNeon& b, const TapsNeon& c) {
  const int16x8_t va = vsubq_s16(vaddq_s16(a.l, a.r), vaddq_s16(a.m, a.m));
  const int16x8_t vb = vsubq_s16(vaddq_s16(b.l, b.r), vaddq_s16(b.m, b.m));
  const int16x8_t vc = vsubq_s16(vaddq_s16(c.l, c.r), vaddq_s16(c.m, c.m));
  return vabsq_s16(vsubq_s16(vaddq_s16(va, vc), vaddq_s16(vb, vb)));
}

// sobel_keys for the 8-column blocks of [0, iw); returns the first column left.
int sobel_keys_neon(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c, int iw,
                    std::uint16_t* keys) {
  int i = 0;
  for (; i + 8 <= iw; i += 8) {
    int16x8_t gx, gy;
    sobel_neon(load_taps_neon(a + i), load_taps_neon(b + i), load_taps_neon(c + i), gx, gy);
    const int32x4_t lo = vmlal_s16(vmull_s16(vget_low_s16(gx), vget_low_s16(gx)), vget_low_s16(gy),
                                   vget_low_s16(gy));
    const int32x4_t hi = vmlal_high_s16(vmull_high_s16(gx, gx), gy, gy);
    // Keys are < 65536 (key_of(kMaxM2) = 64768): narrowing keeps them.
    vst1q_u16(keys + i, vcombine_u16(vmovn_u32(key_neon(lo)), vmovn_u32(key_neon(hi))));
  }
  return i;
}

// The bracket's counts of keys < lo and == lo over the 8-key blocks of [0, n).
int count_below_neon(const std::uint16_t* keys, int n, std::uint32_t lo, std::uint64_t& below,
                     std::uint64_t& at_lo) {
  const uint16x8_t lo_v = vdupq_n_u16(static_cast<std::uint16_t>(lo));
  int i = 0;
  while (i + 8 <= n) {
    // uint16 lane counters gain at most 1 per step: flushed every 32768 steps.
    uint16x8_t lt_acc = vdupq_n_u16(0), eq_acc = vdupq_n_u16(0);
    for (int steps = 0; steps < 32768 && i + 8 <= n; ++steps, i += 8) {
      const uint16x8_t k = vld1q_u16(keys + i);
      lt_acc = vsubq_u16(lt_acc, vcltq_u16(k, lo_v));  // true lanes are 0xFFFF: +1
      eq_acc = vsubq_u16(eq_acc, vceqq_u16(k, lo_v));
    }
    below += vaddlvq_u16(lt_acc);
    at_lo += vaddlvq_u16(eq_acc);
  }
  return i;
}

// noise_row_sse2 in NEON (the same 16-bit exactness argument, kNoise16MaxThreshold).
int noise_row_neon(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c, int iw,
                   std::uint32_t thr16, int tl, int th, std::uint64_t& sum_out,
                   std::uint64_t& cnt_out) {
  const int16x8_t clamp = vdupq_n_s16(181);
  const uint16x8_t thr = vdupq_n_u16(static_cast<std::uint16_t>(thr16));
  const int16x8_t lo = vdupq_n_s16(static_cast<short>(tl - 1));
  const int16x8_t hi = vdupq_n_s16(static_cast<short>(th + 1));
  const uint16x8_t one = vdupq_n_u16(1);
  int i = 0;
  while (i + 8 <= iw) {
    // uint32 lanes: at most 2 * 4080 per lane per step, flushed every 4096 steps.
    uint32x4_t acc_sum = vdupq_n_u32(0), acc_cnt = vdupq_n_u32(0);
    for (int steps = 0; steps < 4096 && i + 8 <= iw; ++steps, i += 8) {
      const TapsNeon ta = load_taps_neon(a + i), tb = load_taps_neon(b + i),
                     tc = load_taps_neon(c + i);
      int16x8_t gx, gy;
      sobel_neon(ta, tb, tc, gx, gy);
      const uint16x8_t ax = vreinterpretq_u16_s16(vminq_s16(vabsq_s16(gx), clamp));
      const uint16x8_t ay = vreinterpretq_u16_s16(vminq_s16(vabsq_s16(gy), clamp));
      const uint16x8_t m2 = vmlaq_u16(vmulq_u16(ax, ax), ay, ay);  // <= 65522
      const uint16x8_t take =
          vandq_u16(vcleq_u16(m2, thr), vandq_u16(vcgtq_s16(tb.m, lo), vcltq_s16(tb.m, hi)));
      const uint16x8_t ar = vandq_u16(vreinterpretq_u16_s16(immerkaer_neon(ta, tb, tc)), take);
      acc_sum = vpadalq_u16(acc_sum, ar);
      acc_cnt = vpadalq_u16(acc_cnt, vandq_u16(take, one));
    }
    sum_out += vaddlvq_u32(acc_sum);
    cnt_out += vaddlvq_u32(acc_cnt);
  }
  return i;
}
#endif

#if defined(NAE_HAVE_AVX2_KERNELS)
struct Taps256 {
  __m256i l, m, r;
};
NAE_AVX2 inline Taps256 load_taps256(const std::uint8_t* p) {
  return {_mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))),
          _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 1))),
          _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 2)))};
}
NAE_AVX2 inline void sobel256(const Taps256& a, const Taps256& b, const Taps256& c, __m256i& gx,
                              __m256i& gy) {
  const __m256i right = _mm256_add_epi16(_mm256_add_epi16(a.r, c.r), _mm256_add_epi16(b.r, b.r));
  const __m256i left = _mm256_add_epi16(_mm256_add_epi16(a.l, c.l), _mm256_add_epi16(b.l, b.l));
  const __m256i bottom = _mm256_add_epi16(_mm256_add_epi16(c.l, c.r), _mm256_add_epi16(c.m, c.m));
  const __m256i top = _mm256_add_epi16(_mm256_add_epi16(a.l, a.r), _mm256_add_epi16(a.m, a.m));
  gx = _mm256_sub_epi16(right, left);
  gy = _mm256_sub_epi16(bottom, top);
}

// key_of(gx^2 + gy^2) for 16 pixels as min(m2, (m2 >> 6) + 32256), m2 saturated
// to 16 bits: equal to key_of for every m2 because 32768 is a multiple of 64.
// unpack and pack work within 128-bit lanes, so the pixel order survives.
NAE_AVX2 inline __m256i keys256(__m256i gx, __m256i gy) {
  const __m256i plo = _mm256_unpacklo_epi16(gx, gy), phi = _mm256_unpackhi_epi16(gx, gy);
  const __m256i m2lo = _mm256_madd_epi16(plo, plo), m2hi = _mm256_madd_epi16(phi, phi);
  const __m256i m2 = _mm256_packus_epi32(m2lo, m2hi);
  const __m256i coarse = _mm256_packus_epi32(_mm256_srli_epi32(m2lo, kKeyShift),
                                             _mm256_srli_epi32(m2hi, kKeyShift));
  constexpr int kCoarseOffset = static_cast<int>(kKeyExact - (kKeyExact >> kKeyShift));
  static_assert(kKeyExact % (1u << kKeyShift) == 0, "keys256 needs 64 | kKeyExact");
  return _mm256_min_epu16(m2, _mm256_add_epi16(coarse, _mm256_set1_epi16(static_cast<short>(kCoarseOffset))));
}
// |I * M| (Immerkaer's response) for 16 pixels.
NAE_AVX2 inline __m256i immerkaer256(const Taps256& a, const Taps256& b, const Taps256& c) {
  const __m256i va = _mm256_sub_epi16(_mm256_add_epi16(a.l, a.r), _mm256_add_epi16(a.m, a.m));
  const __m256i vb = _mm256_sub_epi16(_mm256_add_epi16(b.l, b.r), _mm256_add_epi16(b.m, b.m));
  const __m256i vc = _mm256_sub_epi16(_mm256_add_epi16(c.l, c.r), _mm256_add_epi16(c.m, c.m));
  return _mm256_abs_epi16(_mm256_sub_epi16(_mm256_add_epi16(va, vc), _mm256_add_epi16(vb, vb)));
}

// Returns the first column not processed.
NAE_AVX2 int sobel_keys_avx2(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c,
                             int iw, std::uint16_t* keys) {
  int i = 0;
  for (; i + 16 <= iw; i += 16) {
    __m256i gx, gy;
    sobel256(load_taps256(a + i), load_taps256(b + i), load_taps256(c + i), gx, gy);
    // unpack/pack work within 128-bit lanes, so the pixel order survives the round trip.
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(keys + i), keys256(gx, gy));
  }
  return i;
}
#endif

#if defined(NAE_HAVE_AVX512_KERNELS)
struct Taps512 {
  __m512i l, m, r;
};
NAE_AVX512 inline Taps512 load_taps512(const std::uint8_t* p) {
  return {_mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p))),
          _mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 1))),
          _mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 2)))};
}
NAE_AVX512 inline void sobel512(const Taps512& a, const Taps512& b, const Taps512& c, __m512i& gx,
                                __m512i& gy) {
  const __m512i right = _mm512_add_epi16(_mm512_add_epi16(a.r, c.r), _mm512_add_epi16(b.r, b.r));
  const __m512i left = _mm512_add_epi16(_mm512_add_epi16(a.l, c.l), _mm512_add_epi16(b.l, b.l));
  const __m512i bottom = _mm512_add_epi16(_mm512_add_epi16(c.l, c.r), _mm512_add_epi16(c.m, c.m));
  const __m512i top = _mm512_add_epi16(_mm512_add_epi16(a.l, a.r), _mm512_add_epi16(a.m, a.m));
  gx = _mm512_sub_epi16(right, left);
  gy = _mm512_sub_epi16(bottom, top);
}

// keys256 and immerkaer256 for 32 pixels.
NAE_AVX512 inline __m512i keys512(__m512i gx, __m512i gy) {
  const __m512i plo = _mm512_unpacklo_epi16(gx, gy), phi = _mm512_unpackhi_epi16(gx, gy);
  const __m512i m2lo = _mm512_madd_epi16(plo, plo), m2hi = _mm512_madd_epi16(phi, phi);
  const __m512i m2 = _mm512_packus_epi32(m2lo, m2hi);
  const __m512i coarse = _mm512_packus_epi32(_mm512_srli_epi32(m2lo, kKeyShift),
                                             _mm512_srli_epi32(m2hi, kKeyShift));
  constexpr int kCoarseOffset = static_cast<int>(kKeyExact - (kKeyExact >> kKeyShift));
  return _mm512_min_epu16(m2, _mm512_add_epi16(coarse, _mm512_set1_epi16(static_cast<short>(kCoarseOffset))));
}
NAE_AVX512 inline __m512i immerkaer512(const Taps512& a, const Taps512& b, const Taps512& c) {
  const __m512i va = _mm512_sub_epi16(_mm512_add_epi16(a.l, a.r), _mm512_add_epi16(a.m, a.m));
  const __m512i vb = _mm512_sub_epi16(_mm512_add_epi16(b.l, b.r), _mm512_add_epi16(b.m, b.m));
  const __m512i vc = _mm512_sub_epi16(_mm512_add_epi16(c.l, c.r), _mm512_add_epi16(c.m, c.m));
  return _mm512_abs_epi16(_mm512_sub_epi16(_mm512_add_epi16(va, vc), _mm512_add_epi16(vb, vb)));
}

NAE_AVX512 int sobel_keys_avx512(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c,
                                 int iw, std::uint16_t* keys) {
  int i = 0;
  for (; i + 32 <= iw; i += 32) {
    __m512i gx, gy;
    sobel512(load_taps512(a + i), load_taps512(b + i), load_taps512(c + i), gx, gy);
    // As in AVX2: unpack and pack stay within 128-bit lanes, so the order survives.
    _mm512_storeu_si512(keys + i, keys512(gx, gy));
  }
  return i;
}
#endif

// The best level the CPU has, capped by NAE_SIMD_LEVEL=0..3 when set (to time or
// check the lower levels on a machine that has the higher ones).
int best_simd_level() {
  static const int level = [] {
#if defined(NAE_HAVE_AVX2_KERNELS)
    int best = (__builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vbmi2")) ? 3
               : __builtin_cpu_supports("avx2")                                              ? 2
                                                                                             : 1;
#elif defined(__SSE2__) || defined(NAE_HAVE_NEON_KERNELS)
    int best = 1;
#else
    int best = 0;
#endif
    if (const char* cap = std::getenv("NAE_SIMD_LEVEL")) {
      if (cap[0] >= '0' && cap[0] <= '3' && cap[1] == '\0') best = std::min(best, cap[0] - '0');
    }
    return best;
  }();
  return level;
}

// keys[i] for interior column x = i + 1, i in [0, w-2).
void sobel_keys(const std::uint8_t* __restrict a, const std::uint8_t* __restrict b,
                const std::uint8_t* __restrict c, int iw, std::uint16_t* __restrict keys,
                int simd) {
  int i = 0;
#if defined(NAE_HAVE_AVX2_KERNELS)
#if defined(NAE_HAVE_AVX512_KERNELS)
  if (simd >= 3) i = sobel_keys_avx512(a, b, c, iw, keys);
#endif
  if (simd >= 2) i += sobel_keys_avx2(a + i, b + i, c + i, iw - i, keys + i);
#endif
#if defined(__SSE2__)
  if (simd >= 1) {
    const __m128i bias32 = _mm_set1_epi32(32768);
    const __m128i bias16 = _mm_set1_epi16(static_cast<short>(0x8000));
    for (; i + 8 <= iw; i += 8) {
      __m128i gx, gy;
      sobel16(load_taps(a + i), load_taps(b + i), load_taps(c + i), gx, gy);
      const __m128i m2lo = _mm_madd_epi16(_mm_unpacklo_epi16(gx, gy), _mm_unpacklo_epi16(gx, gy));
      const __m128i m2hi = _mm_madd_epi16(_mm_unpackhi_epi16(gx, gy), _mm_unpackhi_epi16(gx, gy));
      // Keys are < 65536: shift to signed range, pack with signed saturation, shift back.
      const __m128i klo = _mm_sub_epi32(key32(m2lo), bias32);
      const __m128i khi = _mm_sub_epi32(key32(m2hi), bias32);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(keys + i),
                       _mm_xor_si128(_mm_packs_epi32(klo, khi), bias16));
    }
  }
#elif defined(NAE_HAVE_NEON_KERNELS)
  if (simd >= 1) i = sobel_keys_neon(a, b, c, iw, keys);
#else
  (void)simd;
#endif
  for (; i < iw; ++i) {
    const int gx = (a[i + 2] + 2 * b[i + 2] + c[i + 2]) - (a[i] + 2 * b[i] + c[i]);
    const int gy = (c[i] + 2 * c[i + 1] + c[i + 2]) - (a[i] + 2 * a[i + 1] + a[i + 2]);
    const std::uint32_t m2 = static_cast<std::uint32_t>(gx * gx + gy * gy);
    keys[i] = static_cast<std::uint16_t>(
        m2 < kKeyExact ? m2 : kKeyExact + ((m2 - kKeyExact) >> kKeyShift));
  }
}

#if defined(NAE_HAVE_AVX2_KERNELS) || defined(NAE_HAVE_NEON_KERNELS)
// pshufb controls that move the uint16 lanes selected by an 8-bit mask to the
// front (left-pack), 4 KB: the AVX2 stand-in for AVX-512's vpcompressw (NEON's
// tbl reads the same controls: 0x80 is out of range there too, so it gives 0).
struct PackTable {
  alignas(16) std::uint8_t ctl[256][16];
  PackTable() {
    for (int m = 0; m < 256; ++m) {
      int j = 0;
      for (int lane = 0; lane < 8; ++lane)
        if (m & (1 << lane)) {
          ctl[m][2 * j] = static_cast<std::uint8_t>(2 * lane);
          ctl[m][2 * j + 1] = static_cast<std::uint8_t>(2 * lane + 1);
          ++j;
        }
      for (; j < 8; ++j) ctl[m][2 * j] = ctl[m][2 * j + 1] = 0x80;
    }
  }
};
const PackTable kPackTable;
#endif

#if defined(NAE_HAVE_NEON_KERNELS)
// select_keys_avx2 in NEON, 8 keys a step: appends the keys k with lo < k <= hi of
// keys[0, n) to out (room for n + 8), in order.  Returns the number of keys read.
int select_keys_neon(const std::uint16_t* keys, int n, std::uint32_t lo, std::uint32_t hi,
                     std::uint16_t* out, std::size_t& m) {
  // Keys are 16-bit: hi >= 0xFFFF (the LUT's gamma cut) bounds nothing.
  const uint16x8_t lo_v = vdupq_n_u16(static_cast<std::uint16_t>(lo));
  const uint16x8_t hi_v =
      vdupq_n_u16(static_cast<std::uint16_t>(std::min<std::uint32_t>(hi, 0xFFFFu)));
  alignas(16) static const std::uint16_t kLaneBits[8] = {1, 2, 4, 8, 16, 32, 64, 128};
  const uint16x8_t bits = vld1q_u16(kLaneBits);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const uint16x8_t k = vld1q_u16(keys + i);
    const uint16x8_t sel = vandq_u16(vcgtq_u16(k, lo_v), vcleq_u16(k, hi_v));
    const unsigned mask = vaddvq_u16(vandq_u16(sel, bits));
    const uint8x16_t ctl = vld1q_u8(kPackTable.ctl[mask]);
    vst1q_u16(out + m, vreinterpretq_u16_u8(vqtbl1q_u8(vreinterpretq_u8_u16(k), ctl)));
    m += static_cast<std::size_t>(__builtin_popcount(mask));
  }
  return i;
}
#endif

#if defined(NAE_HAVE_AVX2_KERNELS)
// Stores the uint16 lanes of v selected by mask8, left-packed, at out (16 bytes written).
NAE_AVX2 inline void pack_store(std::uint16_t* out, __m128i v, unsigned mask8) {
  const __m128i ctl = _mm_load_si128(reinterpret_cast<const __m128i*>(kPackTable.ctl[mask8]));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm_shuffle_epi8(v, ctl));
}

// Appends the keys k with lo < k <= hi of keys[0, n) to out (room for n + 8)
// in order, without branches on the data.  Returns the number of keys read
// (a multiple of 16).
NAE_AVX2 __attribute__((target("popcnt"))) int select_keys_avx2(
    const std::uint16_t* keys, int n, std::uint32_t lo, std::uint32_t hi, std::uint16_t* out,
    std::size_t& m) {
  // Unsigned compares as signed ones after ^ 0x8000; hi = 0xFFFF (the LUT's
  // gamma cut) needs only the lower one.
  const bool upper = hi < 0xFFFFu;
  const __m256i bias = _mm256_set1_epi16(static_cast<short>(0x8000));
  const __m256i lo_v = _mm256_set1_epi16(static_cast<short>(lo ^ 0x8000u));
  const __m256i hi_v = _mm256_set1_epi16(static_cast<short>(hi ^ 0x8000u));
  const __m256i zero = _mm256_setzero_si256();
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m256i k = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(keys + i));
    const __m256i kf = _mm256_xor_si256(k, bias);
    const __m256i gt_lo = _mm256_cmpgt_epi16(kf, lo_v);
    const __m256i sel = upper ? _mm256_andnot_si256(_mm256_cmpgt_epi16(kf, hi_v), gt_lo) : gt_lo;
    // packs keeps 128-bit lanes: mask bits 0-7 are keys 0-7, bits 16-23 keys 8-15.
    const unsigned bits = static_cast<unsigned>(_mm256_movemask_epi8(_mm256_packs_epi16(sel, zero)));
    const unsigned m0 = bits & 0xFFu, m1 = (bits >> 16) & 0xFFu;
    const __m128i k0 = _mm256_castsi256_si128(k), k1 = _mm256_extracti128_si256(k, 1);
    pack_store(out + m, k0, m0);
    m += static_cast<std::size_t>(__builtin_popcount(m0));
    pack_store(out + m, k1, m1);
    m += static_cast<std::size_t>(__builtin_popcount(m1));
  }
  return i;
}
#endif

#if defined(NAE_HAVE_AVX512_KERNELS)
// select_keys_avx2 with vpcompressw; the register form (stored whole) because the
// memory form is slow on Zen 4.  out needs room for n + 32.  Reads all n keys.
NAE_AVX512 int select_keys_avx512(const std::uint16_t* keys, int n, std::uint32_t lo,
                                  std::uint32_t hi, std::uint16_t* out, std::size_t& m) {
  const __m512i lo_v = _mm512_set1_epi16(static_cast<short>(lo));
  const __m512i hi_v = _mm512_set1_epi16(static_cast<short>(hi));
  for (int i = 0; i < n; i += 32) {
    const __mmask32 valid = n - i >= 32 ? ~__mmask32{0} : static_cast<__mmask32>((1u << (n - i)) - 1u);
    const __m512i k = _mm512_maskz_loadu_epi16(valid, keys + i);
    const __mmask32 sel = valid & _mm512_cmpgt_epu16_mask(k, lo_v) & _mm512_cmple_epu16_mask(k, hi_v);
    _mm512_storeu_si512(out + m, _mm512_maskz_compress_epi16(sel, k));
    m += static_cast<std::size_t>(__builtin_popcount(sel));
  }
  return n;
}
#endif

// Appends keys k with lo < k <= hi, from keys[i0, n), branch-free.
inline void select_keys_scalar(const std::uint16_t* __restrict keys, int i0, int n, std::uint32_t lo,
                               std::uint32_t hi, std::uint16_t* __restrict out, std::size_t& m) {
  for (int i = i0; i < n; ++i) {
    const std::uint32_t k = keys[i];
    out[m] = static_cast<std::uint16_t>(k);
    m += (k > lo && k <= hi) ? 1u : 0u;
  }
}

// Keys k with lo < k <= hi of keys[0, n), in order, into out (room for n + 32).
std::size_t select_keys(const std::uint16_t* keys, int n, std::uint32_t lo, std::uint32_t hi,
                        std::uint16_t* out, int simd) {
  std::size_t m = 0;
  int i = 0;
#if defined(NAE_HAVE_AVX2_KERNELS)
#if defined(NAE_HAVE_AVX512_KERNELS)
  if (simd >= 3) i = select_keys_avx512(keys, n, lo, hi, out, m);
#endif
  if (simd == 2) i = select_keys_avx2(keys, n, lo, hi, out, m);
#elif defined(NAE_HAVE_NEON_KERNELS)
  if (simd >= 1) i = select_keys_neon(keys, n, lo, hi, out, m);
#else
  (void)simd;
#endif
  select_keys_scalar(keys, i, n, lo, hi, out, m);
  return m;
}

// Lowest level with a vector select_keys: AVX2 on x86 (SSE2 has no byte shuffle), NEON.
#if defined(NAE_HAVE_NEON_KERNELS)
constexpr int kSelectMinLevel = 1;
#else
constexpr int kSelectMinLevel = 2;
#endif

// Sum of lut[keys[i]], i < n.  Below the gamma cut the LUT is 0, and in most
// frames most keys are: only keys >= zero_below are looked up.  Not
// auto-vectorised: without a gather GCC emulates one with lane extracts and
// inserts, which made the lookups about twice as slow as scalar loads.
NAE_SCALAR_ONLY std::uint64_t lut_sum(const std::uint16_t* __restrict keys, int n, const std::uint16_t* __restrict lut,
                      std::uint32_t zero_below, std::uint16_t* __restrict picked, int simd) {
  std::uint64_t s0 = 0, s1 = 0;
  if (zero_below == 0 || simd < kSelectMinLevel) {
    int i = 0;
    for (; i + 2 <= n; i += 2) {
      s0 += lut[keys[i]];
      s1 += lut[keys[i + 1]];
    }
    if (i < n) s0 += lut[keys[i]];
    return s0 + s1;
  }
  const std::size_t m = select_keys(keys, n, zero_below - 1, 0xFFFFu, picked, simd);
  std::size_t j = 0;
  for (; j + 2 <= m; j += 2) {
    s0 += lut[picked[j]];
    s1 += lut[picked[j + 1]];
  }
  if (j < m) s0 += lut[picked[j]];
  return s0 + s1;
}

void key_histogram_row(const std::uint16_t* __restrict keys, int n, std::uint32_t* __restrict kh) {
  int i = 0;
  // A flat run increments one bin: one add per 16 keys, not a chain of 16.
  for (; i + 16 <= n; i += 16) {
    if (uniform16(keys + i)) {
      kh[keys[i]] += 16;
      continue;
    }
    for (int j = i; j < i + 16; ++j) ++kh[keys[j]];
  }
  for (; i < n; ++i) ++kh[keys[i]];
}

// sample_bin_of() for a row, 8 keys per SSE2 step (min by saturating subtraction),
// then four sub-histograms, as in histogram_row.  `bins` has room for n keys.
void sample_row(const std::uint16_t* __restrict keys, int n, std::uint16_t* __restrict bins,
                std::uint32_t* __restrict s4) {
  int i = 0;
#if defined(__SSE2__)
  const __m128i base = _mm_set1_epi16(static_cast<short>(kSampleExact - (kSampleExact >> kSampleShift)));
  const __m128i over = _mm_set1_epi16(static_cast<short>(kSampleOverflowBin));
  for (; i + 8 <= n; i += 8) {
    const __m128i k = _mm_loadu_si128(reinterpret_cast<const __m128i*>(keys + i));
    const __m128i coarse = _mm_add_epi16(base, _mm_srli_epi16(k, kSampleShift));
    const __m128i bin = _mm_sub_epi16(k, _mm_subs_epu16(k, coarse));  // min(k, coarse)
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bins + i), _mm_sub_epi16(bin, _mm_subs_epu16(bin, over)));
  }
#endif
  for (; i < n; ++i) bins[i] = static_cast<std::uint16_t>(sample_bin_of(keys[i]));
  i = 0;
  for (; i + 4 <= n; i += 4) {
    ++s4[bins[i]];
    ++s4[kSampleBins + bins[i + 1]];
    ++s4[2 * kSampleBins + bins[i + 2]];
    ++s4[3 * kSampleBins + bins[i + 3]];
  }
  for (; i < n; ++i) ++s4[bins[i]];
}

// Sum of the eight uint16 lanes of v.
#if defined(__SSE2__)
inline std::uint64_t sum_u16(__m128i v) {
  const __m128i zero = _mm_setzero_si128();
  const __m128i s = _mm_add_epi32(_mm_unpacklo_epi16(v, zero), _mm_unpackhi_epi16(v, zero));
  alignas(16) std::uint32_t s4[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(s4), s);
  return static_cast<std::uint64_t>(s4[0]) + s4[1] + s4[2] + s4[3];
}
#endif

#if defined(NAE_HAVE_AVX512_KERNELS)
// Keys < lo and == lo among keys[0, n) (multiple of 32 returned), by mask popcounts.
NAE_AVX512 int count_below_avx512(const std::uint16_t* keys, int n, std::uint32_t lo,
                                  std::uint64_t& below, std::uint64_t& at_lo) {
  const __m512i lo_v = _mm512_set1_epi16(static_cast<short>(lo));
  int i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m512i k = _mm512_loadu_si512(keys + i);
    below += static_cast<std::uint64_t>(__builtin_popcount(_mm512_cmplt_epu16_mask(k, lo_v)));
    at_lo += static_cast<std::uint64_t>(__builtin_popcount(_mm512_cmpeq_epi16_mask(k, lo_v)));
  }
  return i;
}
#endif

// KeyBracket counting for one row of keys: keys < lo and == lo counted with
// vector compares, keys in (lo, hi] (a few percent) selected and binned.
void count_bracket_row(const std::uint16_t* __restrict keys, int n, KeyBracket& kb, int simd) {
  kb.row.resize(static_cast<std::size_t>(n) + 32);
  const std::uint32_t lo = kb.lo, hi = kb.hi;
  std::uint64_t below = 0, at_lo = 0;
  int i = 0;
#if defined(NAE_HAVE_AVX512_KERNELS)
  if (simd >= 3) i = count_below_avx512(keys, n, lo, below, at_lo);
#endif
#if defined(__SSE2__)
  if (simd >= 1) {
    const __m128i lo_v = _mm_set1_epi16(static_cast<short>(lo));
    const __m128i zero = _mm_setzero_si128();
    while (i + 8 <= n) {
      // uint16 lane counters gain at most 1 per step: flushed every 32768 steps.
      __m128i ge_acc = zero, eq_acc = zero;
      const int i0 = i;
      for (int steps = 0; steps < 32768 && i + 8 <= n; ++steps, i += 8) {
        const __m128i k = _mm_loadu_si128(reinterpret_cast<const __m128i*>(keys + i));
        ge_acc = _mm_sub_epi16(ge_acc, _mm_cmpeq_epi16(_mm_subs_epu16(lo_v, k), zero));  // k >= lo
        eq_acc = _mm_sub_epi16(eq_acc, _mm_cmpeq_epi16(k, lo_v));
      }
      below += static_cast<std::uint64_t>(i - i0) - sum_u16(ge_acc);
      at_lo += sum_u16(eq_acc);
    }
  }
#elif defined(NAE_HAVE_NEON_KERNELS)
  if (simd >= 1) i = count_below_neon(keys, n, lo, below, at_lo);
#endif
  for (; i < n; ++i) {
    below += keys[i] < lo ? 1u : 0u;
    at_lo += keys[i] == lo ? 1u : 0u;
  }
  kb.below += below;
  kb.at_lo += at_lo;
  std::uint16_t* sel = kb.row.data();
  const std::size_t m = select_keys(keys, n, lo, hi, sel, simd);
  for (std::size_t j = 0; j < m; ++j) ++kb.bins[sel[j] - lo - 1];
}

#if defined(NAE_HAVE_AVX2_KERNELS)
// Helpers of the fused x86 row kernels only (elsewhere, e.g. aarch64, the scalar
// path runs and these would be unused).
// The fused row of sobel_bracket_row_avx512 for the columns [i0, iw) that a
// narrower kernel leaves, in scalar code (AVX2 has no masked byte loads).
void sobel_bracket_tail(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c,
                        int i0, int iw, std::uint16_t* keys, KeyBracket& kb) {
  for (int i = i0; i < iw; ++i) {
    const int gx = (a[i + 2] + 2 * b[i + 2] + c[i + 2]) - (a[i] + 2 * b[i] + c[i]);
    const int gy = (c[i] + 2 * c[i + 1] + c[i + 2]) - (a[i] + 2 * a[i + 1] + a[i + 2]);
    const std::uint32_t k = key_of(static_cast<std::uint32_t>(gx * gx + gy * gy));
    keys[i] = static_cast<std::uint16_t>(k);
    const int r = (a[i] - 2 * a[i + 1] + a[i + 2]) - 2 * (b[i] - 2 * b[i + 1] + b[i + 2]) +
                  (c[i] - 2 * c[i + 1] + c[i + 2]);
    const std::uint32_t ar = static_cast<std::uint32_t>(r < 0 ? -r : r);
    const bool unsat = b[i + 1] >= kb.tau_low && b[i + 1] <= kb.tau_high;
    if (k > kb.hi) continue;
    if (k <= kb.lo) {
      kb.below += k < kb.lo ? 1u : 0u;
      kb.at_lo += k == kb.lo ? 1u : 0u;
      if (unsat) {
        kb.at_or_below.sum_abs += ar;
        ++kb.at_or_below.count;
      }
      continue;
    }
    const std::size_t idx = k - kb.lo - 1;
    ++kb.bins[idx];
    if (unsat) {
      ++kb.bin_unsat[idx];
      kb.bin_sums[idx] += ar;
    }
  }
}

// Bins the (key, |I*M| or 0x8000) pairs a fused row kernel selected.
void bin_selected(const std::uint16_t* out_k, const std::uint16_t* out_v, std::size_t m,
                  KeyBracket& kb) {
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t idx = out_k[j] - kb.lo - 1;
    ++kb.bins[idx];
    if (out_v[j] < 0x8000u) {
      ++kb.bin_unsat[idx];
      kb.bin_sums[idx] += out_v[j];
    }
  }
}
#endif  // NAE_HAVE_AVX2_KERNELS (helpers)

#if defined(NAE_HAVE_AVX2_KERNELS)
// The 3x3 kernels are separable: per column x, s = a + 2b + c (Sobel's smoothing),
// d = c - a (Sobel's difference) and v = a - 2b + c (Immerkaer's second
// difference) give gx = s[x+2] - s[x], gy = d[x] + 2d[x+1] + d[x+2] and
// I * M = v[x] - 2v[x+1] + v[x+2].  Computing the column terms once per column,
// not three times per pixel, leaves the AVX2 kernel fewer widening loads and adds.
NAE_AVX2 void column_terms_avx2(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c,
                                int w, std::int16_t* s, std::int16_t* d, std::int16_t* v,
                                std::uint32_t* h4, std::uint32_t* pairs) {
  int x = 0;
  for (; x + 16 <= w; x += 16) {
    if (h4) histogram16(b + x, h4, pairs);
    const __m256i va = _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + x)));
    const __m256i vb = _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(b + x)));
    const __m256i vc = _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(c + x)));
    const __m256i ac = _mm256_add_epi16(va, vc), bb = _mm256_add_epi16(vb, vb);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(s + x), _mm256_add_epi16(ac, bb));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(d + x), _mm256_sub_epi16(vc, va));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(v + x), _mm256_sub_epi16(ac, bb));
  }
  for (; x < w; ++x) {
    if (h4) ++h4[b[x]];
    s[x] = static_cast<std::int16_t>(a[x] + 2 * b[x] + c[x]);
    d[x] = static_cast<std::int16_t>(c[x] - a[x]);
    v[x] = static_cast<std::int16_t>(a[x] - 2 * b[x] + c[x]);
  }
}

NAE_AVX2 inline __m256i load16(const std::int16_t* p) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}

// sobel_bracket_row_avx512 in 16 columns per step, from the column terms; the
// pshufb table left-packs the selected keys and values.  Returns the first
// column not processed.
NAE_AVX2 __attribute__((target("popcnt"))) int sobel_bracket_row_avx2(
    const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c, int iw,
    std::uint16_t* keys, KeyBracket& kb, std::uint32_t* h4, std::uint32_t* pairs) {
  const int w = iw + 2;
  kb.col_terms.resize(3 * static_cast<std::size_t>(w));
  std::int16_t* s = kb.col_terms.data();
  std::int16_t* d = s + w;
  std::int16_t* v = d + w;
  column_terms_avx2(a, b, c, w, s, d, v, h4, pairs);
  // Keys are compared as signed int16 after ^ 0x8000 (no unsigned compare in AVX2).
  const __m256i bias = _mm256_set1_epi16(static_cast<short>(0x8000));
  const __m256i lo_v = _mm256_set1_epi16(static_cast<short>(kb.lo ^ 0x8000u));
  const __m256i hi_v = _mm256_set1_epi16(static_cast<short>(kb.hi ^ 0x8000u));
  const __m256i tlo = _mm256_set1_epi16(static_cast<short>(kb.tau_low - 1));
  const __m256i thi = _mm256_set1_epi16(static_cast<short>(kb.tau_high + 1));
  const __m256i ones = _mm256_set1_epi16(1);
  const __m256i zero = _mm256_setzero_si256();
  kb.row.resize(static_cast<std::size_t>(iw) + 32);
  kb.row_vals.resize(static_cast<std::size_t>(iw) + 32);
  std::uint16_t* out_k = kb.row.data();
  std::uint16_t* out_v = kb.row_vals.data();
  std::size_t m = 0;
  int i = 0;
  while (i + 16 <= iw) {
    // Counts in uint16 lanes (+1 per step), the sum in int32 lanes (+2 * 2040).
    __m256i acc_lt = zero, acc_gt = zero, acc_cnt = zero, acc_sum = zero;
    int steps = 0;
    for (; steps < 4096 && i + 16 <= iw; ++steps, i += 16) {
      const __m256i gx = _mm256_sub_epi16(load16(s + i + 2), load16(s + i));
      const __m256i d1 = load16(d + i + 1);
      const __m256i gy = _mm256_add_epi16(_mm256_add_epi16(load16(d + i), load16(d + i + 2)),
                                          _mm256_add_epi16(d1, d1));
      const __m256i v1 = load16(v + i + 1);
      const __m256i ar = _mm256_abs_epi16(_mm256_sub_epi16(
          _mm256_add_epi16(load16(v + i), load16(v + i + 2)), _mm256_add_epi16(v1, v1)));
      const __m256i k = keys256(gx, gy);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(keys + i), k);
      const __m256i centre =
          _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i + 1)));
      const __m256i unsat =
          _mm256_and_si256(_mm256_cmpgt_epi16(centre, tlo), _mm256_cmpgt_epi16(thi, centre));
      const __m256i kf = _mm256_xor_si256(k, bias);
      const __m256i lt_lo = _mm256_cmpgt_epi16(lo_v, kf);
      const __m256i gt_lo = _mm256_cmpgt_epi16(kf, lo_v);
      const __m256i gt_hi = _mm256_cmpgt_epi16(kf, hi_v);
      const __m256i take = _mm256_andnot_si256(gt_lo, unsat);
      acc_lt = _mm256_sub_epi16(acc_lt, lt_lo);
      acc_gt = _mm256_sub_epi16(acc_gt, gt_lo);
      acc_cnt = _mm256_sub_epi16(acc_cnt, take);
      acc_sum = _mm256_add_epi32(acc_sum, _mm256_madd_epi16(_mm256_and_si256(ar, take), ones));
      const __m256i in = _mm256_andnot_si256(gt_hi, gt_lo);
      const unsigned bits = static_cast<unsigned>(_mm256_movemask_epi8(_mm256_packs_epi16(in, zero)));
      const unsigned m0 = bits & 0xFFu, m1 = (bits >> 16) & 0xFFu;
      // Saturated centres carry the flag 0x8000 instead of their response.
      const __m256i vals = _mm256_blendv_epi8(bias, ar, unsat);
      pack_store(out_k + m, _mm256_castsi256_si128(k), m0);
      pack_store(out_v + m, _mm256_castsi256_si128(vals), m0);
      m += static_cast<std::size_t>(__builtin_popcount(m0));
      pack_store(out_k + m, _mm256_extracti128_si256(k, 1), m1);
      pack_store(out_v + m, _mm256_extracti128_si256(vals, 1), m1);
      m += static_cast<std::size_t>(__builtin_popcount(m1));
    }
    alignas(32) std::uint16_t lt16[16], gt16[16], c16[16];
    alignas(32) std::uint32_t s8[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(lt16), acc_lt);
    _mm256_store_si256(reinterpret_cast<__m256i*>(gt16), acc_gt);
    _mm256_store_si256(reinterpret_cast<__m256i*>(c16), acc_cnt);
    _mm256_store_si256(reinterpret_cast<__m256i*>(s8), acc_sum);
    std::uint64_t lt = 0, gt = 0;
    for (int j = 0; j < 16; ++j) {
      lt += lt16[j];
      gt += gt16[j];
      kb.at_or_below.count += c16[j];
    }
    for (int j = 0; j < 8; ++j) kb.at_or_below.sum_abs += s8[j];
    kb.below += lt;
    kb.at_lo += 16 * static_cast<std::uint64_t>(steps) - lt - gt;
  }
  bin_selected(out_k, out_v, m, kb);
  return i;
}
#endif

#if defined(NAE_HAVE_AVX512_KERNELS)
// column_terms_avx2 in 32 columns per step; masked loads and stores cover the
// row's end.
NAE_AVX512 void column_terms_avx512(const std::uint8_t* a, const std::uint8_t* b,
                                    const std::uint8_t* c, int w, std::int16_t* s,
                                    std::int16_t* d, std::int16_t* v) {
  for (int x = 0; x < w; x += 32) {
    const int n = std::min(32, w - x);
    const __mmask32 valid = n == 32 ? ~__mmask32{0} : static_cast<__mmask32>((1u << n) - 1u);
    const __m512i va = _mm512_cvtepu8_epi16(_mm256_maskz_loadu_epi8(valid, a + x));
    const __m512i vb = _mm512_cvtepu8_epi16(_mm256_maskz_loadu_epi8(valid, b + x));
    const __m512i vc = _mm512_cvtepu8_epi16(_mm256_maskz_loadu_epi8(valid, c + x));
    const __m512i ac = _mm512_add_epi16(va, vc), bb = _mm512_add_epi16(vb, vb);
    _mm512_mask_storeu_epi16(s + x, valid, _mm512_add_epi16(ac, bb));
    _mm512_mask_storeu_epi16(d + x, valid, _mm512_sub_epi16(vc, va));
    _mm512_mask_storeu_epi16(v + x, valid, _mm512_sub_epi16(ac, bb));
  }
}

// Sobel keys of a whole row, the KeyBracket counts, and the masked Immerkaer
// sums for keys <= lo and per key in (lo, hi], in one sweep: the noise pass
// fused into pass 1, from the column terms (see column_terms_avx2).  The last
// partial block uses masked loads (no read past the row), so the kernel covers
// the row.
NAE_AVX512 void sobel_bracket_row_avx512(const std::uint8_t* a, const std::uint8_t* b,
                                         const std::uint8_t* c, int iw, std::uint16_t* keys,
                                         KeyBracket& kb) {
  const int w = iw + 2;
  kb.col_terms.resize(3 * static_cast<std::size_t>(w));
  std::int16_t* s = kb.col_terms.data();
  std::int16_t* d = s + w;
  std::int16_t* v = d + w;
  column_terms_avx512(a, b, c, w, s, d, v);
  const __m512i lo_v = _mm512_set1_epi16(static_cast<short>(kb.lo));
  const __m512i hi_v = _mm512_set1_epi16(static_cast<short>(kb.hi));
  const __m512i tl = _mm512_set1_epi16(static_cast<short>(kb.tau_low));
  const __m512i th = _mm512_set1_epi16(static_cast<short>(kb.tau_high));
  const __m512i flag = _mm512_set1_epi16(static_cast<short>(0x8000));
  const __m512i ones = _mm512_set1_epi16(1);
  kb.row.resize(static_cast<std::size_t>(iw) + 32);
  kb.row_vals.resize(static_cast<std::size_t>(iw) + 32);
  std::uint16_t* out_k = kb.row.data();
  std::uint16_t* out_v = kb.row_vals.data();
  std::size_t m = 0;
  std::uint64_t below = 0, at_lo = 0, cnt = 0;
  __m512i acc_sum = _mm512_setzero_si512();  // int32 lanes, <= 2 * 2040 per step
  int steps = 0;
  for (int i = 0; i < iw; i += 32) {
    const int n = std::min(32, iw - i);
    const __mmask32 valid = n == 32 ? ~__mmask32{0} : static_cast<__mmask32>((1u << n) - 1u);
    const __m512i gx = _mm512_sub_epi16(_mm512_maskz_loadu_epi16(valid, s + i + 2),
                                        _mm512_maskz_loadu_epi16(valid, s + i));
    const __m512i d1 = _mm512_maskz_loadu_epi16(valid, d + i + 1);
    const __m512i gy = _mm512_add_epi16(
        _mm512_add_epi16(_mm512_maskz_loadu_epi16(valid, d + i), _mm512_maskz_loadu_epi16(valid, d + i + 2)),
        _mm512_add_epi16(d1, d1));
    const __m512i v1 = _mm512_maskz_loadu_epi16(valid, v + i + 1);
    const __m512i ar = _mm512_abs_epi16(_mm512_sub_epi16(
        _mm512_add_epi16(_mm512_maskz_loadu_epi16(valid, v + i), _mm512_maskz_loadu_epi16(valid, v + i + 2)),
        _mm512_add_epi16(v1, v1)));
    const __m512i k = keys512(gx, gy);
    _mm512_mask_storeu_epi16(keys + i, valid, k);
    const __m512i centre = _mm512_cvtepu8_epi16(_mm256_maskz_loadu_epi8(valid, b + i + 1));
    const __mmask32 unsat = _mm512_cmpge_epu16_mask(centre, tl) & _mm512_cmple_epu16_mask(centre, th);
    const __mmask32 lt_lo = valid & _mm512_cmplt_epu16_mask(k, lo_v);
    const __mmask32 le_lo = valid & _mm512_cmple_epu16_mask(k, lo_v);
    const __mmask32 in = valid & ~le_lo & _mm512_cmple_epu16_mask(k, hi_v);
    below += static_cast<std::uint64_t>(__builtin_popcount(lt_lo));
    at_lo += static_cast<std::uint64_t>(__builtin_popcount(le_lo & ~lt_lo));
    const __mmask32 take = le_lo & unsat;
    acc_sum = _mm512_add_epi32(acc_sum, _mm512_madd_epi16(_mm512_maskz_mov_epi16(take, ar), ones));
    cnt += static_cast<std::uint64_t>(__builtin_popcount(take));
    const __m512i vals = _mm512_mask_mov_epi16(flag, unsat, ar);
    _mm512_storeu_si512(out_k + m, _mm512_maskz_compress_epi16(in, k));
    _mm512_storeu_si512(out_v + m, _mm512_maskz_compress_epi16(in, vals));
    m += static_cast<std::size_t>(__builtin_popcount(in));
    if (++steps == 4096) {
      kb.at_or_below.sum_abs += static_cast<std::uint32_t>(_mm512_reduce_add_epi32(acc_sum));
      acc_sum = _mm512_setzero_si512();
      steps = 0;
    }
  }
  kb.at_or_below.sum_abs += static_cast<std::uint32_t>(_mm512_reduce_add_epi32(acc_sum));
  kb.at_or_below.count += cnt;
  kb.below += below;
  kb.at_lo += at_lo;
  bin_selected(out_k, out_v, m, kb);
}
#endif

}  // namespace

void IntensityCounter::begin(std::size_t pixels) {
  single_.assign(1024, 0u);
  pairs_ = pixels >= kPairMinPixels;
  if (pairs_ && table_.empty()) table_.assign(65536, 0u);
}

void IntensityCounter::finish(std::uint32_t* out) {
  for (int k = 0; k < 256; ++k)
    out[k] += single_[k] + single_[k + 256] + single_[k + 512] + single_[k + 768];
  if (!pairs_) return;
  // Entry (hi << 8 | lo) counts one pixel of value hi and one of value lo.
  std::uint32_t lo_sums[256] = {};
  for (int hi = 0; hi < 256; ++hi) {
    std::uint32_t* row = table_.data() + 256 * hi;
    std::uint32_t row_sum = 0;
    for (int lo = 0; lo < 256; ++lo) {
      lo_sums[lo] += row[lo];
      row_sum += row[lo];
    }
    out[hi] += row_sum;
    std::memset(row, 0, 256 * sizeof *row);
  }
  for (int k = 0; k < 256; ++k) out[k] += lo_sums[k];
}

void scan_gradient(const ImageView& v, const GradientScan& spec, Scratch& scratch, int simd) {
  simd = std::min(simd, best_simd_level());
  if (!v.valid()) return;
  const int w = v.width;
  const int h = v.height;
  std::uint32_t* h4 = nullptr;     // the sub-histograms (flat runs in pair mode)
  std::uint32_t* pairs = nullptr;  // the pair table in pair mode
  if (spec.intensity_hist) {
    scratch.intensity.begin(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
    h4 = scratch.intensity.single();
    pairs = scratch.intensity.pair_table();
  }
  RowSource src(v, scratch);
  const bool sobel = (spec.lut && spec.cell_sums) || spec.key_hist || spec.key_sample || spec.bracket;
  if (w < 3 || h < 3 || !sobel) {
    if (h4)
      for (int y = 0; y < h; ++y) histogram_row(src.get(y), w, h4, pairs);
  } else {
    const int iw = w - 2;
    scratch.keys.resize(static_cast<std::size_t>(iw));
    std::uint16_t* keys = scratch.keys.data();
    const bool map = spec.lut && spec.cell_sums;
    const int step = std::max(1, spec.key_sample_row_step);
    const std::uint32_t zero_below = std::min<std::uint32_t>(spec.lut_zero_below, 65535u);
    KeyBracket* bracket = spec.bracket;
    scratch.picked.resize(static_cast<std::size_t>(iw) + 32);
    std::uint16_t* picked = scratch.picked.data();
    const bool every_row = map || h4 || spec.key_hist || bracket;
    // The noise sums ride along with the bracket when an AVX2/AVX-512 row kernel runs.
    const bool fused = bracket && bracket->want_sums && simd >= 2;
    if (bracket) bracket->has_sums = fused;
    // The fused AVX2 kernel counts the centre row's histogram itself (at AVX-512 that
    // did not pay: the histogram is a pass of its own there).
    const bool row_hist_fused = fused && simd == 2;
    std::uint32_t* sample4 = nullptr;
    if (spec.key_sample) {
      scratch.sample4.assign(4 * kSampleBins, 0u);
      sample4 = scratch.sample4.data();
    }
    int cell_row = 0;
    for (int y = 1; y < h - 1; ++y) {
      const int iy = y - 1;
      std::uint32_t* sample = (spec.key_sample && iy % step == 0) ? spec.key_sample : nullptr;
      if (!every_row && !sample) continue;  // a key sample alone reads only its rows
      const std::uint8_t* r0 = src.get(y - 1);
      const std::uint8_t* r1 = src.get(y);
      const std::uint8_t* r2 = src.get(y + 1);
      if (h4) {
        if (y == 1) histogram_row(r0, w, h4, pairs);
        if (!row_hist_fused) histogram_row(r1, w, h4, pairs);
        if (y == h - 2) histogram_row(r2, w, h4, pairs);
      }
      if (!map && !spec.key_hist && !bracket && !sample) continue;
#if defined(NAE_HAVE_AVX2_KERNELS)
      if (fused) {
        int done = 0;
#if defined(NAE_HAVE_AVX512_KERNELS)
        if (simd >= 3) {
          sobel_bracket_row_avx512(r0, r1, r2, iw, keys, *bracket);
          done = iw;
        }
#endif
        if (done < iw) {
          done = sobel_bracket_row_avx2(r0, r1, r2, iw, keys, *bracket, row_hist_fused ? h4 : nullptr,
                                        pairs);
          sobel_bracket_tail(r0, r1, r2, done, iw, keys, *bracket);
        }
      } else
#endif
      {
        sobel_keys(r0, r1, r2, iw, keys, simd);
        if (bracket) count_bracket_row(keys, iw, *bracket, simd);
      }
      if (sample) sample_row(keys, iw, picked, sample4);
      if (spec.key_hist) key_histogram_row(keys, iw, spec.key_hist);
      if (map) {
        while (iy >= spec.row_bounds[cell_row + 1]) ++cell_row;
        std::uint64_t* cells = spec.cell_sums + static_cast<std::ptrdiff_t>(cell_row) * spec.grid_cols;
        const std::uint16_t* lut = spec.lut;
        for (int c = 0; c < spec.grid_cols; ++c) {
          const int x0 = spec.col_bounds[c];
          cells[c] += lut_sum(keys + x0, spec.col_bounds[c + 1] - x0, lut, zero_below, picked, simd);
        }
      }
    }
  }
  if (h4) scratch.intensity.finish(spec.intensity_hist);
  if (spec.key_sample && !scratch.sample4.empty()) {
    const std::uint32_t* s4 = scratch.sample4.data();
    for (std::uint32_t k = 0; k < kSampleBins; ++k)
      spec.key_sample[k] += s4[k] + s4[k + kSampleBins] + s4[k + 2 * kSampleBins] + s4[k + 3 * kSampleBins];
  }
}

namespace {

// One row of the noise pass, scalar: exact for any threshold.
void noise_row_scalar(const std::uint8_t* __restrict a, const std::uint8_t* __restrict b,
                      const std::uint8_t* __restrict c, int i0, int i1, std::uint32_t m2_max,
                      int tl, int th, std::uint64_t& sum_out, std::uint64_t& cnt_out) {
  // 32-bit sums per chunk of 65536 columns: |response| <= 16*255.
  for (int j0 = i0; j0 < i1; j0 += 65536) {
    const int j1 = std::min(i1, j0 + 65536);
    std::uint32_t sum = 0;
    std::uint32_t cnt = 0;
    for (int i = j0; i < j1; ++i) {
      const int gx = (a[i + 2] + 2 * b[i + 2] + c[i + 2]) - (a[i] + 2 * b[i] + c[i]);
      const int gy = (c[i] + 2 * c[i + 1] + c[i + 2]) - (a[i] + 2 * a[i + 1] + a[i + 2]);
      const std::uint32_t m2 = static_cast<std::uint32_t>(gx * gx + gy * gy);
      const int va = a[i] - 2 * a[i + 1] + a[i + 2];
      const int vb = b[i] - 2 * b[i + 1] + b[i + 2];
      const int vc = c[i] - 2 * c[i + 1] + c[i + 2];
      const int r = va - 2 * vb + vc;
      const int ar = r < 0 ? -r : r;
      const int centre = b[i + 1];
      const bool take = m2 <= m2_max && centre >= tl && centre <= th;
      sum += take ? static_cast<std::uint32_t>(ar) : 0u;
      cnt += take ? 1u : 0u;
    }
    sum_out += sum;
    cnt_out += cnt;
  }
}

#if defined(__SSE2__)
// kNoise16MaxThreshold: |g| is clamped to 181 so min(|gx|,181)^2 +
// min(|gy|,181)^2 <= 65522 fits uint16, and any clamped pixel reads >= 181^2 =
// 32761 > the threshold.

// Returns the first column not processed (multiple of 8 below iw).
int noise_row_sse2(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c, int iw,
                   std::uint32_t thr16, int tl, int th, std::uint64_t& sum_out,
                   std::uint64_t& cnt_out) {
  const __m128i clamp = _mm_set1_epi16(181);
  const __m128i thr = _mm_set1_epi16(static_cast<short>(thr16));
  const __m128i lo = _mm_set1_epi16(static_cast<short>(tl - 1));
  const __m128i hi = _mm_set1_epi16(static_cast<short>(th + 1));
  const __m128i ones = _mm_set1_epi16(1);
  const __m128i zero = _mm_setzero_si128();
  int i = 0;
  while (i + 8 <= iw) {
    // int32 lanes: at most 8 * 4080 per lane per step, flushed every 4096 steps.
    __m128i acc_sum = zero, acc_cnt = zero;
    for (int steps = 0; steps < 4096 && i + 8 <= iw; ++steps, i += 8) {
      const Taps ta = load_taps(a + i), tb = load_taps(b + i), tc = load_taps(c + i);
      __m128i gx, gy;
      sobel16(ta, tb, tc, gx, gy);
      const __m128i ax = _mm_min_epi16(_mm_max_epi16(gx, _mm_sub_epi16(zero, gx)), clamp);
      const __m128i ay = _mm_min_epi16(_mm_max_epi16(gy, _mm_sub_epi16(zero, gy)), clamp);
      const __m128i m2 = _mm_add_epi16(_mm_mullo_epi16(ax, ax), _mm_mullo_epi16(ay, ay));
      const __m128i homog = _mm_cmpeq_epi16(_mm_subs_epu16(m2, thr), zero);  // m2 <= thr, unsigned
      const __m128i unsat = _mm_and_si128(_mm_cmpgt_epi16(tb.m, lo), _mm_cmplt_epi16(tb.m, hi));
      const __m128i take = _mm_and_si128(homog, unsat);
      const __m128i va = _mm_sub_epi16(_mm_add_epi16(ta.l, ta.r), _mm_add_epi16(ta.m, ta.m));
      const __m128i vb = _mm_sub_epi16(_mm_add_epi16(tb.l, tb.r), _mm_add_epi16(tb.m, tb.m));
      const __m128i vc = _mm_sub_epi16(_mm_add_epi16(tc.l, tc.r), _mm_add_epi16(tc.m, tc.m));
      const __m128i r = _mm_sub_epi16(_mm_add_epi16(va, vc), _mm_add_epi16(vb, vb));
      const __m128i ar = _mm_max_epi16(r, _mm_sub_epi16(zero, r));
      acc_sum = _mm_add_epi32(acc_sum, _mm_madd_epi16(_mm_and_si128(ar, take), ones));
      acc_cnt = _mm_sub_epi32(acc_cnt, _mm_madd_epi16(take, ones));  // take lanes are -1
    }
    alignas(16) std::uint32_t s4[4], c4[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(s4), acc_sum);
    _mm_store_si128(reinterpret_cast<__m128i*>(c4), acc_cnt);
    sum_out += static_cast<std::uint64_t>(s4[0]) + s4[1] + s4[2] + s4[3];
    cnt_out += static_cast<std::uint64_t>(c4[0]) + c4[1] + c4[2] + c4[3];
  }
  return i;
}
#endif

#if defined(NAE_HAVE_AVX2_KERNELS)
NAE_AVX2 int noise_row_avx2(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c,
                            int iw, std::uint32_t thr16, int tl, int th, std::uint64_t& sum_out,
                            std::uint64_t& cnt_out) {
  const __m256i clamp = _mm256_set1_epi16(181);
  const __m256i thr = _mm256_set1_epi16(static_cast<short>(thr16));
  const __m256i lo = _mm256_set1_epi16(static_cast<short>(tl - 1));
  const __m256i hi = _mm256_set1_epi16(static_cast<short>(th + 1));
  const __m256i ones = _mm256_set1_epi16(1);
  const __m256i zero = _mm256_setzero_si256();
  int i = 0;
  while (i + 16 <= iw) {
    __m256i acc_sum = zero, acc_cnt = zero;
    for (int steps = 0; steps < 4096 && i + 16 <= iw; ++steps, i += 16) {
      const Taps256 ta = load_taps256(a + i), tb = load_taps256(b + i), tc = load_taps256(c + i);
      __m256i gx, gy;
      sobel256(ta, tb, tc, gx, gy);
      const __m256i ax = _mm256_min_epi16(_mm256_abs_epi16(gx), clamp);
      const __m256i ay = _mm256_min_epi16(_mm256_abs_epi16(gy), clamp);
      const __m256i m2 = _mm256_add_epi16(_mm256_mullo_epi16(ax, ax), _mm256_mullo_epi16(ay, ay));
      const __m256i homog = _mm256_cmpeq_epi16(_mm256_subs_epu16(m2, thr), zero);
      const __m256i unsat =
          _mm256_and_si256(_mm256_cmpgt_epi16(tb.m, lo), _mm256_cmpgt_epi16(hi, tb.m));
      const __m256i take = _mm256_and_si256(homog, unsat);
      const __m256i ar = immerkaer256(ta, tb, tc);
      acc_sum = _mm256_add_epi32(acc_sum, _mm256_madd_epi16(_mm256_and_si256(ar, take), ones));
      acc_cnt = _mm256_sub_epi32(acc_cnt, _mm256_madd_epi16(take, ones));
    }
    alignas(32) std::uint32_t s8[8], c8[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(s8), acc_sum);
    _mm256_store_si256(reinterpret_cast<__m256i*>(c8), acc_cnt);
    for (int k = 0; k < 8; ++k) {
      sum_out += s8[k];
      cnt_out += c8[k];
    }
  }
  return i;
}
#endif

#if defined(NAE_HAVE_AVX512_KERNELS)
NAE_AVX512 int noise_row_avx512(const std::uint8_t* a, const std::uint8_t* b, const std::uint8_t* c,
                                int iw, std::uint32_t thr16, int tl, int th, std::uint64_t& sum_out,
                                std::uint64_t& cnt_out) {
  const __m512i clamp = _mm512_set1_epi16(181);
  const __m512i thr = _mm512_set1_epi16(static_cast<short>(thr16));
  const __m512i lo = _mm512_set1_epi16(static_cast<short>(tl));
  const __m512i hi = _mm512_set1_epi16(static_cast<short>(th));
  const __m512i ones = _mm512_set1_epi16(1);
  int i = 0;
  while (i + 32 <= iw) {
    // int32 lanes: at most 2 * 4080 per lane per step, flushed every 4096 steps.
    __m512i acc_sum = _mm512_setzero_si512();
    std::uint64_t cnt = 0;
    for (int steps = 0; steps < 4096 && i + 32 <= iw; ++steps, i += 32) {
      const Taps512 ta = load_taps512(a + i), tb = load_taps512(b + i), tc = load_taps512(c + i);
      __m512i gx, gy;
      sobel512(ta, tb, tc, gx, gy);
      const __m512i ax = _mm512_min_epi16(_mm512_abs_epi16(gx), clamp);
      const __m512i ay = _mm512_min_epi16(_mm512_abs_epi16(gy), clamp);
      const __m512i m2 = _mm512_add_epi16(_mm512_mullo_epi16(ax, ax), _mm512_mullo_epi16(ay, ay));
      const __mmask32 take = _mm512_cmple_epu16_mask(m2, thr) & _mm512_cmpge_epu16_mask(tb.m, lo) &
                             _mm512_cmple_epu16_mask(tb.m, hi);
      const __m512i ar = _mm512_maskz_mov_epi16(take, immerkaer512(ta, tb, tc));
      acc_sum = _mm512_add_epi32(acc_sum, _mm512_madd_epi16(ar, ones));
      cnt += static_cast<std::uint64_t>(__builtin_popcount(take));
    }
    sum_out += static_cast<std::uint32_t>(_mm512_reduce_add_epi32(acc_sum));
    cnt_out += cnt;
  }
  return i;
}
#endif

}  // namespace

NoiseSums scan_noise(const ImageView& v, std::uint32_t m2_max, int tau_low, int tau_high,
                     Scratch& scratch, int simd) {
  simd = std::min(simd, best_simd_level());
  NoiseSums out;
  if (!v.valid() || v.width < 3 || v.height < 3) return out;
  const int iw = v.width - 2;
  RowSource src(v, scratch);
#if defined(__SSE2__) || defined(NAE_HAVE_NEON_KERNELS)
  // 16-bit lanes are exact for m2_max <= 32760 and for "no limit" (m2_max >=
  // the largest m2, whole-image Immerkaer): clamped m2 <= 65522 < 65535.
  const bool no_limit = m2_max >= kMaxM2;
  const int level16 = (m2_max <= kNoise16MaxThreshold || no_limit) ? simd : 0;
  const std::uint32_t thr16 = no_limit ? 65535u : m2_max;
#else
  (void)simd;
#endif
  for (int y = 1; y < v.height - 1; ++y) {
    const std::uint8_t* a = src.get(y - 1);
    const std::uint8_t* b = src.get(y);
    const std::uint8_t* c = src.get(y + 1);
    int i = 0;
#if defined(__SSE2__)
#if defined(NAE_HAVE_AVX2_KERNELS)
#if defined(NAE_HAVE_AVX512_KERNELS)
    if (level16 >= 3)
      i = noise_row_avx512(a, b, c, iw, thr16, tau_low, tau_high, out.sum_abs, out.count);
#endif
    if (level16 >= 2)
      i += noise_row_avx2(a + i, b + i, c + i, iw - i, thr16, tau_low, tau_high, out.sum_abs,
                          out.count);
#endif
    // SSE2 takes the remaining 8-column blocks after AVX2's 16-column ones.
    if (level16 >= 1)
      i += noise_row_sse2(a + i, b + i, c + i, iw - i, thr16, tau_low, tau_high, out.sum_abs,
                          out.count);
#elif defined(NAE_HAVE_NEON_KERNELS)
    if (level16 >= 1)
      i = noise_row_neon(a, b, c, iw, thr16, tau_low, tau_high, out.sum_abs, out.count);
#endif
    noise_row_scalar(a, b, c, i, iw, m2_max, tau_low, tau_high, out.sum_abs, out.count);
  }
  return out;
}

void KeyBracket::reset(std::uint32_t lo_key, std::uint32_t hi_key) {
  hi = std::min(hi_key, kNoise16MaxThreshold);
  lo = std::min(lo_key, hi);
  below = 0;
  at_lo = 0;
  bins.assign(hi - lo, 0u);
  has_sums = false;
  at_or_below = NoiseSums{};
  bin_unsat.assign(want_sums ? hi - lo : 0, 0u);
  bin_sums.assign(want_sums ? hi - lo : 0, 0u);
}

int active_simd_level() { return best_simd_level(); }

}  // namespace nae::detail
