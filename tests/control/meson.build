# tests of control
control_test_exe = executable('test_control',
  'test_nelder_mead.cpp', 'test_mean_brightness.cpp',
  'test_gradient_ascent.cpp', 'test_ladder_search.cpp', 'test_response_watch.cpp',
  'test_delay_watch.cpp',
  dependencies: [nae_core_dep, gtest_dep])
test('control', control_test_exe, protocol: 'gtest', suite: 'control', timeout: 120)

# Closed loop with the real metric and the simulator (a few seconds per case).
closed_loop_test_exe = executable('test_closed_loop',
  'test_closed_loop.cpp',
  cpp_args: ['-DNAE_TEST_DATA_DIR="' + meson.project_source_root() / 'tests' / 'data' + '"'],
  dependencies: [nae_sim_dep, gtest_dep])
test('closed_loop', closed_loop_test_exe, protocol: 'gtest', suite: 'control', timeout: 300)
