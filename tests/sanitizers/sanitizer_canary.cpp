// Deliberate errors, one per mode, that the sanitized test run must report
// (tests/sanitizers/check-canary.sh): if this program's leak, overflow or
// undefined behaviour goes unreported, the sanitizer setup (options,
// suppressions, runtime) is broken and a clean run of the suites proves nothing.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace {

// noinline: the name stays on the allocation stack the report prints.
[[gnu::noinline]] int* nae_canary_leak(int n) {
  int* p = new int[static_cast<unsigned>(n)];
  for (int i = 0; i < n; ++i) p[i] = i;
  return p;
}

volatile int sink = 0;

}  // namespace

int main(int argc, char** argv) {
  const char* mode = argc > 1 ? argv[1] : "";
  // The sizes and indices come from the command line so the compiler cannot see the error.
  const int n = argc > 2 ? std::atoi(argv[2]) : 16;
  if (std::strcmp(mode, "clean") == 0) {
    int* p = nae_canary_leak(n);
    sink = p[n - 1];
    delete[] p;
    return 0;
  }
  if (std::strcmp(mode, "leak") == 0) {
    int* p = nae_canary_leak(n);
    sink = p[0];
    p = nullptr;  // the only pointer is gone: a definite leak
    return sink;
  }
  if (std::strcmp(mode, "overflow") == 0) {
    int* p = nae_canary_leak(n);
    sink = p[n];  // one past the end
    delete[] p;
    return 0;
  }
  if (std::strcmp(mode, "ub") == 0) {
    int big = std::numeric_limits<int>::max() - 1 + (n > 0 ? 1 : 0);
    sink = big + n;  // signed overflow
    return 0;
  }
  std::fprintf(stderr, "usage: %s clean|leak|overflow|ub [n]\n", argv[0]);
  return 2;
}
