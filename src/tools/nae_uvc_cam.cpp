// nae-uvc-cam (issue 16): an emulated UVC 1.0 webcam for QEMU's usb-redir device.
//
// Listens on a unix socket and speaks the usbredir protocol as the USB device
// ("usb-host") side, through Debian's libusbredirparser:
//   nae-uvc-cam --socket /tmp/cam.sock --log cam.jsonl &
//   qemu-system-x86_64 ... -device usb-ehci,id=ehci
//       -chardev socket,id=ur,path=/tmp/cam.sock -device usb-redir,chardev=ur,bus=ehci.0
// The guest's uvcvideo then sees a camera with auto-exposure mode, exposure time
// (absolute) and gain; frames come from the camera simulator (src/uvc/uvc_camera.hpp)
// over a bulk endpoint at the frame rate, with the ground truth stamped into the
// last rows.  The log (JSON lines) has every control request and every frame sent.
// Exits when the peer disconnects (0) or on an error (1); 2 for bad options.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>
#include <string>

extern "C" {
#include <usbredirparser.h>
}

#include "sim/camera_simulator.hpp"
#include "uvc/uvc_camera.hpp"
#include "uvc/uvc_device.hpp"
#include "uvc/uvc_payload.hpp"

namespace {

using namespace nae;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string socket_path;
  std::string log_path;
  std::string scene;               // empty: procedural
  std::uint64_t seed = 1;
  double brightness = 8.0;
  unsigned fps = 30;
  uvc::UvcCameraParams camera;
  std::uint32_t max_payload = 16384;  // uvcvideo's bulk URB size for 512-byte packets
  double accept_timeout_s = 120.0;
};

void usage(std::FILE* out) {
  std::fputs(
      "usage: nae-uvc-cam --socket PATH [options]\n"
      "  --socket PATH           unix socket to listen on (QEMU's -chardev socket,path=PATH)\n"
      "  --log FILE              JSON lines: every control request and frame sent\n"
      "  --scene FILE            photo or HDR scene (default: procedural)\n"
      "  --seed N                scene and noise seed (1)\n"
      "  --brightness E          radiance of a white pixel, e-/us (8)\n"
      "  --width N --height N    frame size (320x240; the last 8 rows carry the stamp)\n"
      "  --fps N                 frame rate (30)\n"
      "  --delay N               frames until a set value is in the picture (2)\n"
      "  --gain-max CODE         gain range 0..CODE (240)\n"
      "  --gain-db-per-code DB   simulated dB per gain code (0.1)\n"
      "  --exposure-default N    exposure time at power-on, 100 us units (100)\n"
      "  --gain-default CODE     gain at power-on (0)\n"
      "  --accept-timeout S      give up when nobody connects within S seconds (120)\n",
      out);
}

