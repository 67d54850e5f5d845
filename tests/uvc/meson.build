# The emulated UVC webcam's pure pieces (issue 16); the tool itself is exercised
# by the uvcvideo VM test (tests/vm, suite vm).
uvc_test_exe = executable('test_uvc', 'test_uvc.cpp',
  dependencies: [nae_uvc_dep, gtest_dep])
test('uvc', uvc_test_exe, protocol: 'gtest', suite: 'uvc', timeout: 60)
