// Gather loops take the pixel stride as a compile-time constant (2: YUY2 luma,
// 3: RGB, 4: RGBx).  Forcing GCC's auto-vectoriser on them was measured slower
// (element-wise vector construction), so they stay scalar.
#include "image/image_ops.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define NAE_HAVE_SSSE3_SPLIT 1
#include <tmmintrin.h>
#endif

namespace nae {

ImageView downscale_box(const ImageView& src, int factor, std::vector<std::uint8_t>& out) {
  if (!src.valid() || factor < 1 || src.width < factor || src.height < factor) return {};
  const int ow = src.width / factor;
  const int oh = src.height / factor;
  out.resize(static_cast<std::size_t>(ow) * static_cast<std::size_t>(oh));
  if (factor == 1) return pack_copy(src, out);
  const std::uint32_t area = static_cast<std::uint32_t>(factor) * static_cast<std::uint32_t>(factor);
  std::vector<std::uint32_t> acc(static_cast<std::size_t>(ow));
  for (int oy = 0; oy < oh; ++oy) {
    std::fill(acc.begin(), acc.end(), 0u);
    for (int dy = 0; dy < factor; ++dy) {
      const std::uint8_t* row = src.row(oy * factor + dy);
      const std::ptrdiff_t ps = src.pixel_stride;
      for (int ox = 0; ox < ow; ++ox) {
        const std::uint8_t* p = row + static_cast<std::ptrdiff_t>(ox) * factor * ps;
        std::uint32_t s = 0;
        for (int dx = 0; dx < factor; ++dx) s += p[dx * ps];
        acc[static_cast<std::size_t>(ox)] += s;
      }
    }
    std::uint8_t* o = out.data() + static_cast<std::size_t>(oy) * static_cast<std::size_t>(ow);
    for (int ox = 0; ox < ow; ++ox)
      o[ox] = static_cast<std::uint8_t>((acc[static_cast<std::size_t>(ox)] + area / 2) / area);
  }
  return ImageView(out.data(), ow, oh, ow, 1);
}

namespace {

template <int PR, int PG, int PB>
void luma_row(const std::uint8_t* __restrict pr, const std::uint8_t* __restrict pg,
              const std::uint8_t* __restrict pb, std::uint8_t* __restrict o, int w) {
  for (int x = 0; x < w; ++x) {
    const std::uint32_t v = 19595u * pr[x * PR] + 38470u * pg[x * PG] + 7471u * pb[x * PB] + 32768u;
    o[x] = static_cast<std::uint8_t>(v >> 16);
  }
}

void luma_row_any(const std::uint8_t* pr, const std::uint8_t* pg, const std::uint8_t* pb,
                  std::ptrdiff_t sr, std::ptrdiff_t sg, std::ptrdiff_t sb, std::uint8_t* o, int w) {
  for (int x = 0; x < w; ++x) {
    const std::uint32_t v = 19595u * pr[x * sr] + 38470u * pg[x * sg] + 7471u * pb[x * sb] + 32768u;
    o[x] = static_cast<std::uint8_t>(v >> 16);
  }
}

// Planar luma, bit-identical to luma_row: 65536*Y' = 19595 R + 38470 G + 7471 B
// + 32768 with 38470 = 65536 - 27066, so the products fit signed 16-bit madd.
void luma_row_planar(const std::uint8_t* pr, const std::uint8_t* pg, const std::uint8_t* pb,
                     std::uint8_t* o, int w) {
  int x = 0;
#if defined(__SSE2__)
  const __m128i z = _mm_setzero_si128();
  const __m128i wrg = _mm_set1_epi32(static_cast<int>((static_cast<unsigned>(-27066) << 16) | 19595u));
  const __m128i wb = _mm_set1_epi32(7471);
  const __m128i round = _mm_set1_epi32(32768);
  for (; x + 8 <= w; x += 8) {
    const __m128i r = _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(pr + x)), z);
    const __m128i g = _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(pg + x)), z);
    const __m128i b = _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(pb + x)), z);
    __m128i y[2];
    for (int h = 0; h < 2; ++h) {
      const __m128i rg = h ? _mm_unpackhi_epi16(r, g) : _mm_unpacklo_epi16(r, g);
      const __m128i b0 = h ? _mm_unpackhi_epi16(b, z) : _mm_unpacklo_epi16(b, z);
      const __m128i g32 = h ? _mm_unpackhi_epi16(g, z) : _mm_unpacklo_epi16(g, z);
      __m128i v = _mm_add_epi32(_mm_madd_epi16(rg, wrg), _mm_madd_epi16(b0, wb));
      v = _mm_add_epi32(_mm_add_epi32(v, _mm_slli_epi32(g32, 16)), round);
      y[h] = _mm_srli_epi32(v, 16);
    }
    const __m128i y16 = _mm_packs_epi32(y[0], y[1]);  // values <= 255
    _mm_storel_epi64(reinterpret_cast<__m128i*>(o + x), _mm_packus_epi16(y16, y16));
  }