bool parse_args(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage(stdout);
      std::exit(0);
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "nae-uvc-cam: %s needs a value\n", a.c_str());
      return false;
    }
    const char* v = argv[++i];
    char* end = nullptr;
    const double num = std::strtod(v, &end);
    const bool is_num = end != v && *end == '\0' && std::isfinite(num);
    auto need_num = [&](double lo, double hi) {
      if (!is_num || num < lo || num > hi) {
        std::fprintf(stderr, "nae-uvc-cam: %s %s: expected a number in %g..%g\n", a.c_str(), v, lo, hi);
        return false;
      }
      return true;
    };
    if (a == "--socket") o->socket_path = v;
    else if (a == "--log") o->log_path = v;
    else if (a == "--scene") o->scene = v;
    else if (a == "--seed") { if (!need_num(0, 1e15)) return false; o->seed = static_cast<std::uint64_t>(num); }
    else if (a == "--brightness") { if (!need_num(1e-3, 1e6)) return false; o->brightness = num; }
    else if (a == "--width") { if (!need_num(16, 4096)) return false; o->camera.format.width = static_cast<std::uint16_t>(num); }
    else if (a == "--height") { if (!need_num(16, 4096)) return false; o->camera.format.height = static_cast<std::uint16_t>(num); }
    else if (a == "--fps") { if (!need_num(1, 120)) return false; o->fps = static_cast<unsigned>(num); }
    else if (a == "--delay") { if (!need_num(1, 8)) return false; o->camera.delay_frames = static_cast<unsigned>(num); }
    else if (a == "--gain-max") { if (!need_num(1, 65535)) return false; o->camera.controls.gain_max = static_cast<std::int32_t>(num); }
    else if (a == "--gain-db-per-code") { if (!need_num(1e-4, 10)) return false; o->camera.gain_db_per_code = num; }
    else if (a == "--exposure-default") { if (!need_num(1, 65535)) return false; o->camera.controls.exposure_def = static_cast<std::int32_t>(num); }
    else if (a == "--gain-default") { if (!need_num(0, 65535)) return false; o->camera.controls.gain_def = static_cast<std::int32_t>(num); }
    else if (a == "--accept-timeout") { if (!need_num(1, 3600)) return false; o->accept_timeout_s = num; }
    else {
      std::fprintf(stderr, "nae-uvc-cam: unknown option %s\n", a.c_str());
      return false;
    }
  }
  if (o->socket_path.empty()) {
    std::fprintf(stderr, "nae-uvc-cam: --socket PATH is required\n");
    return false;
  }
  o->camera.format.frame_interval_100ns = 10000000u / o->fps;
  o->camera.controls.exposure_max =
      std::min<std::int32_t>(o->camera.controls.exposure_max,
                             static_cast<std::int32_t>(o->camera.format.frame_interval_100ns / 1000));
  o->camera.noise_seed = o->seed;
  const std::string e = o->camera.validate();
  if (!e.empty()) {
    std::fprintf(stderr, "nae-uvc-cam: %s\n", e.c_str());
    return false;
  }
  return true;
}

// A bulk IN request of the guest waiting for data.
struct BulkRequest {
  std::uint64_t id;
  std::uint32_t length;
};

// The usbredir session: parser callbacks -> UvcDevice / UvcCamera, frames paced by the clock.
class Session {
 public:
  Session(int fd, const Options& o, uvc::UvcCamera* camera, std::FILE* log)
      : fd_(fd), opt_(o), camera_(camera), log_(log),
        device_(uvc::DeviceIdentity{}, o.camera.format, o.camera.controls, o.max_payload),
        start_(Clock::now()) {}
  ~Session() {
    if (parser_) usbredirparser_destroy(parser_);
  }

  bool init();
  int run();  // until the peer disconnects

 private:
  static Session* self(void* priv) { return static_cast<Session*>(priv); }
  double now_s() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  void log_line(const std::string& json_body);
  void send_device_info();
  void serve_stream();
  int poll_timeout_ms() const;
  double frame_interval_s() const { return opt_.camera.format.frame_interval_100ns / 1e7; }

  // Parser callbacks.
  static int on_read(void* priv, std::uint8_t* data, int count);
  static int on_write(void* priv, std::uint8_t* data, int count);
  static void on_log(void* priv, int level, const char* msg);
  static void on_hello(void* priv, usb_redir_hello_header* h);
  static void on_reset(void* priv);
  static void on_set_configuration(void* priv, std::uint64_t id, usb_redir_set_configuration_header* h);
  static void on_get_configuration(void* priv, std::uint64_t id);
  static void on_set_alt_setting(void* priv, std::uint64_t id, usb_redir_set_alt_setting_header* h);
  static void on_get_alt_setting(void* priv, std::uint64_t id, usb_redir_get_alt_setting_header* h);
  static void on_cancel(void* priv, std::uint64_t id);
  static void on_control(void* priv, std::uint64_t id, usb_redir_control_packet_header* h,
                         std::uint8_t* data, int len);
  static void on_bulk(void* priv, std::uint64_t id, usb_redir_bulk_packet_header* h,
                      std::uint8_t* data, int len);

