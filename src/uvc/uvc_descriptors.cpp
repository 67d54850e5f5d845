// Descriptor builder of the emulated UVC webcam; byte layouts cited per block.
#include "uvc/uvc_descriptors.hpp"

#include <array>

namespace nae::uvc {

namespace {

using Bytes = std::vector<std::uint8_t>;

void put16(Bytes* b, unsigned v) {
  b->push_back(static_cast<std::uint8_t>(v & 0xff));
  b->push_back(static_cast<std::uint8_t>((v >> 8) & 0xff));
}

void put32(Bytes* b, std::uint32_t v) {
  put16(b, v & 0xffff);
  put16(b, v >> 16);
}

void set16(Bytes* b, std::size_t at, unsigned v) {
  (*b)[at] = static_cast<std::uint8_t>(v & 0xff);
  (*b)[at + 1] = static_cast<std::uint8_t>((v >> 8) & 0xff);
}

// USB 2.0 descriptor types; UVC class-specific types and subtypes (UVC 1.5 appendix A.4-A.6).
constexpr std::uint8_t kDevice = 1, kConfiguration = 2, kString = 3, kInterface = 4,
                       kEndpoint = 5, kInterfaceAssociation = 11, kCsInterface = 0x24;
constexpr std::uint8_t kVideoClass = 0x0e, kScVideoControl = 1, kScVideoStreaming = 2,
                       kScVideoInterfaceCollection = 3;
constexpr std::uint8_t kVcHeader = 1, kVcInputTerminal = 2, kVcOutputTerminal = 3,
                       kVcProcessingUnit = 5;
constexpr std::uint8_t kVsInputHeader = 1, kVsFormatUncompressed = 4, kVsFrameUncompressed = 5,
                       kVsColorFormat = 13;

void interface(Bytes* b, std::uint8_t number, std::uint8_t endpoints, std::uint8_t subclass) {
  // USB 2.0 table 9-12.
  const std::array<std::uint8_t, 9> d{9, kInterface, number, 0, endpoints, kVideoClass, subclass, 0, 0};
  b->insert(b->end(), d.begin(), d.end());
}

// VideoControl class-specific descriptors (UVC 1.0 tables 3-3, 3-6, 3-4, 3-8).
void video_control(Bytes* b) {
  const std::size_t header = b->size();
  const std::array<std::uint8_t, 13> h{13, kCsInterface, kVcHeader, 0x00, 0x01, 0, 0,
                                       0x00, 0x6c, 0xdc, 0x02,  // dwClockFrequency 48 MHz
                                       1, kStreamingInterface};
  b->insert(b->end(), h.begin(), h.end());
  // Camera terminal, bmControls (3 bytes): bit 1 auto-exposure mode, bit 3 exposure time (absolute).
  const std::array<std::uint8_t, 18> ct{18, kCsInterface, kVcInputTerminal, kCameraTerminalId,
                                        0x01, 0x02,  // wTerminalType ITT_CAMERA (0x0201)
                                        0, 0, 0, 0, 0, 0, 0, 0,  // assoc, iTerminal, focal lengths
                                        3, 0x0a, 0x00, 0x00};
  b->insert(b->end(), ct.begin(), ct.end());
  // Processing unit (UVC 1.0: no bmVideoStandards), bmControls (2 bytes): bit 9 gain.
  const std::array<std::uint8_t, 11> pu{11, kCsInterface, kVcProcessingUnit, kProcessingUnitId,
                                        kCameraTerminalId, 0, 0,  // wMaxMultiplier
                                        2, 0x00, 0x02, 0};
  b->insert(b->end(), pu.begin(), pu.end());
  // Output terminal: USB streaming (TT_STREAMING 0x0101), fed by the processing unit.
  const std::array<std::uint8_t, 9> ot{9, kCsInterface, kVcOutputTerminal, kOutputTerminalId,
                                       0x01, 0x01, 0, kProcessingUnitId, 0};
  b->insert(b->end(), ot.begin(), ot.end());
  set16(b, header + 5, static_cast<unsigned>(b->size() - header));
}

// VideoStreaming class-specific descriptors (UVC 1.0 table 3-13; payload spec "Uncompressed"
// tables 3-1, 3-2; table 3-18 colour matching).
void video_streaming(Bytes* b, const StreamFormat& f) {
  const std::size_t header = b->size();
  const std::array<std::uint8_t, 14> h{14, kCsInterface, kVsInputHeader, 1, 0, 0,
                                       kStreamingEndpoint, 0, kOutputTerminalId, 0, 0, 0, 1, 0};
  b->insert(b->end(), h.begin(), h.end());
  // YUY2 GUID 32595559-0000-0010-8000-00AA00389B71.
  const std::array<std::uint8_t, 27> fmt{27, kCsInterface, kVsFormatUncompressed, 1, 1,
                                         'Y', 'U', 'Y', '2', 0x00, 0x00, 0x10, 0x00,
                                         0x80, 0x00, 0x00, 0xaa, 0x00, 0x38, 0x9b, 0x71,
                                         16, 1, 0, 0, 0, 0};
  b->insert(b->end(), fmt.begin(), fmt.end());
  const std::uint32_t bits_per_s = static_cast<std::uint32_t>(
      8ull * f.frame_bytes() * 10000000ull / f.frame_interval_100ns);
  const std::array<std::uint8_t, 5> fr{30, kCsInterface, kVsFrameUncompressed, 1, 0};
  b->insert(b->end(), fr.begin(), fr.end());
  put16(b, f.width);
  put16(b, f.height);
  put32(b, bits_per_s);  // dwMinBitRate
  put32(b, bits_per_s);  // dwMaxBitRate
  put32(b, f.frame_bytes());
  put32(b, f.frame_interval_100ns);  // default
  b->push_back(1);                   // one discrete interval
  put32(b, f.frame_interval_100ns);
  // BT.709 primaries and transfer, SMPTE 170M (BT.601) matrix: uvcvideo's sRGB.
  const std::array<std::uint8_t, 6> color{6, kCsInterface, kVsColorFormat, 1, 1, 4};
  b->insert(b->end(), color.begin(), color.end());
  set16(b, header + 4, static_cast<unsigned>(b->size() - header));
}

}  // namespace

std::string StreamFormat::validate() const {
  if (width < 16 || height < 16 || width % 2 != 0) return "frame size must be even and >= 16x16";
  if (frame_interval_100ns < 10000 || frame_interval_100ns > 10000000)
    return "frame interval must be 1 ms .. 1 s";
  return {};
}

std::vector<std::uint8_t> device_descriptor(const DeviceIdentity& id) {
  Bytes b{18, kDevice, 0x00, 0x02, 0xef, 0x02, 0x01, kControlMaxPacket};
  put16(&b, id.vendor_id);
  put16(&b, id.product_id);
  put16(&b, id.device_bcd);
  b.insert(b.end(), {1, 2, 0, 1});  // iManufacturer, iProduct, no serial, one configuration
  return b;
}

std::vector<std::uint8_t> configuration_descriptor(const StreamFormat& format) {
  // USB 2.0 table 9-10: two interfaces, configuration 1, bus powered, 500 mA.
  Bytes b{9, kConfiguration, 0, 0, 2, 1, 0, 0x80, 250};
  // Interface association (USB ECN "IAD"): interfaces 0-1 are one video function.
  b.insert(b.end(), {8, kInterfaceAssociation, kControlInterface, 2, kVideoClass,
                     kScVideoInterfaceCollection, 0, 2});
  interface(&b, kControlInterface, 0, kScVideoControl);
  video_control(&b);
  interface(&b, kStreamingInterface, 1, kScVideoStreaming);
  video_streaming(&b, format);
  // Bulk IN endpoint, 512-byte packets (USB 2.0 table 9-13).
  b.insert(b.end(), {7, kEndpoint, kStreamingEndpoint, 0x02});
  put16(&b, kBulkMaxPacket);
  b.push_back(0);
  set16(&b, 2, static_cast<unsigned>(b.size()));
  return b;
}

std::vector<std::uint8_t> string_descriptor(const DeviceIdentity& id, unsigned index) {
  if (index == 0) return {4, kString, 0x09, 0x04};  // LANGID en-US
  const std::string* s = index == 1 ? &id.manufacturer : index == 2 ? &id.product : nullptr;
  if (s == nullptr) return {};
  Bytes b{static_cast<std::uint8_t>(2 + 2 * s->size()), kString};
  for (char c : *s) put16(&b, static_cast<unsigned char>(c));  // ASCII as UTF-16LE
  return b;
}

bool split_descriptors(const std::vector<std::uint8_t>& set, std::vector<DescriptorEntry>* out,
                       std::string* error) {
  out->clear();
  std::size_t at = 0;
  while (at < set.size()) {
    const std::uint8_t len = set[at];
    if (len < 2 || at + len > set.size()) {
      if (error) *error = "descriptor at offset " + std::to_string(at) + " has bLength " +
                          std::to_string(len) + " (" + std::to_string(set.size() - at) + " bytes left)";
      return false;
    }
    DescriptorEntry e;
    e.offset = at;
    e.length = len;
    e.type = set[at + 1];
    e.subtype = len > 2 ? set[at + 2] : 0;
    out->push_back(e);
    at += len;
  }
  return true;
}

}  // namespace nae::uvc
