// Patch-PCA noise estimator: Chen, Zhu & Heng (ICCV 2015) with an iterated
// weak-texture patch selection after Liu, Tanaka & Okutomi (IEEE TIP 2013).
#include "metric/pca_noise_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nae {

namespace {

constexpr int kBatch = 64;  // patches per int32 batch: 64 * 255^2 fits int32 easily
constexpr std::uint32_t kClipped = std::numeric_limits<std::uint32_t>::max();

struct Grid {
  int step = 1, nx = 0, ny = 0;
  std::uint64_t count() const { return static_cast<std::uint64_t>(nx) * static_cast<std::uint64_t>(ny); }
};

Grid make_grid(int width, int height, int k, int stride, std::uint32_t max_patches) {
  Grid g;
  g.step = stride;
  for (;;) {
    g.nx = (width - k) / g.step + 1;
    g.ny = (height - k) / g.step + 1;
    if (g.count() <= max_patches) return g;
    ++g.step;
  }
}

// y^T L y for the patch y, L the Laplacian of the 4-neighbour k x k grid: the
// sum of squared horizontal and vertical neighbour differences.  kClipped when
// a pixel is outside [lo, hi].
std::uint32_t patch_energy(const ImageView& v, int x0, int y0, int k, int lo, int hi) {
  std::uint32_t e = 0;
  const std::uint8_t* prev = nullptr;
  for (int dy = 0; dy < k; ++dy) {
    const std::uint8_t* row = v.row(y0 + dy) + static_cast<std::ptrdiff_t>(x0) * v.pixel_stride;
    int left = -1;
    for (int dx = 0; dx < k; ++dx) {
      const int p = row[static_cast<std::ptrdiff_t>(dx) * v.pixel_stride];
      if (p < lo || p > hi) return kClipped;
      if (left >= 0) e += static_cast<std::uint32_t>((p - left) * (p - left));
      if (prev) {
        const int u = prev[static_cast<std::ptrdiff_t>(dx) * v.pixel_stride];
        e += static_cast<std::uint32_t>((p - u) * (p - u));
      }
      left = p;
    }
    prev = row;
  }
  return e;
}

// Sum of pixels and of pixel products over a list of patches, exact in integers.
class Accumulator {
 public:
  Accumulator(const ImageView& v, const Grid& g, int k, PcaNoiseScratch& s)
      : v_(v), g_(g), k_(k), d_(k * k), s_(s) {
    s_.block.assign(static_cast<std::size_t>(d_) * kBatch, 0);
    s_.sums.assign(static_cast<std::size_t>(d_), 0);
    s_.products.assign(static_cast<std::size_t>(d_) * static_cast<std::size_t>(d_ + 1) / 2, 0);
  }

  // Adds (sign +1) or removes (sign -1) the patches at grid indices keys[i] & 0xffffffff.
  void apply(const std::uint64_t* keys, std::size_t n, int sign) {
    for (std::size_t start = 0; start < n; start += kBatch) {
      const int nb = static_cast<int>(std::min<std::size_t>(kBatch, n - start));
      gather(keys + start, nb);
      flush(sign);
    }
  }

 private:
  void gather(const std::uint64_t* keys, int nb) {
    std::int16_t* block = s_.block.data();
    for (int b = 0; b < kBatch; ++b) {
      if (b >= nb) {  // zero columns add nothing
        for (int i = 0; i < d_; ++i) block[i * kBatch + b] = 0;
        continue;
      }
      const auto index = static_cast<std::uint32_t>(keys[b] & 0xffffffffu);
      const int x0 = static_cast<int>(index % static_cast<std::uint32_t>(g_.nx)) * g_.step;
      const int y0 = static_cast<int>(index / static_cast<std::uint32_t>(g_.nx)) * g_.step;
      for (int dy = 0; dy < k_; ++dy) {
        const std::uint8_t* row = v_.row(y0 + dy) + static_cast<std::ptrdiff_t>(x0) * v_.pixel_stride;
        for (int dx = 0; dx < k_; ++dx)
          block[(dy * k_ + dx) * kBatch + b] = row[static_cast<std::ptrdiff_t>(dx) * v_.pixel_stride];
      }
    }
  }

