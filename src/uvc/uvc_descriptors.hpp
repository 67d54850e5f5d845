// USB and UVC 1.0 descriptors of the emulated webcam (nae-uvc-cam, issue 16).
//
// One configuration: an interface association (video) with a VideoControl
// interface (camera terminal -> processing unit -> output terminal) and a
// VideoStreaming interface with one uncompressed YUY2 format, one frame size,
// one frame interval and a bulk IN endpoint.  Layouts and codes follow the USB
// 2.0 spec (chapter 9.6) and the UVC 1.0/1.5 class spec (sections 3.5-3.10,
// appendix A); Linux's uvcvideo driver parses exactly these.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace nae::uvc {

// Entity and interface numbers used in class requests (wIndex = entity << 8 | interface).
constexpr std::uint8_t kControlInterface = 0;
constexpr std::uint8_t kStreamingInterface = 1;
constexpr std::uint8_t kCameraTerminalId = 1;
constexpr std::uint8_t kProcessingUnitId = 2;
constexpr std::uint8_t kOutputTerminalId = 3;
constexpr std::uint8_t kStreamingEndpoint = 0x81;  // bulk IN
constexpr std::uint16_t kBulkMaxPacket = 512;      // high speed
constexpr std::uint8_t kControlMaxPacket = 64;

// The stream the camera offers (one format, one frame, one interval).
struct StreamFormat {
  std::uint16_t width = 320;
  std::uint16_t height = 240;
  std::uint32_t frame_interval_100ns = 333333;  // 30 fps
  std::uint32_t frame_bytes() const { return 2u * width * height; }  // YUY2
  // Empty when usable, else what is wrong.
  std::string validate() const;
};

struct DeviceIdentity {
  std::uint16_t vendor_id = 0x1d6b;   // Linux Foundation
  std::uint16_t product_id = 0x0102;
  std::uint16_t device_bcd = 0x0100;
  std::string manufacturer = "noiseawareae";
  std::string product = "nae-uvc-cam";
};

// Device descriptor (18 bytes, USB 2.0 table 9-8): class EF/02/01 (IAD).
std::vector<std::uint8_t> device_descriptor(const DeviceIdentity& id);

// The whole configuration descriptor set (configuration, IAD, interfaces,
// class-specific descriptors, endpoint) with wTotalLength filled in.
std::vector<std::uint8_t> configuration_descriptor(const StreamFormat& format);

// String descriptor `index` (0: language list, en-US; 1 manufacturer; 2 product);
// empty for an index the device does not have.
std::vector<std::uint8_t> string_descriptor(const DeviceIdentity& id, unsigned index);

// One descriptor inside a descriptor set: offset, bLength, bDescriptorType and
// (class-specific ones) bDescriptorSubtype.
struct DescriptorEntry {
  std::size_t offset = 0;
  std::uint8_t length = 0;
  std::uint8_t type = 0;
  std::uint8_t subtype = 0;
};

// Splits a descriptor set at its bLength fields; false (with `error`) when a
// length is 0 or runs past the end.
bool split_descriptors(const std::vector<std::uint8_t>& set, std::vector<DescriptorEntry>* out,
                       std::string* error);

}  // namespace nae::uvc
