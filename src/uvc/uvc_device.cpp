// Standard and class request dispatch of the emulated webcam.
#include "uvc/uvc_device.hpp"

#include <cstdio>

namespace nae::uvc {

namespace {

// USB 2.0 table 9-4 request codes, table 9-5 descriptor types.
constexpr std::uint8_t kGetStatus = 0, kClearFeature = 1, kSetFeature = 3, kGetDescriptor = 6,
                       kGetConfiguration = 8, kSetConfiguration = 9, kGetInterface = 10,
                       kSetInterface = 11;
constexpr std::uint8_t kTypeMask = 0x60, kTypeStandard = 0x00, kTypeClass = 0x20;
constexpr std::uint8_t kRecipientMask = 0x1f, kRecipientInterface = 1, kRecipientEndpoint = 2;

long long le_value(const std::vector<std::uint8_t>& b) {
  if (b.empty() || b.size() > 4) return -1;
  unsigned long long v = 0;
  for (std::size_t i = 0; i < b.size(); ++i) v |= static_cast<unsigned long long>(b[i]) << (8 * i);
  return static_cast<long long>(v);
}

std::string json_setup(const SetupPacket& s) {
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "\"bmRequestType\":%u,\"bRequest\":%u,\"wValue\":%u,\"wIndex\":%u,\"wLength\":%u",
                s.request_type, s.request, s.value, s.index, s.length);
  return buf;
}

ControlResult stall(const SetupPacket& s, const char* what) {
  ControlResult r;
  r.stall = true;
  r.log_json = "{\"standard\":\"" + std::string(what) + "\"," + json_setup(s) + ",\"status\":\"stall\"}";
  return r;
}

ControlResult ok(const SetupPacket& s, const char* what, std::vector<std::uint8_t> data = {}) {
  ControlResult r;
  if (data.size() > s.length) data.resize(s.length);
  r.data = std::move(data);
  r.log_json = "{\"standard\":\"" + std::string(what) + "\"," + json_setup(s) + ",\"status\":\"ok\"}";
  return r;
}

}  // namespace

const char* control_name(const ClassRequest& r) {
  if (r.interface == kStreamingInterface && r.entity == 0) {
    if (r.selector == kVsProbeControl) return "probe";
    if (r.selector == kVsCommitControl) return "commit";
  }
  if (r.interface == kControlInterface) {
    if (r.entity == 0 && r.selector == kVcRequestErrorCodeControl) return "error_code";
    if (r.entity == kCameraTerminalId && r.selector == kCtAeModeControl) return "ae_mode";
    if (r.entity == kCameraTerminalId && r.selector == kCtExposureTimeAbsoluteControl)
      return "exposure_time_absolute";
    if (r.entity == kProcessingUnitId && r.selector == kPuGainControl) return "gain";
  }
  return "unknown";
}

UvcDevice::UvcDevice(const DeviceIdentity& identity, const StreamFormat& format,
                     const CameraControlConfig& controls, std::uint32_t max_payload_bytes)
    : identity_(identity),
      format_(format),
      max_payload_(max_payload_bytes),
      camera_(controls),
      stream_(format, max_payload_bytes) {}

void UvcDevice::reset() { streaming_ = false; }

ControlResult UvcDevice::control(const SetupPacket& s) {
  switch (s.request_type & kTypeMask) {
    case kTypeStandard: return standard(s);
    case kTypeClass: return class_request(s);
    default: return stall(s, "vendor");
  }
}

ControlResult UvcDevice::standard(const SetupPacket& s) {
  const std::uint8_t recipient = s.request_type & kRecipientMask;
  switch (s.request) {
    case kGetDescriptor: {
      const unsigned type = s.value >> 8, index = s.value & 0xff;
      std::vector<std::uint8_t> d;
      if (type == 1) d = device_descriptor(identity_);
      else if (type == 2 && index == 0) d = configuration_descriptor(format_);
      else if (type == 3) d = string_descriptor(identity_, index);
      if (d.empty()) return stall(s, "GET_DESCRIPTOR");  // e.g. device qualifier: full speed only
      return ok(s, "GET_DESCRIPTOR", std::move(d));
    }
    case kGetStatus: return ok(s, "GET_STATUS", {0, 0});
    case kClearFeature:
      if (recipient == kRecipientEndpoint && (s.index & 0xff) == kStreamingEndpoint && s.value == 0) {
        streaming_ = false;  // what uvcvideo sends to stop a bulk stream
        return ok(s, "CLEAR_FEATURE(ENDPOINT_HALT) stream off");
      }
      return ok(s, "CLEAR_FEATURE");
    case kSetFeature: return ok(s, "SET_FEATURE");
    case kGetConfiguration: return ok(s, "GET_CONFIGURATION", {1});
    case kSetConfiguration: return ok(s, "SET_CONFIGURATION");
    case kGetInterface: return ok(s, "GET_INTERFACE", {0});
    case kSetInterface: return ok(s, "SET_INTERFACE");
    default: return stall(s, "unknown");
  }
}

ControlResult UvcDevice::class_request(const SetupPacket& s) {
  if ((s.request_type & kRecipientMask) != kRecipientInterface) return stall(s, "class, not interface");
  ClassRequest r;
  r.request = s.request;
  r.interface = static_cast<std::uint8_t>(s.index & 0xff);
  r.entity = static_cast<std::uint8_t>(s.index >> 8);
  r.selector = static_cast<std::uint8_t>(s.value >> 8);
  r.length = s.length;
  r.data = s.data;
  ClassReply reply;
  ControlResult out;
  if (r.interface == kControlInterface) {
    reply = camera_.handle(r);
    out.camera_control = r.entity == kCameraTerminalId || r.entity == kProcessingUnitId;
  } else if (r.interface == kStreamingInterface) {
    const unsigned before = stream_.generation();
    reply = stream_.handle(r);
    if (stream_.generation() != before) {
      streaming_ = true;
      ++stream_starts_;
    }
  } else {
    reply.stall = true;
  }
  out.stall = reply.stall;
  out.data = reply.data;
  const long long value = le_value(r.request == kSetCur ? r.data : reply.data);
  char buf[256];
  std::snprintf(buf, sizeof buf, "{\"request\":\"%s\",\"control\":\"%s\",\"value\":%lld,\"status\":\"%s\"",
                request_name(r.request), control_name(r), value, reply.stall ? "stall" : "ok");
  out.log_json = buf;
  if (reply.stall && r.interface == kControlInterface)
    out.log_json += ",\"error\":" + std::to_string(static_cast<int>(camera_.last_error()));
  out.log_json += "}";
  return out;
}

}  // namespace nae::uvc