  void flush(int sign) {
    const std::int16_t* block = s_.block.data();
    std::int64_t* prod = s_.products.data();
    for (int i = 0; i < d_; ++i) {
      const std::int16_t* a = block + i * kBatch;
      std::int32_t sum = 0;
      for (int b = 0; b < kBatch; ++b) sum += a[b];
      s_.sums[static_cast<std::size_t>(i)] += sign * sum;
      for (int j = i; j < d_; ++j) {
        const std::int16_t* c = block + j * kBatch;
        std::int32_t dot = 0;  // int16 x int16 -> int32 dot product (vectorises to pmaddwd)
        for (int b = 0; b < kBatch; ++b) dot += static_cast<std::int32_t>(a[b]) * c[b];
        *prod++ += sign * dot;
      }
    }
  }

  ImageView v_;
  Grid g_;
  int k_, d_;
  PcaNoiseScratch& s_;
};

// Patch covariance (1/N normalisation, as Chen et al.) from the exact sums,
// then its Chen et al. noise variance.
struct Variance {
  double chen = 0;       // Chen et al.'s eigenvalue mean
  double corrected = 0;  // ... divided by its Marchenko-Pastur shrinkage
};

Variance chen_variance_from_sums(std::uint64_t n, int d, bool mp_correction, PcaNoiseScratch& s) {
  const auto nn = static_cast<std::int64_t>(n);
  const double inv_n2 = 1.0 / (static_cast<double>(n) * static_cast<double>(n));
  s.cov.resize(static_cast<std::size_t>(d) * static_cast<std::size_t>(d));
  const std::int64_t* prod = s.products.data();
  for (int i = 0; i < d; ++i)
    for (int j = i; j < d; ++j) {
      // n * sum(p_i p_j) - sum(p_i) sum(p_j): exact in int64 for n <= 4e6.
      const std::int64_t num = nn * *prod++ - s.sums[static_cast<std::size_t>(i)] * s.sums[static_cast<std::size_t>(j)];
      const double c = static_cast<double>(num) * inv_n2;
      s.cov[static_cast<std::size_t>(i * d + j)] = c;
      s.cov[static_cast<std::size_t>(j * d + i)] = c;
    }
  detail::symmetric_eigenvalues(s.cov.data(), d, s.eigen, s.tridiag);
  std::size_t kept = 0;
  Variance v;
  v.chen = detail::chen_noise_variance(s.eigen, &kept);
  // The lowest `kept` sample eigenvalues of pure noise average below sigma^2
  // (Marchenko-Pastur spread, large when n is not >> d); undo that (our addition).
  v.corrected = mp_correction
                    ? v.chen / detail::marchenko_pastur_lower_mean(d, static_cast<double>(n - 1), kept)
                    : v.chen;
  return v;
}

// Standard normal quantile by bisection on erfc (called once per estimate).
double normal_quantile(double q) {
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < q) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

// q-quantile of y^T L y / sigma^2 for y ~ N(mu 1, sigma^2 I) on a k x k patch
// (any mu: L 1 = 0).
// Mean tr(L) and variance 2 tr(L^2) (L = D - A: tr(L^2) = sum deg^2 + sum deg),
// matched to a Gamma law as Liu et al. (2013) do, whose quantile is taken by the
// Wilson-Hilferty cube-root normal approximation.
double noise_energy_quantile(int k, double q) {
  double sum_deg = 0, sum_deg2 = 0;
  for (int y = 0; y < k; ++y)
    for (int x = 0; x < k; ++x) {
      const int deg = (x > 0) + (x < k - 1) + (y > 0) + (y < k - 1);
      sum_deg += deg;
      sum_deg2 += deg * deg;
    }
  const double mean = sum_deg, var = 2.0 * (sum_deg2 + sum_deg);
  const double alpha = mean * mean / var;
  const double z = normal_quantile(q);
  const double c = 1.0 - 1.0 / (9.0 * alpha) + z / (3.0 * std::sqrt(alpha));
  return mean * std::max(c, 0.0) * std::max(c, 0.0) * std::max(c, 0.0);
}

}  // namespace