  int fd_;
  const Options& opt_;
  uvc::UvcCamera* camera_;
  std::FILE* log_;
  uvc::UvcDevice device_;
  uvc::PayloadPacketizer packetizer_;
  usbredirparser* parser_ = nullptr;
  std::deque<BulkRequest> bulk_;
  Clock::time_point start_;
  bool eof_ = false;
  unsigned stream_starts_seen_ = 0;
  Clock::time_point stream_t0_;
  std::uint64_t stream_base_ = 0;
  unsigned frames_sent_ = 0;
};

void Session::log_line(const std::string& body) {
  if (!log_) return;
  std::fprintf(log_, "{\"t\":%.4f,\"next_frame\":%llu,%s\n", now_s(),
               static_cast<unsigned long long>(camera_->next_index()), body.c_str() + 1);
  std::fflush(log_);
}

int Session::on_read(void* priv, std::uint8_t* data, int count) {
  const ssize_t n = ::read(self(priv)->fd_, data, static_cast<std::size_t>(count));
  if (n == 0) {
    self(priv)->eof_ = true;
    return -1;
  }
  if (n < 0) return (errno == EAGAIN || errno == EINTR) ? 0 : -1;
  return static_cast<int>(n);
}

int Session::on_write(void* priv, std::uint8_t* data, int count) {
  const ssize_t n = ::send(self(priv)->fd_, data, static_cast<std::size_t>(count), MSG_NOSIGNAL);
  if (n < 0) return (errno == EAGAIN || errno == EINTR) ? 0 : -1;
  return static_cast<int>(n);
}

void Session::on_log(void*, int level, const char* msg) {
  if (level <= usbredirparser_warning) std::fprintf(stderr, "nae-uvc-cam: usbredir: %s\n", msg);
}

void Session::send_device_info() {
  usb_redir_interface_info_header ii{};
  ii.interface_count = 2;
  ii.interface[0] = uvc::kControlInterface;
  ii.interface_class[0] = 0x0e;
  ii.interface_subclass[0] = 1;
  ii.interface[1] = uvc::kStreamingInterface;
  ii.interface_class[1] = 0x0e;
  ii.interface_subclass[1] = 2;
  usbredirparser_send_interface_info(parser_, &ii);
  // Endpoint slots: OUT n at n, IN n at 16 + n.
  usb_redir_ep_info_header ep{};
  std::memset(ep.type, usb_redir_type_invalid, sizeof ep.type);
  ep.type[0] = ep.type[16] = usb_redir_type_control;
  ep.max_packet_size[0] = ep.max_packet_size[16] = uvc::kControlMaxPacket;
  const int bulk = 16 + (uvc::kStreamingEndpoint & 0x0f);
  ep.type[bulk] = usb_redir_type_bulk;
  ep.interface[bulk] = uvc::kStreamingInterface;
  ep.max_packet_size[bulk] = uvc::kBulkMaxPacket;
  usbredirparser_send_ep_info(parser_, &ep);
}

void Session::on_hello(void* priv, usb_redir_hello_header* h) {
  Session* s = self(priv);
  std::fprintf(stderr, "nae-uvc-cam: peer '%.64s' connected\n", h->version);
  s->send_device_info();
  const uvc::DeviceIdentity id;
  usb_redir_device_connect_header dc{};
  dc.speed = usb_redir_speed_high;
  dc.device_class = 0xef;
  dc.device_subclass = 0x02;
  dc.device_protocol = 0x01;
  dc.vendor_id = id.vendor_id;
  dc.product_id = id.product_id;
  dc.device_version_bcd = id.device_bcd;
  usbredirparser_send_device_connect(s->parser_, &dc);
}

