// UVC payloads of one video frame (UVC 1.5 section 2.4.3.3, payload header): each
// payload starts with a 2-byte header, bHeaderLength = 2 and bmHeaderInfo with bit 7
// (EOH) set, bit 0 the frame id (toggled from one frame to the next) and bit 1 the
// end of frame (set on the frame's last payload).  No PTS/SCR fields.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace nae::uvc {

constexpr std::uint8_t kHeaderFid = 0x01, kHeaderEof = 0x02, kHeaderEoh = 0x80;
constexpr std::size_t kPayloadHeaderBytes = 2;

class PayloadPacketizer {
 public:
  // Starts a frame (the previous one may be unfinished: it is dropped).  The first
  // frame has frame id 0, each later one the other id.
  void start_frame(std::vector<std::uint8_t> frame);
  // Bytes of the current frame not yet sent.
  std::size_t remaining() const { return frame_.size() - sent_; }
  bool frame_pending() const { return started_ && !eof_sent_; }
  // Next payload of at most max_bytes (> 2) bytes: header + up to max_bytes - 2 frame
  // bytes; EOF set on the one that ends the frame.  Empty when no frame is pending.
  std::vector<std::uint8_t> next_payload(std::size_t max_bytes);
  unsigned frames_started() const { return frames_; }

 private:
  std::vector<std::uint8_t> frame_;
  std::size_t sent_ = 0;
  bool started_ = false;
  bool eof_sent_ = false;
  std::uint8_t fid_ = 1;  // toggled to 0 by the first frame
  unsigned frames_ = 0;
};

// Parsed payload header; false when `payload` does not start with a valid one.
struct PayloadHeader {
  std::uint8_t length = 0;
  bool fid = false;
  bool eof = false;
};
bool parse_payload_header(const std::uint8_t* payload, std::size_t size, PayloadHeader* out);

}  // namespace nae::uvc
