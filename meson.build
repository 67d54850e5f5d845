project('noiseawareae', 'cpp',
  version: '0.1.0',
  license: 'LGPL-2.1-or-later',
  meson_version: '>= 1.0.0',
  default_options: [
    'cpp_std=c++17',
    'warning_level=3',
    'buildtype=debugoptimized',
  ])

cpp = meson.get_compiler('cpp')
nae_inc = include_directories('src')

# Debian's split libopencv-*-dev packages ship no opencv4.pc, so find the
# libraries directly; the meta package (which has the .pc) is 1.4 GB.
# -Dopencv=disabled (the aarch64 cross tree, scripts/test-arm): the core, the
# simulator with procedural scenes only, and the suites that need no scene file.
opencv_opt = get_option('opencv')
opencv_incdir = '/usr/include/opencv4'
# ORB + brute-force matching and the LMedS homography of nae-task-eval (issue 8)
# need the last two.
opencv_feature_names = ['opencv_features2d', 'opencv_calib3d']
opencv_libs = []
opencv_feature_libs = []
have_opencv = true
have_opencv_features = true
foreach name : ['opencv_core', 'opencv_imgproc', 'opencv_imgcodecs'] + opencv_feature_names
  lib = cpp.find_library(name, required: opencv_opt)  # disabled: not searched
  feature = opencv_feature_names.contains(name)
  if feature
    opencv_feature_libs += lib
  else
    opencv_libs += lib
    have_opencv = have_opencv and lib.found()
  endif
  have_opencv_features = have_opencv_features and lib.found()
endforeach
opencv_dep = have_opencv ? declare_dependency(
  include_directories: include_directories(opencv_incdir, is_system: true),
  dependencies: opencv_libs) : declare_dependency()
opencv_features_dep = declare_dependency(dependencies: [opencv_dep] + opencv_feature_libs)

thread_dep = dependency('threads')

# libFuzzer (tests/fuzz): coverage instrumentation in every object, so the core
# library is instrumented too; the fuzz targets link -fsanitize=fuzzer.
if get_option('fuzzing')
  if cpp.get_id() != 'clang'
    error('-Dfuzzing=true needs clang: CXX=clang++ meson setup ...')
  endif
  add_project_arguments('-fsanitize=fuzzer-no-link', '-fno-sanitize-recover=all', language: 'cpp')
  add_project_link_arguments('-fsanitize=fuzzer-no-link', language: 'cpp')
endif

subdir('src')

gst_dep = dependency('gstreamer-1.0', version: '>= 1.20', required: get_option('gst'))
if gst_dep.found()
  subdir('gst')
endif

if get_option('tests')
  subdir('tests')
endif

if get_option('fuzzing')
  subdir('tests/fuzz')
endif