void Session::on_reset(void* priv) {
  self(priv)->device_.reset();
  self(priv)->log_line("{\"event\":\"reset\"}");
}

void Session::on_set_configuration(void* priv, std::uint64_t id, usb_redir_set_configuration_header* h) {
  usb_redir_configuration_status_header st{};
  st.status = h->configuration <= 1 ? usb_redir_success : usb_redir_stall;
  st.configuration = h->configuration;
  usbredirparser_send_configuration_status(self(priv)->parser_, id, &st);
  if (h->configuration == 1) self(priv)->send_device_info();
}

void Session::on_get_configuration(void* priv, std::uint64_t id) {
  usb_redir_configuration_status_header st{};
  st.status = usb_redir_success;
  st.configuration = 1;
  usbredirparser_send_configuration_status(self(priv)->parser_, id, &st);
}

void Session::on_set_alt_setting(void* priv, std::uint64_t id, usb_redir_set_alt_setting_header* h) {
  usb_redir_alt_setting_status_header st{};
  st.status = h->alt == 0 ? usb_redir_success : usb_redir_stall;  // one setting per interface
  st.interface = h->interface;
  st.alt = h->alt;
  usbredirparser_send_alt_setting_status(self(priv)->parser_, id, &st);
}

void Session::on_get_alt_setting(void* priv, std::uint64_t id, usb_redir_get_alt_setting_header* h) {
  usb_redir_alt_setting_status_header st{};
  st.status = usb_redir_success;
  st.interface = h->interface;
  st.alt = 0;
  usbredirparser_send_alt_setting_status(self(priv)->parser_, id, &st);
}

void Session::on_cancel(void* priv, std::uint64_t id) {
  Session* s = self(priv);
  for (auto it = s->bulk_.begin(); it != s->bulk_.end(); ++it) {
    if (it->id != id) continue;
    usb_redir_bulk_packet_header h{};
    h.endpoint = uvc::kStreamingEndpoint;
    h.status = usb_redir_cancelled;
    usbredirparser_send_bulk_packet(s->parser_, id, &h, nullptr, 0);
    s->bulk_.erase(it);
    return;
  }
}

void Session::on_control(void* priv, std::uint64_t id, usb_redir_control_packet_header* h,
                         std::uint8_t* data, int len) {
  Session* s = self(priv);
  uvc::SetupPacket setup;
  setup.request_type = h->requesttype;
  setup.request = h->request;
  setup.value = h->value;
  setup.index = h->index;
  setup.length = h->length;
  if (data != nullptr) {
    setup.data.assign(data, data + len);
    usbredirparser_free_packet_data(s->parser_, data);
  }
  const uvc::ControlResult r = s->device_.control(setup);
  s->log_line(r.log_json.substr(0, 1) + "\"event\":\"control\"," + r.log_json.substr(1));
  if (r.camera_control && !r.stall && setup.request == uvc::kSetCur)
    s->camera_->set_controls(s->device_.camera().values());
  usb_redir_control_packet_header reply = *h;
  reply.status = r.stall ? usb_redir_stall : usb_redir_success;
  const bool in = (h->requesttype & 0x80) != 0;
  if (in && !r.stall) {
    std::vector<std::uint8_t> d = r.data;  // the parser's API takes a non-const buffer
    reply.length = static_cast<std::uint16_t>(d.size());
    usbredirparser_send_control_packet(s->parser_, id, &reply, d.data(), static_cast<int>(d.size()));
  } else {
    reply.length = r.stall ? 0 : h->length;
    usbredirparser_send_control_packet(s->parser_, id, &reply, nullptr, 0);
  }
}

