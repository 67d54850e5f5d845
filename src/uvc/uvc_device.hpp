// The emulated webcam's control endpoint (nae-uvc-cam, issue 16): standard USB
// requests (descriptors, status, CLEAR_FEATURE(ENDPOINT_HALT) = stream off) and
// the UVC class requests, dispatched to CameraControls / StreamingControls.  No
// I/O: the usbredir glue in src/tools/nae_uvc_cam.cpp feeds it setup packets.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "uvc/uvc_controls.hpp"
#include "uvc/uvc_descriptors.hpp"

namespace nae::uvc {

// A control transfer as the host sent it (USB 2.0 table 9-2); `data` is the OUT data.
struct SetupPacket {
  std::uint8_t request_type = 0;
  std::uint8_t request = 0;
  std::uint16_t value = 0;
  std::uint16_t index = 0;
  std::uint16_t length = 0;
  std::vector<std::uint8_t> data;
};

struct ControlResult {
  bool stall = false;
  std::vector<std::uint8_t> data;  // IN data (at most wLength bytes)
  // The request and its outcome as one JSON object, for the camera's control log.
  std::string log_json;
  bool camera_control = false;  // a request on the camera terminal or processing unit
};

class UvcDevice {
 public:
  UvcDevice(const DeviceIdentity& identity, const StreamFormat& format,
            const CameraControlConfig& controls, std::uint32_t max_payload_bytes);

  ControlResult control(const SetupPacket& setup);

  // A COMMIT was accepted and no CLEAR_FEATURE(ENDPOINT_HALT) on the streaming
  // endpoint (nor a reset) came after it.
  bool streaming() const { return streaming_; }
  // Counts stream starts (a new COMMIT while streaming restarts the stream).
  unsigned stream_starts() const { return stream_starts_; }
  void reset();  // bus reset: stream off, controls kept (as a webcam keeps them)

  const CameraControls& camera() const { return camera_; }
  const StreamFormat& format() const { return format_; }
  std::uint32_t max_payload_bytes() const { return max_payload_; }

 private:
  ControlResult standard(const SetupPacket& s);
  ControlResult class_request(const SetupPacket& s);

  DeviceIdentity identity_;
  StreamFormat format_;
  std::uint32_t max_payload_;
  CameraControls camera_;
  StreamingControls stream_;
  bool streaming_ = false;
  unsigned stream_starts_ = 0;
};

// Name of a class request's control for logs ("ae_mode", "exposure_time_absolute",
// "gain", "error_code", "probe", "commit"); "unknown" otherwise.
const char* control_name(const ClassRequest& r);

}  // namespace nae::uvc
