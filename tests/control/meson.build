# tests of control
control_test_exe = executable('test_control',
  'test_nelder_mead.cpp', 'test_mean_brightness.cpp',
  'test_gradient_ascent.cpp', 'test_ladder_search.cpp', 'test_response_watch.cpp',
  'test_delay_watch.cpp', 'test_gain_scale_watch.cpp',
  dependencies: [nae_core_dep, gtest_dep])
test('control', control_test_exe, protocol: 'gtest', suite: 'control', timeout: 120)

# Closed loop with the real metric and the simulator (a few seconds per case).
closed_loop_test_exe = executable('test_closed_loop',
  'test_closed_loop.cpp',
  cpp_args: ['-DNAE_TEST_DATA_DIR="' + meson.project_source_root() / 'tests' / 'data' + '"'],
  dependencies: [nae_sim_dep, gtest_dep])
# Under emulation (the aarch64 tree: qemu-user, about 11x slower, 675 s for the whole
# suite) a subset that still runs the ladder, Nelder-Mead and mean AE end to end on the
# scalar kernels (procedural scenes: that tree has no OpenCV, no photos); the native
# trees run every case.
closed_loop_args = meson.is_cross_build() ? ['--gtest_filter=' + ':'.join([
  'Scenes/ClosedLoopConverges.NearSweepOptimumWithoutStaleFrames/0',
  'ClosedLoop.AllBlackStartRecovers',
  'ClosedLoop.LadderReconvergesWithin30FramesAfter4xIlluminationStep',
  'ClosedLoop.LadderHoldsStill300StaticFrames', 'ClosedLoop.StaysPutFor300StaticFrames',
  'ClosedLoop.MeanBaselineReachesTargetMean'])] : []
test('closed_loop', closed_loop_test_exe, args: closed_loop_args, protocol: 'gtest',
  suite: 'control', timeout: 300)
