# Pure C++ core: no GStreamer, no OpenCV.  Each subdir appends its sources.
nae_core_sources = []
subdir('image')
subdir('metric')
subdir('control')

nae_core_lib = static_library('nae_core', nae_core_sources,
  include_directories: nae_inc,
  pic: true)
nae_core_dep = declare_dependency(link_with: nae_core_lib, include_directories: nae_inc)

# Camera simulator: needs OpenCV only to read scene files.
nae_sim_sources = []
subdir('sim')
nae_sim_lib = static_library('nae_sim', nae_sim_sources,
  include_directories: nae_inc,
  cpp_args: have_opencv ? ['-DNAE_HAVE_OPENCV=1'] : [],
  dependencies: [opencv_dep],
  pic: true)
nae_sim_dep = declare_dependency(link_with: nae_sim_lib, include_directories: nae_inc,
  dependencies: [nae_core_dep, opencv_dep])

# Task-level check (issue 8): second view under a known homography + ORB matching.
if have_opencv_features
  nae_task_lib = static_library('nae_task', files('sim/two_view.cpp'),
    include_directories: nae_inc,
    dependencies: [opencv_features_dep],
    pic: true)
  nae_task_dep = declare_dependency(link_with: nae_task_lib, include_directories: nae_inc,
    dependencies: [nae_sim_dep, opencv_features_dep])
endif

# Emulated UVC webcam (issue 16).
subdir('uvc')

subdir('tools')
