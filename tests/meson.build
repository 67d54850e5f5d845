gtest_dep = dependency('gtest', main: true, required: true)
gmock_dep = dependency('gmock', required: false)

subdir('metric')
subdir('control')
subdir('sim')
subdir('uvc')
if gst_dep.found()
  subdir('gst')
endif
subdir('vm')
subdir('sanitizers')