#endif
  luma_row<1, 1, 1>(pr + x, pg + x, pb + x, o + x, w - x);
}

#if defined(NAE_HAVE_SSSE3_SPLIT)
// pshufb masks picking byte `off` of each PS-byte pixel out of load k (of PS
// 16-byte loads covering 16 pixels); -128 zeroes a lane.
template <int PS>
struct SplitMasks {
  alignas(16) std::int8_t m[4][PS][16];
  SplitMasks() {
    for (int off = 0; off < 4; ++off)
      for (int k = 0; k < PS; ++k)
        for (int j = 0; j < 16; ++j) {
          const int s = PS * j + off;
          m[off][k][j] = static_cast<std::int8_t>((off < PS && s / 16 == k) ? s % 16 : -128);
        }
  }
};

// 16 pixels per step: the bytes at offsets off[0..2] of each pixel into out[0..2].
// Returns the first pixel not processed.
template <int PS>
__attribute__((target("ssse3"))) int split_row_ssse3(const std::uint8_t* src, int w,
                                                     const int* off, std::uint8_t* const* out) {
  static const SplitMasks<PS> masks;
  int x = 0;
  for (; x + 16 <= w; x += 16) {
    const std::uint8_t* p = src + PS * x;
    __m128i l[PS];
    for (int k = 0; k < PS; ++k) l[k] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16 * k));
    for (int c = 0; c < 3; ++c) {
      __m128i v = _mm_setzero_si128();
      for (int k = 0; k < PS; ++k)
        v = _mm_or_si128(v, _mm_shuffle_epi8(l[k], _mm_load_si128(reinterpret_cast<const __m128i*>(
                                                       masks.m[off[c]][k]))));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out[c] + x), v);
    }
  }
  return x;
}
#endif

template <int PS>
void gather_row(const std::uint8_t* __restrict p, std::uint8_t* __restrict o, int w) {
  for (int x = 0; x < w; ++x) o[x] = p[x * PS];
}

}  // namespace

ImageView luma_bt601(const ImageView& r, const ImageView& g, const ImageView& b,
                     std::vector<std::uint8_t>& out) {
  if (!r.valid() || !g.valid() || !b.valid()) return {};
  if (r.width != g.width || r.width != b.width || r.height != g.height || r.height != b.height)
    return {};
  const int w = r.width;
  const int h = r.height;
  out.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  const int sr = r.pixel_stride, sg = g.pixel_stride, sb = b.pixel_stride;
  for (int y = 0; y < h; ++y) {
    std::uint8_t* o = out.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    if (sr == 3 && sg == 3 && sb == 3)
      luma_row<3, 3, 3>(r.row(y), g.row(y), b.row(y), o, w);
    else if (sr == 4 && sg == 4 && sb == 4)
      luma_row<4, 4, 4>(r.row(y), g.row(y), b.row(y), o, w);
    else if (sr == 1 && sg == 1 && sb == 1)
      luma_row_planar(r.row(y), g.row(y), b.row(y), o, w);
    else
      luma_row_any(r.row(y), g.row(y), b.row(y), sr, sg, sb, o, w);
  }
  return ImageView(out.data(), w, h, w, 1);
}

bool split_planes(const ImageView& r, const ImageView& g, const ImageView& b,
                  std::vector<std::uint8_t> out[3], ImageView planes[3]) {
  if (!r.valid() || !g.valid() || !b.valid()) return false;
  if (r.width != g.width || r.width != b.width || r.height != g.height || r.height != b.height)
    return false;
  const ImageView* in[3] = {&r, &g, &b};
  const int w = r.width;
  const int h = r.height;
  // Interleaved: one pixel stride of 3 (RGB/BGR) or 4 (RGBx/BGRx...), one row
  // stride, the three channels at distinct byte offsets within a pixel.
  const std::uint8_t* base = std::min({r.data, g.data, b.data});
  const int ps = r.pixel_stride;
  bool interleaved = (ps == 3 || ps == 4) && g.pixel_stride == ps && b.pixel_stride == ps &&
                     r.row_stride == g.row_stride && r.row_stride == b.row_stride;
  int off[3] = {0, 0, 0};
  for (int c = 0; c < 3 && interleaved; ++c) {
    off[c] = static_cast<int>(in[c]->data - base);
    interleaved = off[c] < ps;
  }
  interleaved = interleaved && off[0] != off[1] && off[0] != off[2] && off[1] != off[2];
  if (!interleaved) {
    for (int c = 0; c < 3; ++c) planes[c] = pack_copy(*in[c], out[c]);
    return true;
  }
  for (int c = 0; c < 3; ++c) out[c].resize(r.pixel_count());
#if defined(NAE_HAVE_SSSE3_SPLIT)
  static const bool ssse3 = __builtin_cpu_supports("ssse3");
#endif
  for (int y = 0; y < h; ++y) {
    std::uint8_t* rows[3];
    for (int c = 0; c < 3; ++c)
      rows[c] = out[c].data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    const std::uint8_t* p = base + static_cast<std::ptrdiff_t>(y) * r.row_stride;
    int x = 0;
#if defined(NAE_HAVE_SSSE3_SPLIT)
    // A step reads PS*16 bytes from p + PS*x.  `base` may sit past the start of
    // the pixel (xRGB: offsets 1..3), so a step can touch up to PS-1 bytes of the
    // following pixel: keep the last pixel for the scalar loop.
    if (ssse3 && w > 1)
      x = ps == 3 ? split_row_ssse3<3>(p, w - 1, off, rows) : split_row_ssse3<4>(p, w - 1, off, rows);
#endif
    for (; x < w; ++x)
      for (int c = 0; c < 3; ++c) rows[c][x] = p[ps * x + off[c]];
  }
  for (int c = 0; c < 3; ++c) planes[c] = ImageView(out[c].data(), w, h, w, 1);
  return true;
}

