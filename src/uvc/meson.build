# The emulated UVC webcam's pure pieces (issue 16): descriptors, control and
# PROBE/COMMIT state machines, payloads, the ground-truth stamp and the
# simulator-backed sensor.  No USB I/O here: nae-uvc-cam (src/tools) adds usbredir.
nae_uvc_lib = static_library('nae_uvc',
  files('uvc_descriptors.cpp', 'uvc_controls.cpp', 'uvc_payload.cpp', 'uvc_stamp.cpp',
        'uvc_device.cpp', 'uvc_camera.cpp'),
  include_directories: nae_inc,
  dependencies: [nae_sim_dep],
  pic: true)
nae_uvc_dep = declare_dependency(link_with: nae_uvc_lib, include_directories: nae_inc,
  dependencies: [nae_sim_dep])
