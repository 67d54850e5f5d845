# tests of metric
metric_test_exe = executable('test_metric',
  'test_quality_metric.cpp', 'test_noise_estimator.cpp', 'test_degenerate.cpp',
  'test_kernels.cpp', 'test_percentile_bracket.cpp', 'test_hold_watch.cpp',
  dependencies: [nae_core_dep, gtest_dep])
test('metric', metric_test_exe, protocol: 'gtest', suite: 'metric', timeout: 300)
# The same suite with the kernels capped at AVX2 and at SSE2: the levels this
# machine's CPU would otherwise never run end to end (NAE_SIMD_LEVEL, plane_scan.cpp).
# On aarch64 level 1 is NEON; metric_scalar runs the scalar kernels end to end there.
if host_machine.cpu_family() == 'x86_64'
  test('metric_avx2', metric_test_exe, protocol: 'gtest', suite: 'metric', timeout: 300,
    env: ['NAE_SIMD_LEVEL=2'])
  test('metric_sse2', metric_test_exe, protocol: 'gtest', suite: 'metric', timeout: 300,
    env: ['NAE_SIMD_LEVEL=1'])
elif host_machine.cpu_family() == 'aarch64'
  test('metric_scalar', metric_test_exe, protocol: 'gtest', suite: 'metric', timeout: 300,
    env: ['NAE_SIMD_LEVEL=0'])
endif

# nae-score / nae-noise-eval on committed photos (tests/data) and bad files.
metric_tool_python = find_program('python3')
if have_opencv
  test('tools', metric_tool_python,
    args: [files('tool_test.py'), nae_score_exe, nae_noise_eval_exe, meson.project_source_root() / 'tests' / 'data'],
    suite: 'metric', timeout: 300)
endif

# Baseline metrics (issue 8): mean, shim2014, zhang2017, kim2018.
baseline_test_exe = executable('test_baseline_metrics', 'test_baseline_metrics.cpp',
  'test_metric_dispatch.cpp',
  dependencies: [nae_core_dep, gtest_dep])
test('baseline_metrics', baseline_test_exe, protocol: 'gtest', suite: 'metric', timeout: 300)

# nae-eval (issue 8): small simulated sweep, CSV/PNG outputs, bad input.
if have_opencv
  test('nae_eval', metric_tool_python, args: [files('eval_test.py'), nae_eval_exe],
    suite: 'metric', timeout: 300)
endif

# Patch-PCA noise estimator (issue 3 stretch goal).
pca_noise_test_exe = executable('test_pca_noise_estimator', 'test_pca_noise_estimator.cpp',
  dependencies: [nae_core_dep, gtest_dep])
test('pca_noise_estimator', pca_noise_test_exe, protocol: 'gtest', suite: 'metric', timeout: 120)

# NoiseMethod::Pca through NoiseEstimator and QualityMetric (issue 3 stretch goal).
noise_method_test_exe = executable('test_noise_method', 'test_noise_method.cpp',
  dependencies: [nae_core_dep, gtest_dep])
test('noise_method', noise_method_test_exe, protocol: 'gtest', suite: 'metric', timeout: 120)

# MetricReference::Matlab against the authors' Metric_Our.m (issue 14).
# The photo cases need OpenCV to read PNGs (not in the aarch64 tree); the rule
# cases run everywhere.
matlab_reference_test_exe = executable('test_matlab_reference', 'test_matlab_reference.cpp',
  cpp_args: ['-DNAE_TEST_DATA_DIR="' + (meson.project_source_root() / 'tests' / 'data') + '"'] +
            (have_opencv ? ['-DNAE_TEST_HAVE_OPENCV=1'] : []),
  dependencies: have_opencv ? [nae_core_dep, opencv_dep, gtest_dep] : [nae_core_dep, gtest_dep])
test('matlab_reference', matlab_reference_test_exe, protocol: 'gtest', suite: 'metric', timeout: 120)

# docs/algorithm.md's parameter tables and quoted defaults against the code (issue 14).
algorithm_doc_test_exe = executable('test_algorithm_doc', 'test_algorithm_doc.cpp',
  cpp_args: ['-DNAE_ALGORITHM_DOC="' + (meson.project_source_root() / 'docs' / 'algorithm.md') + '"'],
  dependencies: [nae_sim_dep, gtest_dep])
test('algorithm_doc', algorithm_doc_test_exe, protocol: 'gtest', suite: 'metric', timeout: 60)

# Limited-range (16..235) luma scored like full range (issue 16).
limited_range_test_exe = executable('test_limited_range', 'test_limited_range.cpp',
  dependencies: [nae_core_dep, gtest_dep])
test('limited_range', limited_range_test_exe, protocol: 'gtest', suite: 'metric', timeout: 60)
