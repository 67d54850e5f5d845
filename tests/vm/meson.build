# Integration test on a real V4L2 driver: vivid in a QEMU guest (issue 6).
# Runs alone (is_parallel: false): the emulated guest needs both cores, and
# other timing-sensitive tests should not compete with it.
if is_variable('nae_gst_plugin')
  test('vivid-v4l2', find_program('bash'),
    args: [files('run-vm.sh'), meson.project_build_root(), 'vivid', files('guest-tests.sh'),
           'vivid:n_devs=1:node_types=0x1'],
    env: {'NAE_BUILD_DIR': meson.project_build_root()},
    depends: nae_gst_plugin,
    suite: 'vm',
    timeout: 300,
    is_parallel: false)
endif