void Session::on_bulk(void* priv, std::uint64_t id, usb_redir_bulk_packet_header* h,
                      std::uint8_t* data, int /*len*/) {
  Session* s = self(priv);
  if (data != nullptr) usbredirparser_free_packet_data(s->parser_, data);
  if (h->endpoint != uvc::kStreamingEndpoint) {
    usb_redir_bulk_packet_header reply = *h;
    reply.status = usb_redir_stall;
    reply.length = 0;
    usbredirparser_send_bulk_packet(s->parser_, id, &reply, nullptr, 0);
    return;
  }
  s->bulk_.push_back({id, static_cast<std::uint32_t>(h->length) |
                              (static_cast<std::uint32_t>(h->length_high) << 16)});
}

bool Session::init() {
  parser_ = usbredirparser_create();
  if (!parser_) return false;
  parser_->priv = this;
  parser_->log_func = on_log;
  parser_->read_func = on_read;
  parser_->write_func = on_write;
  parser_->hello_func = on_hello;
  parser_->reset_func = on_reset;
  parser_->set_configuration_func = on_set_configuration;
  parser_->get_configuration_func = on_get_configuration;
  parser_->set_alt_setting_func = on_set_alt_setting;
  parser_->get_alt_setting_func = on_get_alt_setting;
  parser_->cancel_data_packet_func = on_cancel;
  parser_->control_packet_func = on_control;
  parser_->bulk_packet_func = on_bulk;
  std::uint32_t caps[USB_REDIR_CAPS_SIZE] = {0};
  usbredirparser_caps_set_cap(caps, usb_redir_cap_connect_device_version);
  usbredirparser_caps_set_cap(caps, usb_redir_cap_ep_info_max_packet_size);
  usbredirparser_init(parser_, "nae-uvc-cam 1", caps, USB_REDIR_CAPS_SIZE, usbredirparser_fl_usb_host);
  return true;
}

// Sends one payload per waiting bulk request while a frame is due; a new frame
// starts when the clock reaches its slot (frames the guest did not fetch in time
// are skipped, as a real camera drops them).
void Session::serve_stream() {
  if (!device_.streaming()) {
    // Stream off: requests still queued wait for the next stream (uvcvideo cancels them).
    return;
  }
  if (device_.stream_starts() != stream_starts_seen_) {
    stream_starts_seen_ = device_.stream_starts();
    stream_t0_ = Clock::now();
    stream_base_ = camera_->next_index();
    packetizer_ = uvc::PayloadPacketizer{};
    log_line("{\"event\":\"stream-on\"}");
  }
  while (!bulk_.empty()) {
    if (!packetizer_.frame_pending()) {
      const double since = std::chrono::duration<double>(Clock::now() - stream_t0_).count();
      const auto slot = stream_base_ + static_cast<std::uint64_t>(since / frame_interval_s());
      if (camera_->next_index() > slot) return;  // not yet time for the next frame
      uvc::UvcFrame f = camera_->render(slot);
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "{\"event\":\"frame\",\"frame\":%u,\"exposure_100us\":%u,\"gain_code\":%u,"
                    "\"mean_luma\":%.2f}",
                    f.truth.frame, f.truth.exposure_100us, f.truth.gain_code, f.mean_luma);
      log_line(buf);
      packetizer_.start_frame(std::move(f.yuyv));
      ++frames_sent_;
    }
    const BulkRequest req = bulk_.front();
    bulk_.pop_front();
    std::vector<std::uint8_t> p =
        packetizer_.next_payload(std::min<std::uint32_t>(req.length, device_.max_payload_bytes()));
    usb_redir_bulk_packet_header h{};
    h.endpoint = uvc::kStreamingEndpoint;
    h.status = usb_redir_success;
    h.length = static_cast<std::uint16_t>(p.size() & 0xffff);
    h.length_high = static_cast<std::uint16_t>(p.size() >> 16);
    usbredirparser_send_bulk_packet(parser_, req.id, &h, p.data(), static_cast<int>(p.size()));
  }
}

