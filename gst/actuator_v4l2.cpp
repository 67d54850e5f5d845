// v4l2src actuator: VIDIOC_QUERYCTRL to resolve, VIDIOC_S_EXT_CTRLS to set (so
// errors come back, unlike v4l2src's extra-controls), VIDIOC_G_EXT_CTRLS to
// read back what the driver really holds.
#include "actuator_v4l2.h"

#include <linux/videodev2.h>
#include <sys/ioctl.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <utility>
#include <vector>

namespace nae::gst {

namespace {

int xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

std::string hex_id(unsigned id) {
  char buf[16];
  g_snprintf(buf, sizeof buf, "0x%08x", id);
  return buf;
}

std::string describe(const V4l2Actuator::Control& c) {
  return (c.name.empty() ? std::string("control") : "'" + c.name + "'") + " (" + hex_id(c.id) + ")";
}

// VIDIOC_QUERYCTRL; false when the driver lacks the control or has it disabled.
bool query(int fd, unsigned id, v4l2_queryctrl* q) {
  std::memset(q, 0, sizeof *q);
  q->id = id;
  if (xioctl(fd, VIDIOC_QUERYCTRL, q) != 0) return false;
  // The driver may answer with the next control when `id` has flag bits; insist on the id.
  if (q->id != id) return false;
  return (q->flags & V4L2_CTRL_FLAG_DISABLED) == 0;
}

bool menu_has(int fd, unsigned id, unsigned index) {
  v4l2_querymenu m{};
  m.id = id;
  m.index = index;
  return xioctl(fd, VIDIOC_QUERYMENU, &m) == 0;
}

// One VIDIOC_S_EXT_CTRLS; on failure, which control failed and why.
bool set_controls(int fd, std::vector<v4l2_ext_control>& ctrls, std::string* error) {
  if (ctrls.empty()) return true;
  v4l2_ext_controls list{};
  list.which = V4L2_CTRL_WHICH_CUR_VAL;
  list.count = static_cast<__u32>(ctrls.size());
  list.controls = ctrls.data();
  if (xioctl(fd, VIDIOC_S_EXT_CTRLS, &list) == 0) return true;
  const int err = errno;
  if (error != nullptr) {
    std::string what;
    if (list.error_idx < ctrls.size())
      what = " (control " + hex_id(ctrls[list.error_idx].id) + " = " +
             std::to_string(ctrls[list.error_idx].value) + ")";
    *error = std::string("VIDIOC_S_EXT_CTRLS failed") + what + ": " + g_strerror(err);
  }
  return false;
}

bool get_controls(int fd, std::vector<v4l2_ext_control>& ctrls) {
  if (ctrls.empty()) return true;
  v4l2_ext_controls list{};
  list.which = V4L2_CTRL_WHICH_CUR_VAL;
  list.count = static_cast<__u32>(ctrls.size());
  list.controls = ctrls.data();
  return xioctl(fd, VIDIOC_G_EXT_CTRLS, &list) == 0;
}

v4l2_ext_control ext(unsigned id, long long value) {
  v4l2_ext_control c{};
  c.id = id;
  c.value = static_cast<__s32>(value);
  return c;
}

// Resolves the first usable integer control among `ids`.
bool resolve(int fd, const std::vector<unsigned>& ids, V4l2Actuator::Control* out,
             std::string* error) {
  for (unsigned id : ids) {
    v4l2_queryctrl q;
    if (!query(fd, id, &q)) continue;
    if (q.type != V4L2_CTRL_TYPE_INTEGER) {
      if (error) *error = "control " + hex_id(id) + " is not an integer control";
      continue;
    }
    out->id = id;
    out->minimum = q.minimum;
    out->maximum = q.maximum;
    out->step = q.step > 0 ? q.step : 1;
    out->name = reinterpret_cast<const char*>(q.name);
    return true;
  }
  return false;
}

long long clamp_to_step(const V4l2Actuator::Control& c, double code) {
  if (!std::isfinite(code)) code = static_cast<double>(c.minimum);
  double steps = std::round((code - static_cast<double>(c.minimum)) / static_cast<double>(c.step));
  long long v = c.minimum + static_cast<long long>(std::max(0.0, steps)) * c.step;
  return std::clamp(v, c.minimum, c.maximum);
}

}  // namespace

V4l2Actuator::V4l2Actuator(GstElement* source, const ActuatorConfig& config)
    : source_(GST_ELEMENT(gst_object_ref(source))), config_(config) {}

V4l2Actuator::~V4l2Actuator() { gst_object_unref(source_); }

int V4l2Actuator::fd() const {
  gint fd = -1;
  if (g_object_class_find_property(G_OBJECT_GET_CLASS(source_), "device-fd") != nullptr)
    g_object_get(source_, "device-fd", &fd, nullptr);
  return fd;
}

ActuatorStatus V4l2Actuator::prepare() {
  const int f = fd();
  if (f < 0) return ActuatorStatus::failure("v4l2src has no open device (device-fd is -1)");

  std::string errors;
  auto note = [&errors](const std::string& e) {
    if (!errors.empty()) errors += "; ";
    errors += e;
  };

  // Exposure: an override, else the absolute control (100 us units), else the driver-unit one.
  std::string type_error;
  std::vector<unsigned> exposure_ids =
      config_.exposure_control_id != 0
          ? std::vector<unsigned>{config_.exposure_control_id}
          : std::vector<unsigned>{V4L2_CID_EXPOSURE_ABSOLUTE, V4L2_CID_EXPOSURE};
  if (resolve(f, exposure_ids, &exposure_, &type_error)) {
    exposure_unit_us_ = exposure_.id == V4L2_CID_EXPOSURE_ABSOLUTE ? 100.0 : config_.exposure_unit_us;
  } else if (config_.exposure_control_id != 0) {
    note("exposure-control-id " + hex_id(config_.exposure_control_id) +
         (type_error.empty() ? std::string(": the device has no such control") : ": " + type_error));
  }
  type_error.clear();
  std::vector<unsigned> gain_ids = config_.gain_control_id != 0
                                       ? std::vector<unsigned>{config_.gain_control_id}
                                       : std::vector<unsigned>{V4L2_CID_GAIN, V4L2_CID_ANALOGUE_GAIN};
  if (!resolve(f, gain_ids, &gain_, &type_error) && config_.gain_control_id != 0) {
    note("gain-control-id " + hex_id(config_.gain_control_id) +
         (type_error.empty() ? std::string(": the device has no such control") : ": " + type_error));
  }
  if (!has_exposure() && !has_gain()) {
    if (errors.empty()) note("the device has neither an exposure nor a gain control");
    return ActuatorStatus::failure(errors);
  }

  // The driver's own loops off first, or it ignores (or fights) our values.
  std::vector<v4l2_ext_control> autos;
  v4l2_queryctrl q;
  if (has_exposure() && query(f, V4L2_CID_EXPOSURE_AUTO, &q)) {
    // Manual if offered, else shutter priority (manual exposure time, auto iris).
    if (menu_has(f, V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL))
      autos.push_back(ext(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL));
    else if (menu_has(f, V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_SHUTTER_PRIORITY))
      autos.push_back(ext(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_SHUTTER_PRIORITY));
  }
  if (has_gain() && query(f, V4L2_CID_AUTOGAIN, &q)) autos.push_back(ext(V4L2_CID_AUTOGAIN, 0));
  std::string error;
  // One at a time, so a driver refusing one still gets the other.
  for (auto& c : autos) {
    std::vector<v4l2_ext_control> one{c};
    if (!set_controls(f, one, &error)) note("switching the driver's auto mode off: " + error);
  }
  GST_INFO_OBJECT(source_, "v4l2 actuator: exposure %s [%lld..%lld step %lld] x %.3g us, gain %s "
                  "[%lld..%lld step %lld] x %.3g dB",
                  has_exposure() ? describe(exposure_).c_str() : "none", exposure_.minimum,
                  exposure_.maximum, exposure_.step, exposure_unit_us_,
                  has_gain() ? describe(gain_).c_str() : "none", gain_.minimum, gain_.maximum,
                  gain_.step, config_.gain_db_per_unit);
  return errors.empty() ? ActuatorStatus{} : ActuatorStatus::failure(errors);
}

double V4l2Actuator::exposure_us(long long code) const {
  return static_cast<double>(code) * exposure_unit_us_;
}
double V4l2Actuator::gain_db(long long code) const {
  return static_cast<double>(code - gain_.minimum) * config_.gain_db_per_unit;
}
long long V4l2Actuator::exposure_code(double us) const {
  return clamp_to_step(exposure_, exposure_unit_us_ > 0.0 ? us / exposure_unit_us_ : 0.0);
}
long long V4l2Actuator::gain_code(double db) const {
  const double per = config_.gain_db_per_unit;
  return clamp_to_step(gain_, static_cast<double>(gain_.minimum) + (per > 0.0 ? db / per : 0.0));
}

ControlLimits V4l2Actuator::range() const {
  ControlLimits r;
  if (has_exposure()) {
    r.exposure_min_us = exposure_us(exposure_.minimum);
    r.exposure_max_us = exposure_us(exposure_.maximum);
  }
  if (has_gain()) {
    r.gain_min_db = gain_db(gain_.minimum);
    r.gain_max_db = gain_db(gain_.maximum);
  }
  return r;
}

bool V4l2Actuator::read(ExposureGain* current) {
  const int f = fd();
  if (f < 0 || (!has_exposure() && !has_gain())) return false;
  std::vector<v4l2_ext_control> ctrls;
  if (has_exposure()) ctrls.push_back(ext(exposure_.id, 0));
  if (has_gain()) ctrls.push_back(ext(gain_.id, 0));
  if (!get_controls(f, ctrls)) return false;
  std::size_t i = 0;
  if (has_exposure()) current->exposure_us = exposure_us(ctrls[i++].value);
  if (has_gain()) current->gain_db = gain_db(ctrls[i].value);
  return true;
}

ActuatorStatus V4l2Actuator::apply(const ExposureGain& target, std::uint64_t /*command_id*/,
                                   ExposureGain* applied) {
  const int f = fd();
  if (f < 0) return ActuatorStatus::failure("v4l2src closed its device (device-fd is -1)", "closed");
  std::vector<v4l2_ext_control> ctrls;
  if (has_exposure()) ctrls.push_back(ext(exposure_.id, exposure_code(target.exposure_us)));
  if (has_gain()) ctrls.push_back(ext(gain_.id, gain_code(target.gain_db)));
  std::string error;
  bool ok = set_controls(f, ctrls, &error);
  if (!ok && ctrls.size() > 1) {
    // Let the control that works still work.
    for (auto& c : ctrls) {
      std::vector<v4l2_ext_control> one{c};
      set_controls(f, one, nullptr);
    }
  }
  const char* key = ok ? "get" : "set";
  *applied = target;
  if (!read(applied)) {
    if (ok) error = std::string("VIDIOC_G_EXT_CTRLS failed: ") + g_strerror(errno);
    ok = false;
  }
  return ok ? ActuatorStatus{} : ActuatorStatus::failure(error, key);
}

}  // namespace nae::gst
