// Makes GLib drop its first quark block on purpose, whatever plugins a machine has:
// glib_init (run by the loader's _dl_init) allocates a block of 2048 quark
// pointers; the quark that fills it makes g_quark_new copy the table into a
// bigger block and leak the old one (gquark.c).  A GStreamer suite crosses 2048
// only with enough plugins installed, so check-unsymbolized.sh uses this program
// to know the block is there for lsan.supp to suppress.  Stops well below 4096,
// where the second (32 KB) block would be dropped too, outside the loader.
#include <glib.h>

#include <cstdio>
#include <string>

int main() {
  constexpr GQuark kFirstBlockQuarks = 2048;
  GQuark last = 0;
  for (int i = 0; last <= kFirstBlockQuarks + 16; ++i) {
    const std::string name = "nae-quark-probe-" + std::to_string(i);
    last = g_quark_from_string(name.c_str());
  }
  std::printf("quarks: %u\n", last);
  return 0;
}