std::string PcaNoiseParams::validate() const {
  if (patch_size < 2 || patch_size > 12) return "patch_size must be 2..12";
  if (stride < 1 || stride > 64) return "stride must be 1..64";
  if (max_patches < 1 || max_patches > 4000000) return "max_patches must be 1..4000000";
  if (tau_low < 0 || tau_high > 255 || tau_low > tau_high)
    return "tau_low..tau_high must be a non-empty range inside 0..255";
  if (refine_iterations < 0 || refine_iterations > 10) return "refine_iterations must be 0..10";
  if (!(keep_quantile > 0.0 && keep_quantile < 1.0)) return "keep_quantile must be in (0, 1)";
  if (min_patches < 1) return "min_patches must be >= 1";
  return {};
}

namespace detail {

void jacobi_eigenvalues(double* a, int n, std::vector<double>& out) {
  const auto at = [a, n](int r, int c) -> double& { return a[r * n + c]; };
  for (int sweep = 0; sweep < 64; ++sweep) {
    double off = 0, diag = 0;
    for (int i = 0; i < n; ++i) {
      diag += at(i, i) * at(i, i);
      for (int j = i + 1; j < n; ++j) off += at(i, j) * at(i, j);
    }
    // Off-diagonal mass negligible against the diagonal: rotations no longer
    // move even the smallest eigenvalues (~sigma^2 >= 1e-2 vs up to ~1e4).
    if (!(off > 1e-22 * diag)) break;
    for (int p = 0; p < n - 1; ++p)
      for (int q = p + 1; q < n; ++q) {
        const double apq = at(p, q);
        if (apq == 0.0) continue;
        const double app = at(p, p), aqq = at(q, q);
        const double theta = (aqq - app) / (2.0 * apq);
        // Smaller rotation angle (|t| <= 1) for stability; 1/(2 theta) when theta^2 would overflow.
        const double t = std::abs(theta) > 1e150
                             ? 0.5 / theta
                             : (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int r = 0; r < n; ++r) {
          if (r == p || r == q) continue;
          const double arp = at(p, r), arq = at(q, r);
          const double nrp = c * arp - s * arq, nrq = s * arp + c * arq;
          at(p, r) = at(r, p) = nrp;
          at(q, r) = at(r, q) = nrq;
        }
        at(p, p) = app - t * apq;
        at(q, q) = aqq + t * apq;
        at(p, q) = at(q, p) = 0.0;
      }
  }
  out.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) out[static_cast<std::size_t>(i)] = at(i, i);
  std::sort(out.begin(), out.end());
}

