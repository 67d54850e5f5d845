# Sanitized builds only (-Db_sanitize=address,...): a canary that must be caught,
# so a broken sanitizer setup cannot pass silently (see check-canary.sh).
if get_option('b_sanitize').contains('address')
  sanitizer_canary_exe = executable('sanitizer_canary', 'sanitizer_canary.cpp')
  test('sanitizer_canary', find_program('bash'),
    args: [files('check-canary.sh'), sanitizer_canary_exe,
           get_option('b_sanitize').contains('undefined') ? 'ub' : 'no-ub'],
    suite: 'sanitizers', timeout: 60)
endif

# lsan.supp must hold on a machine without llvm-symbolizer or libc6-dbg (issue 14):
# GLib's dropped quark block (forced by quark_block_drop) and a GStreamer suite,
# run with both hidden (root only; skipped otherwise).
if get_option('b_sanitize').contains('address') and is_variable('camsimsrc_test_exe')
  quark_block_drop_exe = executable('quark_block_drop', 'quark_block_drop.cpp',
    dependencies: dependency('glib-2.0'))
  test('lsan_unsymbolized', find_program('bash'),
    args: [files('check-unsymbolized.sh'), quark_block_drop_exe, camsimsrc_test_exe,
           nae_gst_plugin_dir],
    depends: nae_gst_plugin, suite: 'sanitizers', timeout: 180)
endif
