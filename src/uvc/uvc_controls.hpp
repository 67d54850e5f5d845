// UVC class requests of the emulated webcam (nae-uvc-cam, issue 16): the three
// camera controls the element drives, the VideoControl request error code
// control, and the VideoStreaming PROBE/COMMIT negotiation.  Pure state
// machines: a request in, a reply (data or a stall) out.
//
// Requests and codes: UVC 1.5 class spec, section 4.1-4.3 and tables A-8 (request
// codes), A-9 (VideoControl selectors), A-12 (camera terminal), A-13 (processing
// unit), A-15 (VideoStreaming), 4.2.1.2 (request error codes).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "uvc/uvc_descriptors.hpp"

namespace nae::uvc {

enum Request : std::uint8_t {
  kSetCur = 0x01,
  kGetCur = 0x81,
  kGetMin = 0x82,
  kGetMax = 0x83,
  kGetRes = 0x84,
  kGetLen = 0x85,
  kGetInfo = 0x86,
  kGetDef = 0x87,
};
const char* request_name(std::uint8_t request);  // "SET_CUR", ...; "?" when unknown

enum class ErrorCode : std::uint8_t {
  kNone = 0,
  kNotReady = 1,
  kWrongState = 2,   // e.g. exposure time set while auto exposure is on
  kPower = 3,
  kOutOfRange = 4,
  kInvalidUnit = 5,
  kInvalidControl = 6,
  kInvalidRequest = 7,
  kInvalidValue = 8,  // within range but not accepted (an AE mode the camera lacks)
};

// Selectors.
constexpr std::uint8_t kVcRequestErrorCodeControl = 0x02;  // entity 0 of the VC interface
constexpr std::uint8_t kCtAeModeControl = 0x02;
constexpr std::uint8_t kCtExposureTimeAbsoluteControl = 0x04;
constexpr std::uint8_t kPuGainControl = 0x04;
constexpr std::uint8_t kVsProbeControl = 0x01;
constexpr std::uint8_t kVsCommitControl = 0x02;

// Auto-exposure modes (a bitmap, one bit set in GET_CUR/SET_CUR; GET_RES lists the
// supported ones).  uvcvideo shows manual as V4L2 menu entry 1, aperture priority as 3.
constexpr std::uint8_t kAeManual = 0x01;
constexpr std::uint8_t kAeAuto = 0x02;
constexpr std::uint8_t kAeShutterPriority = 0x04;
constexpr std::uint8_t kAeAperturePriority = 0x08;

// GET_INFO bits (UVC 1.5 table 4-3).
constexpr std::uint8_t kInfoGet = 0x01, kInfoSet = 0x02, kInfoDisabledByAuto = 0x04,
                       kInfoAutoUpdate = 0x08;

// A class request addressed to an interface: wIndex = entity << 8 | interface,
// wValue = selector << 8.  `data` holds the OUT data of SET_CUR.
struct ClassRequest {
  std::uint8_t request = 0;
  std::uint8_t interface = 0;
  std::uint8_t entity = 0;
  std::uint8_t selector = 0;
  std::uint16_t length = 0;  // wLength
  std::vector<std::uint8_t> data;
};

// `stall`: the device answers with a protocol STALL (the host then reads the error
// code control); otherwise `data` is the IN data (at most wLength bytes).
struct ClassReply {
  bool stall = false;
  std::vector<std::uint8_t> data;
};

// Ranges of the camera's controls in their UVC units: exposure time in 100 us
// steps (UVC 1.5 4.2.2.1.4), gain unitless (4.2.2.3.6; nae-uvc-cam maps a code to
// gain_db_per_code dB).
struct CameraControlConfig {
  std::int32_t exposure_min = 1;      // 100 us
  std::int32_t exposure_max = 333;    // 33.3 ms (30 fps)
  std::int32_t exposure_res = 1;
  std::int32_t exposure_def = 100;    // 10 ms
  std::int32_t gain_min = 0;
  std::int32_t gain_max = 240;
  std::int32_t gain_res = 1;
  std::int32_t gain_def = 0;
  std::uint8_t ae_modes = kAeManual | kAeAperturePriority;  // GET_RES bitmap
  std::uint8_t ae_mode_def = kAeAperturePriority;           // a webcam's default
  std::string validate() const;  // empty when usable
};

struct CameraControlValues {
  std::uint8_t ae_mode = kAeAperturePriority;
  std::int32_t exposure_100us = 100;
  std::int32_t gain_code = 0;
};

// The camera terminal's and processing unit's controls plus the request error
// code control (all requests on the VideoControl interface).
//
// SET_CUR semantics, as real webcams behave: a value outside [min, max] is clamped
// and rounded to the resolution; exposure time is refused (STALL, error
// kWrongState) unless the AE mode is manual or shutter priority; an AE mode that is
// not exactly one supported bit is refused (kInvalidValue); a wrong wLength is
// kInvalidRequest, an unknown selector kInvalidControl, an unknown entity
// kInvalidUnit.  Every request but GET_CUR of the error code control sets the
// error code (kNone on success).
class CameraControls {
 public:
  explicit CameraControls(const CameraControlConfig& config);

  ClassReply handle(const ClassRequest& request);

  const CameraControlConfig& config() const { return config_; }
  const CameraControlValues& values() const { return values_; }
  ErrorCode last_error() const { return error_; }
  // Exposure time may be set (manual or shutter priority).
  bool exposure_settable() const;

 private:
  struct Range {
    std::int32_t min, max, res, def;
    std::int32_t* cur;
    unsigned size;  // bytes
  };
  ClassReply fail(ErrorCode code);
  ClassReply handle_ae_mode(const ClassRequest& r);
  ClassReply handle_integer(const ClassRequest& r, const Range& range, std::uint8_t info);
  ClassReply handle_error_code(const ClassRequest& r);

  CameraControlConfig config_;
  CameraControlValues values_;
  ErrorCode error_ = ErrorCode::kNone;
};

// The 26-byte UVC 1.0 probe/commit structure (UVC 1.5 table 4-75, first 26 bytes).
struct ProbeCommit {
  std::uint16_t hint = 0;
  std::uint8_t format_index = 1;
  std::uint8_t frame_index = 1;
  std::uint32_t frame_interval_100ns = 0;
  std::uint16_t key_frame_rate = 0, p_frame_rate = 0, comp_quality = 0, comp_window_size = 0;
  std::uint16_t delay_ms = 0;
  std::uint32_t max_video_frame_size = 0;
  std::uint32_t max_payload_transfer_size = 0;

  static constexpr unsigned kSize = 26;
  std::vector<std::uint8_t> encode() const;
  static bool decode(const std::vector<std::uint8_t>& bytes, ProbeCommit* out);
};

// PROBE/COMMIT on the VideoStreaming interface.  The camera has one format, one
// frame and one interval, so every probe is answered with those; COMMIT starts a
// stream (generation() counts commits).
class StreamingControls {
 public:
  StreamingControls(const StreamFormat& format, std::uint32_t max_payload_bytes);

  ClassReply handle(const ClassRequest& request);

  const ProbeCommit& committed() const { return commit_; }
  bool is_committed() const { return generation_ > 0; }
  unsigned generation() const { return generation_; }

 private:
  ProbeCommit negotiated() const;
  StreamFormat format_;
  std::uint32_t max_payload_;
  ProbeCommit probe_;
  ProbeCommit commit_;
  unsigned generation_ = 0;
};

}  // namespace nae::uvc
