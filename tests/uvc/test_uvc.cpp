// The emulated UVC webcam's pure pieces (issue 16): descriptors, control answers,
// PROBE/COMMIT, payloads, the ground-truth stamp and the simulator-backed sensor.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <vector>

#include "uvc/uvc_camera.hpp"
#include "uvc/uvc_controls.hpp"
#include "uvc/uvc_descriptors.hpp"
#include "uvc/uvc_device.hpp"
#include "uvc/uvc_payload.hpp"
#include "uvc/uvc_stamp.hpp"

namespace nae::uvc {
namespace {

using Bytes = std::vector<std::uint8_t>;

unsigned u16(const Bytes& b, std::size_t at) { return b[at] | (b[at + 1] << 8); }
std::uint32_t u32(const Bytes& b, std::size_t at) { return u16(b, at) | (u16(b, at + 2) << 16); }
long long le(const Bytes& b) {
  long long v = 0;
  for (std::size_t i = 0; i < b.size(); ++i) v |= static_cast<long long>(b[i]) << (8 * i);
  return v;
}
Bytes le_bytes(long long v, unsigned n) {
  Bytes b(n);
  for (unsigned i = 0; i < n; ++i) b[i] = static_cast<std::uint8_t>(v >> (8 * i));
  return b;
}

// ---------------------------------------------------------------- descriptors

std::vector<DescriptorEntry> split(const Bytes& set) {
  std::vector<DescriptorEntry> e;
  std::string error;
  EXPECT_TRUE(split_descriptors(set, &e, &error)) << error;
  return e;
}

TEST(UvcDescriptors, DeviceDescriptorIsAnIadDevice) {
  const Bytes d = device_descriptor(DeviceIdentity{});
  ASSERT_EQ(d.size(), 18u);
  EXPECT_EQ(d[0], 18);
  EXPECT_EQ(d[1], 1);
  EXPECT_EQ(u16(d, 2), 0x0200u);  // USB 2.0
  EXPECT_EQ(d[4], 0xef);          // miscellaneous / common class / IAD
  EXPECT_EQ(d[5], 0x02);
  EXPECT_EQ(d[6], 0x01);
  EXPECT_EQ(d[7], kControlMaxPacket);
  EXPECT_EQ(u16(d, 8), 0x1d6bu);
  EXPECT_EQ(d[17], 1);  // one configuration
}

TEST(UvcDescriptors, ConfigurationLengthsAreConsistent) {
  const StreamFormat f;
  const Bytes c = configuration_descriptor(f);
  const auto e = split(c);
  EXPECT_EQ(u16(c, 2), c.size()) << "wTotalLength";
  // configuration, IAD, VC interface, VC header, CT, PU, OT, VS interface, input header,
  // format, frame, colour matching, endpoint
  ASSERT_EQ(e.size(), 13u);
  const std::vector<std::pair<int, int>> types = {
      {2, 0}, {11, 0}, {4, 0}, {0x24, 1}, {0x24, 2}, {0x24, 5}, {0x24, 3},
      {4, 0}, {0x24, 1}, {0x24, 4}, {0x24, 5}, {0x24, 13}, {5, 0}};
  for (std::size_t i = 0; i < e.size(); ++i) {
    EXPECT_EQ(e[i].type, types[i].first) << i;
    if (types[i].second != 0) {
      EXPECT_EQ(e[i].subtype, types[i].second) << i;
    }
  }
  // VC header: wTotalLength covers the header, CT, PU and OT.
  const std::size_t vc = e[3].offset;
  EXPECT_EQ(u16(c, vc + 5), e[3].length + e[4].length + e[5].length + e[6].length);
  EXPECT_EQ(u16(c, vc + 3), 0x0100u);  // UVC 1.0
  // VS input header: wTotalLength covers header, format, frame and colour matching.
  const std::size_t vs = e[8].offset;
  EXPECT_EQ(u16(c, vs + 4), e[8].length + e[9].length + e[10].length + e[11].length);
  EXPECT_EQ(c[vs + 6], kStreamingEndpoint);
  EXPECT_EQ(c[vs + 8], kOutputTerminalId);  // bTerminalLink
  // UVC 1.0 processing unit: bLength 9 + bControlSize (uvcvideo checks exactly this).
  EXPECT_EQ(e[5].length, 9 + c[e[5].offset + 7]);
  // Interfaces: bNumInterfaces, and the IAD spans both.
  EXPECT_EQ(c[4], 2);
  EXPECT_EQ(c[e[1].offset + 3], 2);
}

TEST(UvcDescriptors, AdvertisesTheThreeControls) {
  const Bytes c = configuration_descriptor(StreamFormat{});
  const auto e = split(c);
  const std::size_t ct = e[4].offset, pu = e[5].offset;
  EXPECT_EQ(c[ct + 3], kCameraTerminalId);
  EXPECT_EQ(u16(c, ct + 4), 0x0201u);  // ITT_CAMERA
  ASSERT_EQ(c[ct + 14], 3);            // bControlSize
  const std::uint32_t ct_controls = c[ct + 15] | (c[ct + 16] << 8) | (c[ct + 17] << 16);
  EXPECT_EQ(ct_controls, (1u << 1) | (1u << 3));  // AE mode, exposure time absolute
  EXPECT_EQ(c[pu + 3], kProcessingUnitId);
  EXPECT_EQ(c[pu + 4], kCameraTerminalId);  // bSourceID
  ASSERT_EQ(c[pu + 7], 2);
  EXPECT_EQ(u16(c, pu + 8), 1u << 9);  // gain
}

TEST(UvcDescriptors, FrameAndEndpointFollowTheFormat) {
  StreamFormat f;
  f.width = 640;
  f.height = 480;
  f.frame_interval_100ns = 666666;  // 15 fps
  const Bytes c = configuration_descriptor(f);
  const auto e = split(c);
  const std::size_t fmt = e[9].offset, fr = e[10].offset, ep = e[12].offset;
  EXPECT_EQ(c[fmt + 5], 'Y');
  EXPECT_EQ(c[fmt + 8], '2');
  EXPECT_EQ(c[fmt + 21], 16);  // bits per pixel
  EXPECT_EQ(u16(c, fr + 5), 640u);
  EXPECT_EQ(u16(c, fr + 7), 480u);
  EXPECT_EQ(u32(c, fr + 17), 640u * 480u * 2u);  // dwMaxVideoFrameBufferSize
  EXPECT_EQ(u32(c, fr + 21), 666666u);
  EXPECT_EQ(c[fr + 25], 1);
  EXPECT_EQ(u32(c, fr + 26), 666666u);
  EXPECT_EQ(c[ep + 2], kStreamingEndpoint);
  EXPECT_EQ(c[ep + 3], 0x02);  // bulk
  EXPECT_EQ(u16(c, ep + 4), kBulkMaxPacket);
}

TEST(UvcDescriptors, StringsAndBadSets) {
  const DeviceIdentity id;
  EXPECT_EQ(string_descriptor(id, 0), (Bytes{4, 3, 0x09, 0x04}));
  const Bytes p = string_descriptor(id, 2);
  ASSERT_EQ(p.size(), 2 + 2 * id.product.size());
  EXPECT_EQ(p[0], p.size());
  EXPECT_EQ(p[2], 'n');
  EXPECT_EQ(p[3], 0);
  EXPECT_TRUE(string_descriptor(id, 7).empty());
  std::vector<DescriptorEntry> e;
  std::string error;
  EXPECT_FALSE(split_descriptors(Bytes{9, 2, 0}, &e, &error));  // runs past the end
  EXPECT_NE(error.find("offset 0"), std::string::npos);
  EXPECT_FALSE(split_descriptors(Bytes{0, 2}, &e, &error));  // zero length
  StreamFormat bad;
  bad.width = 15;
  EXPECT_FALSE(bad.validate().empty());
}

// ---------------------------------------------------------------- controls

ClassRequest req(std::uint8_t request, std::uint8_t entity, std::uint8_t selector,
                 std::uint16_t length, Bytes data = {}) {
  ClassRequest r;
  r.request = request;
  r.interface = kControlInterface;
  r.entity = entity;
  r.selector = selector;
  r.length = length;
  r.data = std::move(data);
  return r;
}

ClassRequest exposure(std::uint8_t request, Bytes data = {}) {
  return req(request, kCameraTerminalId, kCtExposureTimeAbsoluteControl, 4, std::move(data));
}
ClassRequest gain(std::uint8_t request, Bytes data = {}) {
  return req(request, kProcessingUnitId, kPuGainControl, 2, std::move(data));
}
ClassRequest ae(std::uint8_t request, Bytes data = {}) {
  return req(request, kCameraTerminalId, kCtAeModeControl, 1, std::move(data));
}

std::uint8_t error_code(CameraControls& c) {
  const ClassReply r = c.handle(req(kGetCur, 0, kVcRequestErrorCodeControl, 1));
  EXPECT_FALSE(r.stall);
  return r.data.empty() ? 0xff : r.data[0];
}

TEST(UvcControls, RangesAnswerGetRequests) {
  CameraControlConfig cfg;
  CameraControls c(cfg);
  const std::map<std::uint8_t, long long> want_exposure = {
      {kGetMin, 1}, {kGetMax, 333}, {kGetRes, 1}, {kGetDef, 100}, {kGetCur, 100}, {kGetLen, 4}};
  for (auto [request, value] : want_exposure) {
    const ClassReply r = c.handle(exposure(request));
    ASSERT_FALSE(r.stall) << request_name(request);
    EXPECT_EQ(r.data.size(), request == kGetLen ? 2u : 4u) << request_name(request);
    EXPECT_EQ(le(r.data), value) << request_name(request);
  }
  const std::map<std::uint8_t, long long> want_gain = {
      {kGetMin, 0}, {kGetMax, 240}, {kGetRes, 1}, {kGetDef, 0}, {kGetCur, 0}, {kGetLen, 2}};
  for (auto [request, value] : want_gain) {
    const ClassReply r = c.handle(gain(request));
    ASSERT_FALSE(r.stall) << request_name(request);
    EXPECT_EQ(r.data.size(), 2u);
    EXPECT_EQ(le(r.data), value) << request_name(request);
  }
  EXPECT_EQ(c.handle(gain(kGetInfo)).data, (Bytes{kInfoGet | kInfoSet}));
  // AE mode: a bitmap with RES = supported modes, no MIN/MAX.
  EXPECT_EQ(c.handle(ae(kGetRes)).data, (Bytes{kAeManual | kAeAperturePriority}));
  EXPECT_EQ(c.handle(ae(kGetDef)).data, (Bytes{kAeAperturePriority}));
  EXPECT_EQ(c.handle(ae(kGetCur)).data, (Bytes{kAeAperturePriority}));
  EXPECT_TRUE(c.handle(ae(kGetMin)).stall);
  EXPECT_EQ(error_code(c), static_cast<std::uint8_t>(ErrorCode::kInvalidRequest));
  // A short read (wLength below the size) is the host's choice.
  ClassRequest short_read = exposure(kGetMax);
  short_read.length = 2;
  EXPECT_EQ(c.handle(short_read).data, (Bytes{0x4d, 0x01}));
}

TEST(UvcControls, ExposureStallsWithWrongStateUntilManual) {
  CameraControls c(CameraControlConfig{});
  ASSERT_FALSE(c.exposure_settable());
  EXPECT_EQ(c.handle(exposure(kGetInfo)).data[0] & kInfoDisabledByAuto, kInfoDisabledByAuto);
  EXPECT_TRUE(c.handle(exposure(kSetCur, le_bytes(50, 4))).stall);
  EXPECT_EQ(error_code(c), static_cast<std::uint8_t>(ErrorCode::kWrongState));
  EXPECT_EQ(error_code(c), static_cast<std::uint8_t>(ErrorCode::kWrongState)) << "reading keeps it";
  EXPECT_EQ(c.values().exposure_100us, 100);
  // Gain is independent of the AE mode.
  EXPECT_FALSE(c.handle(gain(kSetCur, le_bytes(30, 2))).stall);
  EXPECT_EQ(c.values().gain_code, 30);
  EXPECT_EQ(error_code(c), 0);
  // Manual: exposure is settable, and GET_INFO no longer says disabled.
  EXPECT_FALSE(c.handle(ae(kSetCur, {kAeManual})).stall);
  EXPECT_TRUE(c.exposure_settable());
  EXPECT_EQ(c.handle(exposure(kGetInfo)).data[0] & kInfoDisabledByAuto, 0);
  EXPECT_FALSE(c.handle(exposure(kSetCur, le_bytes(50, 4))).stall);
  EXPECT_EQ(le(c.handle(exposure(kGetCur)).data), 50);
  // Back to aperture priority: the exposure stays, but cannot be set.
  EXPECT_FALSE(c.handle(ae(kSetCur, {kAeAperturePriority})).stall);
  EXPECT_TRUE(c.handle(exposure(kSetCur, le_bytes(70, 4))).stall);
  EXPECT_EQ(c.values().exposure_100us, 50);
}

TEST(UvcControls, SetCurClampsAndRounds) {
  CameraControlConfig cfg;
  cfg.ae_mode_def = kAeManual;
  cfg.gain_min = 16;
  cfg.gain_max = 64;
  cfg.gain_res = 4;
  cfg.gain_def = 16;
  ASSERT_EQ(cfg.validate(), "");
  CameraControls c(cfg);
  c.handle(exposure(kSetCur, le_bytes(100000, 4)));
  EXPECT_EQ(c.values().exposure_100us, 333);
  c.handle(exposure(kSetCur, le_bytes(0, 4)));
  EXPECT_EQ(c.values().exposure_100us, 1);
  c.handle(gain(kSetCur, le_bytes(1000, 2)));
  EXPECT_EQ(c.values().gain_code, 64);
  c.handle(gain(kSetCur, le_bytes(3, 2)));
  EXPECT_EQ(c.values().gain_code, 16);
  c.handle(gain(kSetCur, le_bytes(23, 2)));
  EXPECT_EQ(c.values().gain_code, 20) << "rounded down to min + k * res";
  EXPECT_EQ(error_code(c), 0);
}

TEST(UvcControls, BadRequestsStallWithTheirCodes) {
  CameraControls c(CameraControlConfig{});
  EXPECT_TRUE(c.handle(ae(kSetCur, {kAeManual | kAeAperturePriority})).stall);  // two bits
  EXPECT_EQ(error_code(c), static_cast<std::uint8_t>(ErrorCode::kInvalidValue));
  EXPECT_TRUE(c.handle(ae(kSetCur, {kAeShutterPriority})).stall);  // not offered
  EXPECT_EQ(error_code(c), static_cast<std::uint8_t>(ErrorCode::kInvalidValue));
  EXPECT_EQ(c.values().ae_mode, kAeAperturePriority);
  ClassRequest wrong_length = gain(kSetCur, le_bytes(5, 4));
  wrong_length.length = 4;
  EXPECT_TRUE(c.handle(wrong_length).stall);
  EXPECT_EQ(error_code(c), static_cast<std::uint8_t>(ErrorCode::kInvalidRequest));
  EXPECT_TRUE(c.handle(req(kGetCur, kCameraTerminalId, 0x0b, 2)).stall);  // zoom: not there
  EXPECT_EQ(error_code(c), static_cast<std::uint8_t>(ErrorCode::kInvalidControl));
  EXPECT_TRUE(c.handle(req(kGetCur, 9, 1, 2)).stall);
  EXPECT_EQ(error_code(c), static_cast<std::uint8_t>(ErrorCode::kInvalidUnit));
  EXPECT_EQ(c.handle(req(kGetInfo, 0, kVcRequestErrorCodeControl, 1)).data, (Bytes{kInfoGet}));
}

TEST(UvcControls, ConfigValidation) {
  CameraControlConfig cfg;
  EXPECT_EQ(cfg.validate(), "");
  cfg.exposure_def = 400;
  EXPECT_FALSE(cfg.validate().empty());
  cfg = CameraControlConfig{};
  cfg.ae_modes = kAeAperturePriority;
  EXPECT_FALSE(cfg.validate().empty()) << "manual is needed";
  cfg = CameraControlConfig{};
  cfg.gain_res = 0;
  EXPECT_FALSE(cfg.validate().empty());
}

// ---------------------------------------------------------------- probe / commit

ClassRequest vs(std::uint8_t request, std::uint8_t selector, Bytes data = {}) {
  ClassRequest r;
  r.request = request;
  r.interface = kStreamingInterface;
  r.selector = selector;
  r.length = ProbeCommit::kSize;
  r.data = std::move(data);
  return r;
}

TEST(UvcStreaming, ProbeAnswersTheOnlyModeAndCommitStarts) {
  StreamFormat f;
  StreamingControls s(f, 16384);
  ProbeCommit asked;
  asked.hint = 1;
  asked.format_index = 3;
  asked.frame_index = 2;
  asked.frame_interval_100ns = 166666;
  ASSERT_FALSE(s.handle(vs(kSetCur, kVsProbeControl, asked.encode())).stall);
  ProbeCommit got;
  ASSERT_TRUE(ProbeCommit::decode(s.handle(vs(kGetCur, kVsProbeControl)).data, &got));
  EXPECT_EQ(got.hint, 1);
  EXPECT_EQ(got.format_index, 1);
  EXPECT_EQ(got.frame_index, 1);
  EXPECT_EQ(got.frame_interval_100ns, f.frame_interval_100ns);
  EXPECT_EQ(got.max_video_frame_size, f.frame_bytes());
  EXPECT_EQ(got.max_payload_transfer_size, 16384u);
  EXPECT_FALSE(s.is_committed());
  EXPECT_EQ(le(s.handle(vs(kGetLen, kVsProbeControl)).data), 26);
  ASSERT_FALSE(s.handle(vs(kSetCur, kVsCommitControl, got.encode())).stall);
  EXPECT_TRUE(s.is_committed());
  EXPECT_EQ(s.generation(), 1u);
  EXPECT_TRUE(s.handle(vs(kSetCur, kVsCommitControl, Bytes(10))).stall) << "short structure";
  EXPECT_EQ(s.generation(), 1u);
  EXPECT_EQ(s.handle(vs(kGetCur, kVsCommitControl)).data.size(), 26u);
}

// ---------------------------------------------------------------- device dispatch

TEST(UvcDevice, DescriptorsControlsAndStreamOnOff) {
  UvcDevice d(DeviceIdentity{}, StreamFormat{}, CameraControlConfig{}, 16384);
  SetupPacket get_config{0x80, 6, 0x0200, 0, 9, {}};
  ControlResult r = d.control(get_config);
  ASSERT_FALSE(r.stall);
  EXPECT_EQ(r.data.size(), 9u) << "truncated to wLength";
  get_config.length = 1000;
  EXPECT_EQ(d.control(get_config).data, configuration_descriptor(StreamFormat{}));
  EXPECT_TRUE(d.control(SetupPacket{0x80, 6, 0x0600, 0, 10, {}}).stall) << "no qualifier";
  // SET_CUR exposure while in aperture priority: a stall, logged with error 2.
  SetupPacket set_exposure{0x21, kSetCur, kCtExposureTimeAbsoluteControl << 8,
                           kCameraTerminalId << 8, 4, le_bytes(40, 4)};
  r = d.control(set_exposure);
  EXPECT_TRUE(r.stall);
  EXPECT_TRUE(r.camera_control);
  EXPECT_NE(r.log_json.find("\"control\":\"exposure_time_absolute\""), std::string::npos) << r.log_json;
  EXPECT_NE(r.log_json.find("\"error\":2"), std::string::npos) << r.log_json;
  // The error code control through the device.
  r = d.control(SetupPacket{0xa1, kGetCur, kVcRequestErrorCodeControl << 8, 0, 1, {}});
  EXPECT_EQ(r.data, (Bytes{2}));
  // COMMIT starts the stream, CLEAR_FEATURE(ENDPOINT_HALT) on 0x81 stops it.
  EXPECT_FALSE(d.streaming());
  d.control(SetupPacket{0x21, kSetCur, kVsCommitControl << 8, kStreamingInterface, 26,
                        ProbeCommit{}.encode()});
  EXPECT_TRUE(d.streaming());
  EXPECT_EQ(d.stream_starts(), 1u);
  d.control(SetupPacket{0x02, 1, 0, kStreamingEndpoint, 0, {}});
  EXPECT_FALSE(d.streaming());
  EXPECT_TRUE(d.control(SetupPacket{0x40, 1, 0, 0, 0, {}}).stall) << "vendor request";
}

// ---------------------------------------------------------------- payloads

TEST(UvcPayload, HeadersFidToggleAndEof) {
  PayloadPacketizer p;
  EXPECT_TRUE(p.next_payload(100).empty()) << "no frame yet";
  std::vector<Bytes> frames = {Bytes(250, 7), Bytes(98, 9)};
  bool last_fid = true;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    p.start_frame(frames[k]);
    Bytes joined;
    int payloads = 0;
    bool eof = false;
    while (p.frame_pending()) {
      const Bytes pay = p.next_payload(100);
      PayloadHeader h;
      ASSERT_TRUE(parse_payload_header(pay.data(), pay.size(), &h));
      EXPECT_EQ(h.length, 2);
      EXPECT_LE(pay.size(), 100u);
      if (payloads == 0) {
        EXPECT_NE(h.fid, last_fid) << "frame id toggles per frame";
      }
      last_fid = h.fid;
      EXPECT_FALSE(eof) << "nothing after EOF";
      eof = h.eof;
      joined.insert(joined.end(), pay.begin() + 2, pay.end());
      ++payloads;
    }
    EXPECT_TRUE(eof);
    EXPECT_EQ(joined, frames[k]);
    EXPECT_EQ(payloads, k == 0 ? 3 : 1);  // 98 + 98 + 54; 98
  }
  EXPECT_TRUE(last_fid) << "frame ids 0, then 1";
}

TEST(UvcPayload, FirstFrameHasIdZeroAndBadHeadersAreRefused) {
  PayloadPacketizer p;
  p.start_frame(Bytes(10, 1));
  const Bytes pay = p.next_payload(2);  // no room for data
  EXPECT_TRUE(pay.empty());
  const Bytes all = p.next_payload(64);
  ASSERT_EQ(all.size(), 12u);
  EXPECT_EQ(all[1], kHeaderEoh | kHeaderEof);  // frame id 0
  PayloadHeader h;
  const Bytes no_eoh = {2, 0x01};
  EXPECT_FALSE(parse_payload_header(no_eoh.data(), no_eoh.size(), &h));
  const Bytes too_long = {12, 0x80, 0};
  EXPECT_FALSE(parse_payload_header(too_long.data(), too_long.size(), &h));
  EXPECT_FALSE(parse_payload_header(nullptr, 0, &h));
}

// ---------------------------------------------------------------- stamp

TEST(UvcStamp, RoundTripsAndSurvivesNoise) {
  const int w = 320, h = 240;
  Bytes frame(static_cast<std::size_t>(w * h * 2), 128);
  const GroundTruth t{123456, 333, 240};
  ASSERT_TRUE(stamp_yuyv(t, frame.data(), w, h));
  // Mild noise on every luma sample (a scaler or an encoder would do worse; the
  // reader averages each block).
  for (std::size_t i = 0; i < frame.size(); i += 2) frame[i] = static_cast<std::uint8_t>(
      std::clamp(frame[i] + static_cast<int>((i * 2654435761u) % 61) - 30, 0, 255));
  GroundTruth back;
  ASSERT_TRUE(read_stamp_yuyv(frame.data(), w, h, &back));
  EXPECT_EQ(back.frame, t.frame);
  EXPECT_EQ(back.exposure_100us, t.exposure_100us);
  EXPECT_EQ(back.gain_code, t.gain_code);
}

TEST(UvcStamp, RefusesFramesWithoutAStampAndTooSmallFrames) {
  const int w = 320, h = 240;
  Bytes frame(static_cast<std::size_t>(w * h * 2), 16);
  GroundTruth back;
  EXPECT_FALSE(read_stamp_yuyv(frame.data(), w, h, &back)) << "all black: no magic";
  ASSERT_TRUE(stamp_yuyv(GroundTruth{7, 10, 20}, frame.data(), w, h));
  // Flip one bit of the gain field: the check catches it.
  const int block = w / kStampBits;
  const int bit = 48 + 15;  // gain LSB (0 -> 1 since 20 is even)
  for (int y = h - kStampRows; y < h; ++y)
    for (int x = bit * block; x < (bit + 1) * block; ++x) frame[static_cast<std::size_t>((y * w + x) * 2)] = 235;
  EXPECT_FALSE(read_stamp_yuyv(frame.data(), w, h, &back));
  EXPECT_FALSE(stamp_yuyv(GroundTruth{}, frame.data(), kStampMinWidth - 2, h));
  EXPECT_FALSE(stamp_yuyv(GroundTruth{}, frame.data(), w, kStampRows));
}

TEST(UvcStamp, LimitedRangeLuma) {
  const Bytes gray = {0, 128, 255, 1};
  Bytes yuyv(8);
  gray_to_limited_yuyv(gray.data(), 4, 1, yuyv.data());
  EXPECT_EQ(yuyv, (Bytes{16, 128, 126, 128, 235, 128, 17, 128}));
}

// ---------------------------------------------------------------- camera

UvcCamera small_camera(unsigned delay) {
  UvcCameraParams p;
  p.format.width = 160;
  p.format.height = 48;
  p.delay_frames = delay;
  EXPECT_EQ(p.validate(), "");
  int w = 0, h = 0;
  UvcCamera::scene_size(p.format, &w, &h);
  EXPECT_EQ(h, 40);
  sim::ProceduralSceneParams sp;
  sp.width = w;
  sp.height = h;
  return UvcCamera(sim::make_procedural_scene(sp), p);
}

TEST(UvcCamera, SettingsReachThePictureAfterTheDelayAndAreStamped) {
  UvcCamera cam = small_camera(2);
  UvcFrame f0 = cam.render(0);
  EXPECT_EQ(f0.truth.frame, 0u);
  EXPECT_EQ(f0.truth.exposure_100us, 100);  // default
  CameraControlValues v;
  v.ae_mode = kAeManual;
  v.exposure_100us = 20;
  v.gain_code = 60;
  cam.set_controls(v);  // while frame 0 is out: in the picture from frame 2
  UvcFrame f1 = cam.render(1);
  UvcFrame f2 = cam.render(2);
  EXPECT_EQ(f1.truth.exposure_100us, 100);
  EXPECT_EQ(f2.truth.exposure_100us, 20);
  EXPECT_EQ(f2.truth.gain_code, 60);
  EXPECT_LT(f2.mean_luma, f1.mean_luma) << "2 ms x 6 dB is darker than 10 ms x 0 dB";
  GroundTruth read;
  ASSERT_TRUE(read_stamp_yuyv(f2.yuyv.data(), 160, 48, &read));
  EXPECT_EQ(read.frame, 2u);
  EXPECT_EQ(read.exposure_100us, 20);
  EXPECT_EQ(read.gain_code, 60);
  // Limited range: no luma outside 16..235 anywhere.
  for (std::size_t i = 0; i < f2.yuyv.size(); i += 2) {
    ASSERT_GE(f2.yuyv[i], 16);
    ASSERT_LE(f2.yuyv[i], 235);
  }
}

TEST(UvcCamera, FramesNotFetchedPassAndCountInTheDelay) {
  UvcCamera cam = small_camera(3);
  cam.render(0);
  CameraControlValues v;
  v.ae_mode = kAeManual;
  v.exposure_100us = 30;
  cam.set_controls(v);
  UvcFrame f = cam.render(5);  // frames 1..4 were never fetched
  EXPECT_EQ(f.truth.frame, 5u);
  EXPECT_EQ(f.truth.exposure_100us, 30);
  EXPECT_EQ(cam.next_index(), 6u);
  UvcFrame again = cam.render(2);  // an index already passed: the next frame
  EXPECT_EQ(again.truth.frame, 6u);
}

}  // namespace
}  // namespace nae::uvc