ImageView pack_copy(const ImageView& src, std::vector<std::uint8_t>& out) {
  if (!src.valid()) return {};
  const int w = src.width;
  out.resize(src.pixel_count());
  for (int y = 0; y < src.height; ++y) {
    const std::uint8_t* p = src.row(y);
    std::uint8_t* o = out.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    switch (src.pixel_stride) {
      case 1: std::copy(p, p + w, o); break;
      case 2: gather_row<2>(p, o, w); break;
      case 3: gather_row<3>(p, o, w); break;
      case 4: gather_row<4>(p, o, w); break;
      default:
        for (int x = 0; x < w; ++x) o[x] = p[static_cast<std::ptrdiff_t>(x) * src.pixel_stride];
    }
  }
  return ImageView(out.data(), w, src.height, w, 1);
}

namespace {

// round((v - 16) * 255 / 219), clipped: 9539 / 8192 gives the exactly rounded
// value for every v in 0..255 (checked by the unit test).
inline std::uint8_t stretch_limited(int v) {
  const int r = ((v - 16) * 9539 + 4096) >> 13;
  return static_cast<std::uint8_t>(std::clamp(r, 0, 255));
}

#if defined(NAE_HAVE_SSSE3_SPLIT)
// 16 pixels per step: pmulhrsw computes (4 (v - 16) * 9539 + 2^14) >> 15, the
// same rounding as stretch_limited(); packus clips to 0..255.  Returns the first
// pixel not processed.
__attribute__((target("ssse3"))) int stretch_row_ssse3(const std::uint8_t* in, int w, std::uint8_t* out) {
  const __m128i zero = _mm_setzero_si128(), k16 = _mm_set1_epi16(16), scale = _mm_set1_epi16(9539);
  int x = 0;
  for (; x + 16 <= w; x += 16) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + x));
    __m128i lo = _mm_slli_epi16(_mm_sub_epi16(_mm_unpacklo_epi8(v, zero), k16), 2);
    __m128i hi = _mm_slli_epi16(_mm_sub_epi16(_mm_unpackhi_epi8(v, zero), k16), 2);
    lo = _mm_mulhrs_epi16(lo, scale);
    hi = _mm_mulhrs_epi16(hi, scale);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + x), _mm_packus_epi16(lo, hi));
  }
  return x;
}
#endif

}  // namespace

double limited_to_full_range(double y) {
  return std::clamp((y - 16.0) * 255.0 / 219.0, 0.0, 255.0);
}

ImageView expand_limited_range(const ImageView& y, std::vector<std::uint8_t>& out) {
  if (!y.valid()) return {};
  out.resize(y.pixel_count());
#if defined(NAE_HAVE_SSSE3_SPLIT)
  static const bool ssse3 = __builtin_cpu_supports("ssse3");
#endif
  for (int r = 0; r < y.height; ++r) {
    const std::uint8_t* in = y.row(r);
    std::uint8_t* o = out.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(y.width);
    int x = 0;
#if defined(NAE_HAVE_SSSE3_SPLIT)
    if (ssse3 && y.pixel_stride == 1) x = stretch_row_ssse3(in, y.width, o);
#endif
    const std::ptrdiff_t ps = y.pixel_stride;
    for (; x < y.width; ++x) o[x] = stretch_limited(in[static_cast<std::ptrdiff_t>(x) * ps]);
  }
  return ImageView(out.data(), y.width, y.height, y.width, 1);
}

}  // namespace nae
