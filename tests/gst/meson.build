# tests of gst: GoogleTest + GstHarness against the real plugin, loaded from
# the build tree through GST_PLUGIN_PATH with a private registry file per
# test (set GST_REGISTRY in each test's env: gst_test_env_vars + {...}).
gst_check_dep = dependency('gstreamer-check-1.0', version: '>= 1.20', include_type: 'system',
                           required: false)

gst_test_env_vars = {
  'GST_PLUGIN_PATH': nae_gst_plugin_dir,
  'GST_REGISTRY_UPDATE': 'yes',
}

if gst_check_dep.found()
  element_test_exe = executable('test_element',
    'test_element_util.cpp',
    'test_element_caps.cpp',
    'test_element_messages.cpp',
    'test_element_actuators.cpp',
    'test_element_docs.cpp',
    'test_element_baselines.cpp',
    'test_element_noise_method.cpp',
    cpp_args: ['-DNAE_ELEMENT_DOC="' + (meson.project_source_root() / 'docs' / 'element.md') + '"'],
    dependencies: [gst_plugin_deps, gst_check_dep, gtest_dep, thread_dep, nae_core_dep])
  test('element', element_test_exe, protocol: 'gtest', suite: 'gst',
       env: environment(gst_test_env_vars +
                        {'GST_REGISTRY': meson.current_build_dir() / 'registry-element.bin'}),
       depends: nae_gst_plugin, timeout: 300)
endif

# camsimsrc and the closed loop (C2).  The tests link their own copy of the
# applied-controls meta (it registers once per process, see nae-applied-meta.cpp).
if gst_check_dep.found()
  camsim_meta_src = files('../../gst/nae-applied-meta.cpp')
  camsim_inc = include_directories('../../gst')

  camsimsrc_test_exe = executable('test_camsimsrc',
    'test_camsimsrc.cpp', camsim_meta_src,
    include_directories: camsim_inc,
    dependencies: [gst_plugin_deps, gst_check_dep, gtest_dep])
  test('camsimsrc', camsimsrc_test_exe, protocol: 'gtest', suite: 'gst',
       env: environment(gst_test_env_vars +
                        {'GST_REGISTRY': meson.current_build_dir() / 'registry-camsimsrc.bin'}),
       depends: nae_gst_plugin, timeout: 120)

  pipeline_loop_test_exe = executable('test_pipeline_closed_loop',
    'test_closed_loop.cpp', camsim_meta_src,
    include_directories: camsim_inc,
    dependencies: [gst_plugin_deps, gtest_dep, nae_sim_dep])
  test('pipeline_closed_loop', pipeline_loop_test_exe, protocol: 'gtest', suite: 'gst',
       env: environment(gst_test_env_vars +
                        {'GST_REGISTRY': meson.current_build_dir() / 'registry-closed-loop.bin'}),
       depends: nae_gst_plugin, timeout: 300)
endif

# Hostile pipelines, bad actuation, concurrent writers and the short soak (issue 7).
if gst_check_dep.found()
  hostile_test_exe = executable('test_element_hostile',
    'test_element_util.cpp',
    'test_element_hostile.cpp',
    'test_element_bad_actuation.cpp',
    'test_element_threads.cpp',
    'test_fake_v4l2.cpp',
    # test_fake_v4l2.cpp defines ioctl(): exported, the plugin's calls land there.
    export_dynamic: true,
    dependencies: [gst_plugin_deps, gst_check_dep, gtest_dep, thread_dep])
  test('element_hostile', hostile_test_exe, protocol: 'gtest', suite: 'gst',
       env: environment(gst_test_env_vars +
                        {'GST_REGISTRY': meson.current_build_dir() / 'registry-hostile.bin'}),
       depends: nae_gst_plugin, timeout: 300)
endif

# Short soak: scripts/soak on 5000 frames with 2 scene changes (the long run,
# 100,000 frames, is documented in docs/testing.md).  Needs python3-gi; not in
# sanitizer builds (python3 cannot load an instrumented plugin without LD_PRELOAD).
soak_python = find_program('/usr/bin/python3', required: false)
if soak_python.found() and get_option('b_sanitize') == 'none' and run_command(soak_python, '-c',
    'import gi; gi.require_version("Gst", "1.0"); from gi.repository import Gst',
    check: false).returncode() == 0
  test('soak_short', soak_python,
       args: [meson.project_source_root() / 'scripts' / 'soak', '--frames', '5000',
              '--change-every', '2000', '--warmup', '1000'],
       env: environment(gst_test_env_vars +
                        {'GST_REGISTRY': meson.current_build_dir() / 'registry-soak.bin'}),
       depends: nae_gst_plugin, suite: 'gst', timeout: 120)
endif