int Session::poll_timeout_ms() const {
  if (!device_.streaming() || bulk_.empty() || packetizer_.frame_pending()) return 200;
  const double since = std::chrono::duration<double>(Clock::now() - stream_t0_).count();
  const double next = static_cast<double>(camera_->next_index() - stream_base_) * frame_interval_s();
  return std::max(0, static_cast<int>(std::ceil((next - since) * 1000.0)));
}

int Session::run() {
  while (true) {
    if (usbredirparser_has_data_to_write(parser_) && usbredirparser_do_write(parser_) != 0) {
      std::fprintf(stderr, "nae-uvc-cam: write to the peer failed\n");
      return 1;
    }
    pollfd p{fd_, POLLIN, 0};
    if (usbredirparser_has_data_to_write(parser_)) p.events |= POLLOUT;
    const int n = ::poll(&p, 1, poll_timeout_ms());
    if (n < 0 && errno != EINTR) return 1;
    if (n > 0 && (p.revents & (POLLIN | POLLHUP | POLLERR))) {
      if (usbredirparser_do_read(parser_) != 0) {
        if (eof_) {
          std::fprintf(stderr, "nae-uvc-cam: peer disconnected after %u frames\n", frames_sent_);
          return 0;
        }
        std::fprintf(stderr, "nae-uvc-cam: reading from the peer failed\n");
        return 1;
      }
    }
    serve_stream();
  }
}

int listen_and_accept(const std::string& path, double timeout_s) {
  sockaddr_un addr{};
  if (path.size() >= sizeof addr.sun_path) {
    std::fprintf(stderr, "nae-uvc-cam: socket path too long\n");
    return -1;
  }
  const int ls = ::socket(AF_UNIX, SOCK_STREAM, 0);
  addr.sun_family = AF_UNIX;
  std::strcpy(addr.sun_path, path.c_str());
  ::unlink(path.c_str());
  if (ls < 0 || ::bind(ls, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(ls, 1) != 0) {
    std::fprintf(stderr, "nae-uvc-cam: cannot listen on %s: %s\n", path.c_str(), std::strerror(errno));
    if (ls >= 0) ::close(ls);
    return -1;
  }
  std::fprintf(stderr, "nae-uvc-cam: listening on %s\n", path.c_str());
  pollfd p{ls, POLLIN, 0};
  const int n = ::poll(&p, 1, static_cast<int>(timeout_s * 1000.0));
  const int fd = n > 0 ? ::accept(ls, nullptr, nullptr) : -1;
  if (fd < 0) std::fprintf(stderr, "nae-uvc-cam: nobody connected within %.0f s\n", timeout_s);
  // Non-blocking: the parser reads until a read would block.
  if (fd >= 0) ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  ::close(ls);
  ::unlink(path.c_str());
  return fd;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!parse_args(argc, argv, &o)) {
    usage(stderr);
    return 2;
  }
  sim::SceneLoadOptions so;
  uvc::UvcCamera::scene_size(o.camera.format, &so.width, &so.height);
  so.channels = 1;
  so.brightness_e_per_us = o.brightness;
  sim::SceneLoadResult loaded = sim::load_or_make_scene(o.scene, so, o.seed);
  if (!loaded.ok()) {
    std::fprintf(stderr, "nae-uvc-cam: %s\n", loaded.error.c_str());
    return 1;
  }
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> log(nullptr, std::fclose);
  if (!o.log_path.empty()) {
    log.reset(std::fopen(o.log_path.c_str(), "w"));
    if (!log) {
      std::fprintf(stderr, "nae-uvc-cam: cannot write %s\n", o.log_path.c_str());
      return 1;
    }
  }
  uvc::UvcCamera camera(std::move(loaded.scene), o.camera);
  ::signal(SIGPIPE, SIG_IGN);
  const int fd = listen_and_accept(o.socket_path, o.accept_timeout_s);
  if (fd < 0) return 1;
  Session session(fd, o, &camera, log.get());
  if (!session.init()) return 1;
  const int rc = session.run();
  ::close(fd);
  return rc;
}
