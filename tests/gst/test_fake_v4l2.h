// User-space V4L2 device behind a file descriptor (see test_fake_v4l2.cpp).
#pragma once

#include <map>
#include <mutex>

namespace nae_test {

class FakeV4l2 {
 public:
  FakeV4l2() = default;
  FakeV4l2(const FakeV4l2&) = delete;
  FakeV4l2& operator=(const FakeV4l2&) = delete;
  ~FakeV4l2();

  // ioctl() on `fd` is answered by this device from now on.
  void attach(int fd);
  static FakeV4l2* lookup(int fd);
  int handle(unsigned long request, void* arg);

  // VIDIOC_S_EXT_CTRLS fails with `err` after `calls` successful calls (0: never).
  void fail_set_after(unsigned calls, int err);
  void fail_get(bool on, int err);
  // Every control vanishes (QUERYCTRL and EXT_CTRLS answer EINVAL).
  void remove_controls();

  int value(unsigned id);
  unsigned writes();     // exposure/gain values accepted
  unsigned set_calls();  // VIDIOC_S_EXT_CTRLS calls, failed ones included

 private:
  std::mutex lock_;
  int fd_ = -1;
  std::map<unsigned, int> values_;
  unsigned set_calls_ = 0, writes_ = 0, fail_set_after_ = 0;
  int fail_errno_ = 0;
  bool fail_get_ = false;
  bool controls_gone_ = false;
};

}  // namespace nae_test