void symmetric_eigenvalues(double* a, int n, std::vector<double>& out, std::vector<double>& work) {
  const auto at = [a, n](int r, int c) -> double& { return a[r * n + c]; };
  // Householder reduction to tridiagonal form T = Q^T A Q (eigenvalues only):
  // step k zeroes column k below the subdiagonal with H = I - beta v v^T and
  // updates the trailing block as A - v w^T - w v^T, w = p - (beta/2)(p.v) v, p = beta A v.
  work.assign(static_cast<std::size_t>(4 * n), 0.0);
  double* diag = work.data();
  double* off = diag + n;  // off[i] couples i and i+1
  double* v = off + n;
  double* w = v + n;
  for (int k = 0; k + 2 < n; ++k) {
    const int m = k + 1;  // trailing block starts here
    double norm2 = 0;
    for (int i = m; i < n; ++i) norm2 += at(i, k) * at(i, k);
    diag[k] = at(k, k);
    const double x0 = at(m, k);
    const double alpha = x0 > 0 ? -std::sqrt(norm2) : std::sqrt(norm2);
    const double vnorm2 = norm2 - x0 * x0 + (x0 - alpha) * (x0 - alpha);
    off[k] = alpha;
    if (!(vnorm2 > 0)) {  // column already reduced
      off[k] = x0;
      continue;
    }
    for (int i = m; i < n; ++i) v[i] = at(i, k);
    v[m] = x0 - alpha;
    const double beta = 2.0 / vnorm2;
    double pv = 0;
    for (int i = m; i < n; ++i) {
      double sum = 0;
      const double* row = a + i * n;
      for (int j = m; j < n; ++j) sum += row[j] * v[j];
      w[i] = beta * sum;
      pv += w[i] * v[i];
    }
    const double half = 0.5 * beta * pv;
    for (int i = m; i < n; ++i) w[i] -= half * v[i];
    for (int i = m; i < n; ++i) {
      double* row = a + i * n;
      const double vi = v[i], wi = w[i];
      for (int j = m; j < n; ++j) row[j] -= vi * w[j] + wi * v[j];
    }
  }
  if (n >= 2) {
    diag[n - 2] = at(n - 2, n - 2);
    off[n - 2] = at(n - 1, n - 2);
  }
  diag[n - 1] = at(n - 1, n - 1);

  // Eigenvalues of T by the implicit QL method with Wilkinson-type shifts
  // (eigenvalues only, O(n^2)); off[n-1] = 0 closes the matrix.
  off[n - 1] = 0.0;
  const double eps = std::numeric_limits<double>::epsilon();
  for (int l = 0; l < n; ++l) {
    for (int iter = 0; iter < 64; ++iter) {
      int m = l;
      for (; m + 1 < n; ++m)  // first negligible coupling at or after l
        if (std::abs(off[m]) <= eps * (std::abs(diag[m]) + std::abs(diag[m + 1]))) break;
      if (m == l) break;  // diag[l] converged
      double g = (diag[l + 1] - diag[l]) / (2.0 * off[l]);
      double r = std::hypot(g, 1.0);
      g = diag[m] - diag[l] + off[l] / (g + (g >= 0 ? r : -r));
      double sn = 1.0, cs = 1.0, p = 0.0;
      bool deflated = false;
      for (int i = m - 1; i >= l; --i) {  // chase the bulge up from m to l
        const double f = sn * off[i], b = cs * off[i];
        r = std::hypot(f, g);
        off[i + 1] = r;
        if (r == 0.0) {  // underflow: split here and restart
          diag[i + 1] -= p;
          off[m] = 0.0;
          deflated = true;
          break;
        }
        sn = f / r;
        cs = g / r;
        g = diag[i + 1] - p;
        r = (diag[i] - g) * sn + 2.0 * cs * b;
        p = sn * r;
        diag[i + 1] = g + p;
        g = cs * r - b;
      }
      if (deflated) continue;
      diag[l] -= p;
      off[l] = g;
      off[m] = 0.0;
    }
  }
  out.assign(diag, diag + n);
  std::sort(out.begin(), out.end());
}

double chen_noise_variance(const std::vector<double>& ascending, std::size_t* kept) {
  // Chen et al. 2015, Algorithm 1: drop the largest eigenvalues one by one
  // until the mean of the rest is also their median (as many above as below).
  double total = 0;
  for (double v : ascending) total += v;
  for (std::size_t c = ascending.size(); c >= 1; --c) {
    const double mean = total / static_cast<double>(c);
    std::size_t below = 0, above = 0;
    for (std::size_t i = 0; i < c; ++i) {
      below += ascending[i] < mean;
      above += ascending[i] > mean;
    }
    if (below == above) {
      if (kept) *kept = c;
      return std::max(mean, 0.0);
    }
    total -= ascending[c - 1];
  }
  if (kept) *kept = 0;
  return 0.0;  // empty input
}

