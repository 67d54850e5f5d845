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
opencv_incdir = '/usr/include/opencv4'
opencv_dep = declare_dependency(
  include_directories: include_directories(opencv_incdir, is_system: true),
  dependencies: [
    cpp.find_library('opencv_core'),
    cpp.find_library('opencv_imgproc'),
    cpp.find_library('opencv_imgcodecs'),
  ])
opencv_features_dep = declare_dependency(
  dependencies: [
    opencv_dep,
    # ORB + brute-force matching and the LMedS homography of nae-task-eval (issue 8).
    cpp.find_library('opencv_features2d'),
    cpp.find_library('opencv_calib3d'),
  ])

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
