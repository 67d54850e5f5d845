# Sanitized builds only (-Db_sanitize=address,...): a canary that must be caught,
# so a broken sanitizer setup cannot pass silently (see check-canary.sh).
if get_option('b_sanitize').contains('address')
  sanitizer_canary_exe = executable('sanitizer_canary', 'sanitizer_canary.cpp')
  test('sanitizer_canary', find_program('bash'),
    args: [files('check-canary.sh'), sanitizer_canary_exe,
           get_option('b_sanitize').contains('undefined') ? 'ub' : 'no-ub'],
    suite: 'sanitizers', timeout: 60)
endif
