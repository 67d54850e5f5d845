# Integration tests on real V4L2 drivers in a QEMU guest: vivid (issue 6), and
# uvcvideo with nae-uvc-cam as the webcam (issue 16).  Each runs alone (is_parallel: false): the emulated guest needs both cores, and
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

# uvcvideo + nae-uvc-cam: needs the emulator (libusbredirparser-dev, scripts/deps vm;
# run-uvc.sh skips, naming the package, when it is not built) and nae-sim for the
# sweep the converged setting is judged against.
if is_variable('nae_gst_plugin')
  test('uvc-v4l2', find_program('bash'),
    args: [files('run-uvc.sh'), meson.project_build_root()],
    env: {'NAE_BUILD_DIR': meson.project_build_root()},
    depends: [nae_gst_plugin, nae_sim_exe] +
             (is_variable('nae_uvc_cam_exe') ? [nae_uvc_cam_exe] : []),
    suite: 'vm',
    timeout: 300,
    is_parallel: false)
endif

# libcamerasrc 0.4.0 and 0.7.1 in a Debian 13 root (make-trixie-root.sh: debootstrap,
# cached in the VM cache; the plugin is built inside it) on nae-uvc-cam: two guest
# boots.  Needs root and debootstrap (scripts/deps vm); skips, naming them, without.
if is_variable('nae_gst_plugin')
  test('libcamera-uvc', find_program('bash'),
    args: [files('run-libcamera.sh'), meson.project_build_root()],
    env: {'NAE_BUILD_DIR': meson.project_build_root()},
    depends: [nae_gst_plugin, nae_sim_exe] +
             (is_variable('nae_uvc_cam_exe') ? [nae_uvc_cam_exe] : []),
    suite: 'vm',
    timeout: 1500,
    is_parallel: false)
endif
