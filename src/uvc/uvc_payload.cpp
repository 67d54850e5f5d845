// UVC payload packetizer.
#include "uvc/uvc_payload.hpp"

#include <algorithm>

namespace nae::uvc {

void PayloadPacketizer::start_frame(std::vector<std::uint8_t> frame) {
  frame_ = std::move(frame);
  sent_ = 0;
  started_ = true;
  eof_sent_ = false;
  fid_ ^= 1;
  ++frames_;
}

std::vector<std::uint8_t> PayloadPacketizer::next_payload(std::size_t max_bytes) {
  if (!frame_pending() || max_bytes <= kPayloadHeaderBytes) return {};
  const std::size_t n = std::min(max_bytes - kPayloadHeaderBytes, remaining());
  const bool eof = sent_ + n == frame_.size();
  std::vector<std::uint8_t> p;
  p.reserve(kPayloadHeaderBytes + n);
  p.push_back(static_cast<std::uint8_t>(kPayloadHeaderBytes));
  p.push_back(static_cast<std::uint8_t>(kHeaderEoh | fid_ | (eof ? kHeaderEof : 0)));
  p.insert(p.end(), frame_.begin() + static_cast<std::ptrdiff_t>(sent_),
           frame_.begin() + static_cast<std::ptrdiff_t>(sent_ + n));
  sent_ += n;
  eof_sent_ = eof;
  return p;
}

bool parse_payload_header(const std::uint8_t* payload, std::size_t size, PayloadHeader* out) {
  if (payload == nullptr || size < 2 || payload[0] < 2 || payload[0] > size) return false;
  if ((payload[1] & kHeaderEoh) == 0) return false;
  out->length = payload[0];
  out->fid = (payload[1] & kHeaderFid) != 0;
  out->eof = (payload[1] & kHeaderEof) != 0;
  return true;
}

}  // namespace nae::uvc
