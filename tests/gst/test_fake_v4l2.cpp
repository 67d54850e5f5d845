// A V4L2 device in user space for the bad-actuation tests: this executable
// defines ioctl() (exported with export_dynamic), so the plugin's
// V4l2Actuator, which calls ioctl() on a source's `device-fd`, talks to it.
// Only descriptors registered here are faked; every other ioctl goes to the
// kernel.  The device has EXPOSURE_ABSOLUTE (1..5000 x 100 us), GAIN
// (0..240), EXPOSURE_AUTO (menu, manual offered) and AUTOGAIN, and can be
// told to fail VIDIOC_S_EXT_CTRLS / VIDIOC_G_EXT_CTRLS after some calls.
//
// No <sys/ioctl.h> here: glibc declares ioctl() noexcept, this definition
// must not clash with that declaration.
#include "test_fake_v4l2.h"

#include <linux/videodev2.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstdarg>
#include <cstring>
#include <map>
#include <mutex>

namespace nae_test {

namespace {

std::mutex& table_lock() {
  static std::mutex m;
  return m;
}
std::map<int, FakeV4l2*>& table() {
  static std::map<int, FakeV4l2*> t;
  return t;
}

struct Ctrl {
  unsigned id;
  const char* name;
  __u32 type;
  __s32 minimum, maximum, step, def;
};
constexpr Ctrl kCtrls[] = {
    {V4L2_CID_EXPOSURE_ABSOLUTE, "Exposure Time, Absolute", V4L2_CTRL_TYPE_INTEGER, 1, 5000, 1, 100},
    {V4L2_CID_GAIN, "Gain", V4L2_CTRL_TYPE_INTEGER, 0, 240, 1, 0},
    {V4L2_CID_EXPOSURE_AUTO, "Auto Exposure", V4L2_CTRL_TYPE_MENU, 0, 3, 1, 3},
    {V4L2_CID_AUTOGAIN, "Gain, Automatic", V4L2_CTRL_TYPE_BOOLEAN, 0, 1, 1, 1},
};

const Ctrl* find_ctrl(unsigned id) {
  for (const Ctrl& c : kCtrls)
    if (c.id == id) return &c;
  return nullptr;
}

}  // namespace

void FakeV4l2::attach(int fd) {
  std::lock_guard<std::mutex> g(table_lock());
  table()[fd] = this;
  fd_ = fd;
}

FakeV4l2::~FakeV4l2() {
  std::lock_guard<std::mutex> g(table_lock());
  if (fd_ >= 0) table().erase(fd_);
}

FakeV4l2* FakeV4l2::lookup(int fd) {
  std::lock_guard<std::mutex> g(table_lock());
  auto it = table().find(fd);
  return it == table().end() ? nullptr : it->second;
}

int FakeV4l2::handle(unsigned long request, void* arg) {
  std::lock_guard<std::mutex> g(lock_);
  if (request == VIDIOC_QUERYCTRL) {
    auto* q = static_cast<v4l2_queryctrl*>(arg);
    const Ctrl* c = find_ctrl(q->id);
    if (c == nullptr || (controls_gone_ && c->id != V4L2_CID_EXPOSURE_AUTO)) {
      errno = EINVAL;
      return -1;
    }
    std::memset(q, 0, sizeof *q);
    q->id = c->id;
    q->type = c->type;
    std::strncpy(reinterpret_cast<char*>(q->name), c->name, sizeof q->name - 1);
    q->minimum = c->minimum;
    q->maximum = c->maximum;
    q->step = static_cast<__u32>(c->step);
    q->default_value = c->def;
    return 0;
  }
  if (request == VIDIOC_QUERYMENU) {
    auto* m = static_cast<v4l2_querymenu*>(arg);
    // Manual (1) and aperture priority (3), like most UVC webcams.
    if (m->id == V4L2_CID_EXPOSURE_AUTO && (m->index == V4L2_EXPOSURE_MANUAL || m->index == 3))
      return 0;
    errno = EINVAL;
    return -1;
  }
  if (request == VIDIOC_S_EXT_CTRLS || request == VIDIOC_G_EXT_CTRLS) {
    auto* list = static_cast<v4l2_ext_controls*>(arg);
    const bool set = request == VIDIOC_S_EXT_CTRLS;
    if (set) ++set_calls_;
    if ((set && fail_set_after_ != 0 && set_calls_ > fail_set_after_) ||
        (!set && fail_get_)) {
      list->error_idx = list->count;  // failed before looking at any control
      errno = fail_errno_;
      return -1;
    }
    for (__u32 i = 0; i < list->count; ++i) {
      v4l2_ext_control& c = list->controls[i];
      const Ctrl* d = find_ctrl(c.id);
      if (d == nullptr || controls_gone_) {
        list->error_idx = i;
        errno = EINVAL;
        return -1;
      }
      if (set && (c.value < d->minimum || c.value > d->maximum)) {
        list->error_idx = i;
        errno = ERANGE;
        return -1;
      }
    }
    for (__u32 i = 0; i < list->count; ++i) {
      v4l2_ext_control& c = list->controls[i];
      if (set) {
        values_[c.id] = c.value;
        if (c.id == V4L2_CID_EXPOSURE_ABSOLUTE || c.id == V4L2_CID_GAIN) ++writes_;
      } else {
        auto it = values_.find(c.id);
        c.value = it != values_.end() ? it->second : find_ctrl(c.id)->def;
      }
    }
    return 0;
  }
  errno = ENOTTY;
  return -1;
}

void FakeV4l2::fail_set_after(unsigned calls, int err) {
  std::lock_guard<std::mutex> g(lock_);
  fail_set_after_ = calls;
  fail_errno_ = err;
}

void FakeV4l2::fail_get(bool on, int err) {
  std::lock_guard<std::mutex> g(lock_);
  fail_get_ = on;
  fail_errno_ = err;
}

void FakeV4l2::remove_controls() {
  std::lock_guard<std::mutex> g(lock_);
  controls_gone_ = true;
}

int FakeV4l2::value(unsigned id) {
  std::lock_guard<std::mutex> g(lock_);
  auto it = values_.find(id);
  return it != values_.end() ? it->second : (find_ctrl(id) ? find_ctrl(id)->def : 0);
}

unsigned FakeV4l2::writes() {
  std::lock_guard<std::mutex> g(lock_);
  return writes_;
}

unsigned FakeV4l2::set_calls() {
  std::lock_guard<std::mutex> g(lock_);
  return set_calls_;
}

}  // namespace nae_test

extern "C" int ioctl(int fd, unsigned long request, ...) {
  va_list ap;
  va_start(ap, request);
  void* arg = va_arg(ap, void*);
  va_end(ap);
  if (nae_test::FakeV4l2* dev = nae_test::FakeV4l2::lookup(fd)) return dev->handle(request, arg);
  return static_cast<int>(syscall(SYS_ioctl, fd, request, arg));
}
