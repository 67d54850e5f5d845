// UVC control and PROBE/COMMIT state machines of the emulated webcam.
#include "uvc/uvc_controls.hpp"

#include <algorithm>

namespace nae::uvc {

namespace {

std::vector<std::uint8_t> le(std::int64_t v, unsigned size) {
  std::vector<std::uint8_t> out(size);
  for (unsigned i = 0; i < size; ++i) out[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xff);
  return out;
}

// Unsigned little-endian field (exposure time, gain and the probe fields are unsigned in UVC).
std::int64_t read_le(const std::vector<std::uint8_t>& b, unsigned at, unsigned size) {
  std::uint64_t v = 0;
  for (unsigned i = 0; i < size; ++i) v |= static_cast<std::uint64_t>(b[at + i]) << (8 * i);
  return static_cast<std::int64_t>(v);
}

// At most wLength bytes of `data` (a short read is the host's choice).
ClassReply reply(std::vector<std::uint8_t> data, std::uint16_t length) {
  if (data.size() > length) data.resize(length);
  return ClassReply{false, std::move(data)};
}

bool single_bit(unsigned v) { return v != 0 && (v & (v - 1)) == 0; }

}  // namespace

const char* request_name(std::uint8_t request) {
  switch (request) {
    case kSetCur: return "SET_CUR";
    case kGetCur: return "GET_CUR";
    case kGetMin: return "GET_MIN";
    case kGetMax: return "GET_MAX";
    case kGetRes: return "GET_RES";
    case kGetLen: return "GET_LEN";
    case kGetInfo: return "GET_INFO";
    case kGetDef: return "GET_DEF";
    default: return "?";
  }
}

std::string CameraControlConfig::validate() const {
  auto bad = [](std::int32_t mn, std::int32_t mx, std::int32_t res, std::int32_t def) {
    return mn > mx || res <= 0 || def < mn || def > mx;
  };
  if (exposure_min < 1 || bad(exposure_min, exposure_max, exposure_res, exposure_def))
    return "exposure range must be 1 <= min <= default <= max with resolution > 0";
  if (gain_min < 0 || gain_max > 0xffff || bad(gain_min, gain_max, gain_res, gain_def))
    return "gain range must be 0 <= min <= default <= max <= 65535 with resolution > 0";
  if ((ae_modes & kAeManual) == 0) return "the AE modes must include manual";
  if (!single_bit(ae_mode_def) || (ae_mode_def & ae_modes) == 0)
    return "the default AE mode must be one supported mode";
  return {};
}

CameraControls::CameraControls(const CameraControlConfig& config) : config_(config) {
  values_.ae_mode = config.ae_mode_def;
  values_.exposure_100us = config.exposure_def;
  values_.gain_code = config.gain_def;
}

bool CameraControls::exposure_settable() const {
  return (values_.ae_mode & (kAeManual | kAeShutterPriority)) != 0;
}

ClassReply CameraControls::fail(ErrorCode code) {
  error_ = code;
  return ClassReply{true, {}};
}

ClassReply CameraControls::handle(const ClassRequest& r) {
  if (r.entity == 0) return handle_error_code(r);
  if (r.entity == kCameraTerminalId) {
    if (r.selector == kCtAeModeControl) return handle_ae_mode(r);
    if (r.selector == kCtExposureTimeAbsoluteControl) {
      Range range{config_.exposure_min, config_.exposure_max, config_.exposure_res,
                  config_.exposure_def, &values_.exposure_100us, 4};
      std::uint8_t info = kInfoGet | kInfoSet | kInfoAutoUpdate;
      if (!exposure_settable()) info |= kInfoDisabledByAuto;
      return handle_integer(r, range, info);
    }
    return fail(ErrorCode::kInvalidControl);
  }
  if (r.entity == kProcessingUnitId) {
    if (r.selector != kPuGainControl) return fail(ErrorCode::kInvalidControl);
    Range range{config_.gain_min, config_.gain_max, config_.gain_res, config_.gain_def,
                &values_.gain_code, 2};
    return handle_integer(r, range, kInfoGet | kInfoSet);
  }
  return fail(ErrorCode::kInvalidUnit);
}

ClassReply CameraControls::handle_error_code(const ClassRequest& r) {
  if (r.selector != kVcRequestErrorCodeControl) return fail(ErrorCode::kInvalidControl);
  // Reading the error code reports the previous request's and keeps it.
  if (r.request == kGetCur) return reply({static_cast<std::uint8_t>(error_)}, r.length);
  if (r.request == kGetInfo) {
    error_ = ErrorCode::kNone;
    return reply({kInfoGet}, r.length);
  }
  if (r.request == kGetLen) {
    error_ = ErrorCode::kNone;
    return reply(le(1, 2), r.length);
  }
  return fail(ErrorCode::kInvalidRequest);
}

ClassReply CameraControls::handle_ae_mode(const ClassRequest& r) {
  switch (r.request) {
    case kSetCur: {
      if (r.data.size() != 1 || r.length != 1) return fail(ErrorCode::kInvalidRequest);
      const std::uint8_t mode = r.data[0];
      if (!single_bit(mode) || (mode & config_.ae_modes) == 0) return fail(ErrorCode::kInvalidValue);
      values_.ae_mode = mode;
      error_ = ErrorCode::kNone;
      return ClassReply{};
    }
    case kGetCur: error_ = ErrorCode::kNone; return reply({values_.ae_mode}, r.length);
    case kGetDef: error_ = ErrorCode::kNone; return reply({config_.ae_mode_def}, r.length);
    case kGetRes: error_ = ErrorCode::kNone; return reply({config_.ae_modes}, r.length);
    case kGetInfo: error_ = ErrorCode::kNone; return reply({kInfoGet | kInfoSet}, r.length);
    case kGetLen: error_ = ErrorCode::kNone; return reply(le(1, 2), r.length);
    default: return fail(ErrorCode::kInvalidRequest);  // no MIN/MAX for a bitmap control
  }
}

ClassReply CameraControls::handle_integer(const ClassRequest& r, const Range& range,
                                          std::uint8_t info) {
  std::vector<std::uint8_t> data;
  switch (r.request) {
    case kSetCur: {
      if (r.length != range.size || r.data.size() != range.size)
        return fail(ErrorCode::kInvalidRequest);
      if ((info & kInfoDisabledByAuto) != 0) return fail(ErrorCode::kWrongState);
      const std::int64_t v = read_le(r.data, 0, range.size);
      std::int64_t c = std::clamp<std::int64_t>(v, range.min, range.max);
      c = range.min + (c - range.min) / range.res * range.res;
      *range.cur = static_cast<std::int32_t>(c);
      error_ = ErrorCode::kNone;
      return ClassReply{};
    }
    case kGetCur: data = le(*range.cur, range.size); break;
    case kGetMin: data = le(range.min, range.size); break;
    case kGetMax: data = le(range.max, range.size); break;
    case kGetRes: data = le(range.res, range.size); break;
    case kGetDef: data = le(range.def, range.size); break;
    case kGetLen: data = le(range.size, 2); break;
    case kGetInfo: data = {info}; break;
    default: return fail(ErrorCode::kInvalidRequest);
  }
  error_ = ErrorCode::kNone;
  return reply(std::move(data), r.length);
}

std::vector<std::uint8_t> ProbeCommit::encode() const {
  std::vector<std::uint8_t> b;
  auto put = [&b](std::int64_t v, unsigned size) {
    auto x = le(v, size);
    b.insert(b.end(), x.begin(), x.end());
  };
  put(hint, 2);
  put(format_index, 1);
  put(frame_index, 1);
  put(frame_interval_100ns, 4);
  put(key_frame_rate, 2);
  put(p_frame_rate, 2);
  put(comp_quality, 2);
  put(comp_window_size, 2);
  put(delay_ms, 2);
  put(max_video_frame_size, 4);
  put(max_payload_transfer_size, 4);
  return b;
}

bool ProbeCommit::decode(const std::vector<std::uint8_t>& b, ProbeCommit* out) {
  if (b.size() < kSize) return false;
  auto get = [&b](unsigned at, unsigned size) { return read_le(b, at, size); };
  out->hint = static_cast<std::uint16_t>(get(0, 2));
  out->format_index = static_cast<std::uint8_t>(get(2, 1));
  out->frame_index = static_cast<std::uint8_t>(get(3, 1));
  out->frame_interval_100ns = static_cast<std::uint32_t>(get(4, 4));
  out->key_frame_rate = static_cast<std::uint16_t>(get(8, 2));
  out->p_frame_rate = static_cast<std::uint16_t>(get(10, 2));
  out->comp_quality = static_cast<std::uint16_t>(get(12, 2));
  out->comp_window_size = static_cast<std::uint16_t>(get(14, 2));
  out->delay_ms = static_cast<std::uint16_t>(get(16, 2));
  out->max_video_frame_size = static_cast<std::uint32_t>(get(18, 4));
  out->max_payload_transfer_size = static_cast<std::uint32_t>(get(22, 4));
  return true;
}

StreamingControls::StreamingControls(const StreamFormat& format, std::uint32_t max_payload_bytes)
    : format_(format), max_payload_(max_payload_bytes) {
  probe_ = negotiated();
  commit_ = probe_;
}

ProbeCommit StreamingControls::negotiated() const {
  ProbeCommit p;
  p.format_index = 1;
  p.frame_index = 1;
  p.frame_interval_100ns = format_.frame_interval_100ns;
  p.max_video_frame_size = format_.frame_bytes();
  p.max_payload_transfer_size = max_payload_;
  return p;
}

ClassReply StreamingControls::handle(const ClassRequest& r) {
  if (r.entity != 0 || (r.selector != kVsProbeControl && r.selector != kVsCommitControl))
    return ClassReply{true, {}};
  const bool commit = r.selector == kVsCommitControl;
  switch (r.request) {
    case kSetCur: {
      ProbeCommit asked;
      if (r.length != ProbeCommit::kSize || !ProbeCommit::decode(r.data, &asked))
        return ClassReply{true, {}};
      // One format, frame and interval: whatever is asked, this is what the camera does.
      ProbeCommit p = negotiated();
      p.hint = asked.hint;
      if (commit) {
        commit_ = p;
        ++generation_;
      } else {
        probe_ = p;
      }
      return ClassReply{};
    }
    case kGetCur: return reply((commit ? commit_ : probe_).encode(), r.length);
    case kGetMin:
    case kGetMax:
    case kGetDef: return reply(negotiated().encode(), r.length);
    case kGetLen: return reply(le(ProbeCommit::kSize, 2), r.length);
    case kGetInfo: return reply({kInfoGet | kInfoSet}, r.length);
    default: return ClassReply{true, {}};
  }
}

}  // namespace nae::uvc
