# tests of sim
# test_scene_load reads image files: OpenCV builds only.
sim_test_exe = executable('test_sim',
  'test_camera_simulator.cpp', 'test_evaluation.cpp', have_opencv ? ['test_scene_load.cpp'] : [],
  dependencies: [nae_sim_dep, gtest_dep])
test('sim', sim_test_exe, protocol: 'gtest', suite: 'sim', timeout: 120)

# Issue 9 (F): the paper metric in dim scenes (documented behaviour) and noise-aware-robust.
dim_scene_test_exe = executable('test_dim_scene', 'test_dim_scene.cpp',
  dependencies: [nae_sim_dep, gtest_dep])
# Emulated (aarch64 tree): without four of the slow sweeps, which the native trees run;
# the residual-black cases of the issue stay.
dim_scene_args = meson.is_cross_build() ? ['--gtest_filter=-' + ':'.join([
  'DimScene.RobustNeverPicksMoreGainThanPaperWhenDim',
  'DimScene.RobustWithZ372StillPicksMaxGainWithResidualBlack',
  'DimScene.PaperMetricKeepsLongExposureWithPlainSensorAtSameLight',
  'DimScene.RobustMatchesPaperOnBrightScenes'])] : []
test('dim_scene', dim_scene_test_exe, args: dim_scene_args, protocol: 'gtest', suite: 'sim',
  timeout: 300)

# Issue 8: second view under a known homography and the ORB correct-match ratio.
if have_opencv_features
  two_view_test_exe = executable('test_two_view', 'test_two_view.cpp',
    dependencies: [nae_task_dep, gtest_dep])
  test('two_view', two_view_test_exe, protocol: 'gtest', suite: 'sim', timeout: 120)

  # nae-task-eval (issue 8): one small case, sweep and closed-loop mode, bad input.
  test('task_eval', find_program('python3'), args: [files('task_eval_test.py'), nae_task_eval_exe],
    suite: 'sim', timeout: 300)
endif

# Issue 15's bench (nae-sim --bench) with the re-scored yardstick, and the script that
# turns its output into docs/benchmarks.md's tables.  Native trees only: the script
# starts nae-sim itself, without the cross file's exe_wrapper.
if not meson.is_cross_build()
  test('sim_bench', find_program('python3'),
    args: [files('sim_bench_test.py'), nae_sim_exe, files('../../scripts/bench-table.py'),
      files('../../docs/benchmarks.md')],
    suite: 'sim', timeout: 300)
endif