double marchenko_pastur_lower_mean(int d, double n, std::size_t c) {
  const double y = static_cast<double>(d) / n;
  if (!(y > 0) || c == 0) return 1.0;
  const double yc = std::min(y, 0.999);
  const double a = (1 - std::sqrt(yc)) * (1 - std::sqrt(yc)), b = (1 + std::sqrt(yc)) * (1 + std::sqrt(yc));
  // x = a + (b - a)(1 - cos t)/2 makes the density's square-root edges smooth:
  // p(x) dx = ((b - a)/2)^2 sin^2 t / (2 pi y x) dt, integrated by the midpoint rule.
  constexpr int kSteps = 512;
  constexpr double kPiD = 3.14159265358979323846;
  const double dt = kPiD / kSteps, half = 0.5 * (b - a);
  double cdf = 0, sum_q = 0;
  std::size_t i = 0;  // next quantile (i + 0.5) / d to place
  for (int step = 0; step < kSteps && i < c; ++step) {
    const double t = (step + 0.5) * dt;
    const double x = a + half * (1 - std::cos(t));
    const double mass = half * half * std::sin(t) * std::sin(t) / (2 * kPiD * yc * x) * dt;
    const double next = cdf + mass;
    while (i < c && (static_cast<double>(i) + 0.5) / d <= next) {  // interpolate x inside the step
      const double frac = mass > 0 ? ((static_cast<double>(i) + 0.5) / d - cdf) / mass : 0.5;
      const double x0 = a + half * (1 - std::cos(t - 0.5 * dt)), x1 = a + half * (1 - std::cos(t + 0.5 * dt));
      sum_q += x0 + frac * (x1 - x0);
      ++i;
    }
    cdf = next;
  }
  for (; i < c; ++i) sum_q += b;  // quantiles lost to integration round-off
  return sum_q / static_cast<double>(c);
}

}  // namespace detail

PcaNoiseResult estimate_noise_pca(const ImageView& plane, const PcaNoiseParams& params,
                                  PcaNoiseScratch& s) {
  PcaNoiseResult r;
  const int k = params.patch_size;
  if (!params.validate().empty() || !plane.valid() || plane.width < k || plane.height < k) return r;
  const int d = k * k;
  const Grid g = make_grid(plane.width, plane.height, k, params.stride, params.max_patches);

  // Energies of all unclipped patches, sorted: a weak-texture selection is a prefix.
  std::vector<std::uint64_t>& keys = s.keys;
  keys.clear();
  for (int gy = 0; gy < g.ny; ++gy)
    for (int gx = 0; gx < g.nx; ++gx) {
      const std::uint32_t e = patch_energy(plane, gx * g.step, gy * g.step, k, params.tau_low, params.tau_high);
      if (e != kClipped)
        keys.push_back(static_cast<std::uint64_t>(e) << 32 |
                       static_cast<std::uint32_t>(gy * g.nx + gx));
    }
  std::sort(keys.begin(), keys.end());
  // At least 2 d patches keep the Marchenko-Pastur ratio d/n <= 1/2.
  const std::uint64_t need = std::max<std::uint64_t>(params.min_patches, 2 * static_cast<std::uint64_t>(d));
  r.patches = keys.size();
  if (keys.size() < 2) return r;  // no covariance at all (flagged invalid, sigma 0)

  Accumulator acc(plane, g, k, s);
  acc.apply(keys.data(), keys.size(), +1);
  Variance var = chen_variance_from_sums(keys.size(), d, params.mp_correction, s);
  r.chen_sigma = std::sqrt(var.chen);

  const double energy_factor = noise_energy_quantile(k, params.keep_quantile);
  std::size_t prefix = keys.size();
  for (int it = 0; it < params.refine_iterations; ++it) {
    // Threshold from Chen's raw value even with mp_correction: the corrected
    // one is larger and lets texture back in (tests/data ratios at sigma 5
    // and 10 fall from 15.6x / 9.2x to 9.2x / 5.5x).
    const double limit = std::floor(var.chen * energy_factor);
    const auto limit_key = limit >= 4294967295.0
                               ? std::numeric_limits<std::uint64_t>::max()
                               : (static_cast<std::uint64_t>(limit) << 32 | 0xffffffffu);
    const auto next = static_cast<std::size_t>(
        std::upper_bound(keys.begin(), keys.end(), limit_key) - keys.begin());
    // Too few weak-texture patches: keep the last estimate.  (Refining on the
    // min_patches lowest-energy ones instead helps the swatches but biases a
    // rank-4 sinusoid plane 18 % low: see the tests.)
    if (next == prefix || next < need) break;
    if (next < prefix) acc.apply(keys.data() + next, prefix - next, -1);
    else acc.apply(keys.data() + prefix, next - prefix, +1);
    prefix = next;
    var = chen_variance_from_sums(prefix, d, params.mp_correction, s);
    r.iterations = it + 1;
  }
  r.sigma = std::sqrt(var.corrected);
  r.patches = prefix;
  r.valid = prefix >= need;
  return r;
}

}  // namespace nae
