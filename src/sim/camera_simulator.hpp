// Physically based camera simulator (EMVA 1288 sensor model).
//
// scene radiance [e-/us/pixel] x illumination x exposure -> Poisson photo-electrons
// (+ Poisson dark electrons) -> Gaussian read noise -> full-well clip -> system gain
// K(g) = K0 * 10^(g/20) [DN/e-] -> uniform quantisation noise -> ADC clip (10/12 bit)
// -> camera response (linear, gamma or sRGB) -> 8-bit output.
// Defaults are a Sony IMX174-like sensor; see docs/algorithm.md (simulator section) for sources.
// Only this part of src/ uses OpenCV (to read scene files).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "control/exposure.hpp"

namespace nae::sim {

enum class ResponseCurve { Linear, Gamma, SRGB };

// Packed 8-bit output formats.  BGRx writes 0xff into the padding byte.
enum class PixelFormat { GRAY8, RGB, BGR, BGRx };

int bytes_per_pixel(PixelFormat fmt);
const char* to_string(PixelFormat fmt);
std::optional<PixelFormat> pixel_format_from_string(const std::string& name);  // "GRAY8", "RGB", ...

struct SensorParams {
  double full_well_e = 32700.0;       // saturation capacity, electrons (IMX174 ~32.7 ke-)
  double read_noise_e = 6.8;          // temporal dark noise, electrons rms (IMX174 ~6.8 e-)
  double dark_current_e_per_s = 10.0; // dark electrons per second per pixel (order of magnitude)
  double quantum_efficiency = 0.77;   // at 525 nm (IMX174); used to convert photon flux, see
                                      // photons_to_electrons(); Scene radiance already includes it
  int adc_bits = 12;                  // 10 or 12
  double k0_dn_per_e = 0.0;           // system gain at 0 dB in DN/e-; <= 0: full well maps to
                                      // ADC full scale ((2^bits - 1) / full_well)
  ResponseCurve response = ResponseCurve::SRGB;
  double gamma = 2.2;                 // for ResponseCurve::Gamma: out = in^(1/gamma)
  // Black level (issue 9).  The ADC adds a pedestal of black_level_dn codes before it
  // clips at 0, so read noise around black is digitised both ways; the ISP then
  // subtracts (black_level_dn - black_residual_dn), clips at 0 and rescales so that the
  // ADC's full scale stays white.  0 / 0 (default) is the plain model; a full subtraction
  // (residual 0) gives the same frames up to rounding; a residual > 0 leaves black
  // (with its two-sided noise) at that code above 0, as a raw stream or an ISP with a
  // black target above 0 does.
  double black_level_dn = 0.0;        // pedestal, ADC codes (0 .. 2^bits / 4)
  double black_residual_dn = 0.0;     // offset left after subtraction (0 .. black_level_dn)

  double k0() const;  // effective K0 in DN/e-
  // Empty when valid, else what is wrong.
  std::string validate() const;
};

inline double photons_to_electrons(double photons, const SensorParams& s) {
  return photons * s.quantum_efficiency;
}

// Scene radiance in electrons per microsecond per pixel at 0 dB and illumination 1,
// interleaved, channels 1 or 3 (R, G, B order).
struct Scene {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<float> radiance;  // width * height * channels

  bool empty() const { return width <= 0 || height <= 0 || radiance.empty(); }
  float at(int x, int y, int c = 0) const {
    return radiance[(static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                     static_cast<std::size_t>(x)) * static_cast<std::size_t>(channels) +
                    static_cast<std::size_t>(c)];
  }
  double mean_radiance() const;
};

// Procedural test scene: gradients, smooth blobs, sharp-edged patches and fine texture
// over a range of reflectances (about 0.02..1).  Deterministic for a given seed.
struct ProceduralSceneParams {
  int width = 320;
  int height = 240;
  int channels = 1;                   // 1 or 3
  std::uint64_t seed = 1;
  double brightness_e_per_us = 8.0;   // radiance of a reflectance-1 pixel
};
Scene make_procedural_scene(const ProceduralSceneParams& params);

struct SceneLoadOptions {
  int width = 0;    // output size; 0 = keep the file's size (both 0) or keep aspect (one 0)
  int height = 0;
  int channels = 1; // 1 or 3 (colour files are converted to luminance for 1)
  // 8-bit files: code 255 (after inverse sRGB: linear 1.0) maps to this radiance.
  // HDR files (.exr/.hdr): the file's linear value 1.0 maps to this radiance (negatives -> 0).
  double brightness_e_per_us = 8.0;
};

struct SceneLoadResult {
  Scene scene;
  std::string error;  // empty on success
  bool ok() const { return error.empty() && !scene.empty(); }
};

// Reads a photo (png/jpg/...: linearised with the inverse sRGB curve) or an HDR
// radiance map (.exr/.hdr; sets OPENCV_IO_ENABLE_OPENEXR=1 before reading).
// Never throws; on failure `error` says why.
SceneLoadResult load_scene(const std::string& path, const SceneLoadOptions& options);

// False in a build without OpenCV (-Dopencv=disabled): load_scene() then always
// fails with a message saying so, and only procedural scenes exist.
bool scene_files_supported();

// Empty path: procedural scene of options' size/channels/brightness with `seed`;
// otherwise load_scene().
SceneLoadResult load_or_make_scene(const std::string& path, const SceneLoadOptions& options,
                                   std::uint64_t seed = 1);

struct SimParams {
  SensorParams sensor;
  unsigned delay_frames = 2;            // a command takes effect this many frames later
  double frame_interval_us = 33333.0;   // caps the exposure time
  ControlLimits limits;                 // actuator limits; commands are clamped to them
  double exposure_quantum_us = 0.0;     // >0: exposure rounded down to a multiple (line time)
  double gain_quantum_db = 0.0;         // >0: gain rounded to a multiple
  double motion_blur_px_per_s = 0.0;    // horizontal image speed; blur = speed * exposure
  double flicker_hz = 0.0;              // mains frequency (50/60); light flickers at 2x; 0 = off
  double flicker_depth = 0.0;           // 0..1: light dips to (1 - depth) of its peak
  double illumination = 1.0;            // scene radiance multiplier
  std::uint64_t seed = 1;               // noise seed
  ExposureGain initial;                 // values in effect for the first frames (command_id 0)

  std::string validate() const;
};

struct FrameInfo {
  std::uint64_t index = 0;     // 0, 1, 2, ...
  AppliedControls applied;     // values really used for this frame and the command behind them
  double timestamp_us = 0.0;   // start of exposure: index * frame_interval_us
  double illumination = 1.0;   // illumination used for this frame
};

class CameraSimulator {
 public:
  // Invalid params are replaced by defaults field by field (see last_error()).
  CameraSimulator(Scene scene, const SimParams& params);

  int width() const { return scene_.width; }
  int height() const { return scene_.height; }
  const Scene& scene() const { return scene_; }
  const SimParams& params() const { return params_; }
  // Empty unless the constructor had to fix params.
  const std::string& last_error() const { return error_; }

  // A command given after frame k was rendered (next_index() == k + 1) is applied from
  // frame k + delay_frames, i.e. frames k+1 .. k+delay-1 still use the older values
  // (delay 0 and 1: the very next frame).  A later command landing on the same frame
  // supersedes the earlier one.
  void command(const ControlCommand& cmd);
  void set_illumination(double illumination);
  double illumination() const { return illumination_; }

  // Largest usable exposure: min(limits.exposure_max_us, frame_interval_us).
  double max_exposure_us() const;
  // What the actuator would apply for a request: clamped to the limits and the frame
  // interval, then quantised.
  ExposureGain clamp(const ExposureGain& requested) const;
  // Controls that the next render_next() will use.
  AppliedControls next_applied() const;
  std::uint64_t next_index() const { return index_; }
  // Id of the newest command given (0: none yet).
  std::uint64_t last_command_id() const { return last_command_id_; }

  // Renders the next frame into caller memory (stride in bytes >= width * bpp).
  // Returns the frame's metadata; a null dst or short stride renders nothing but
  // still advances time (FrameInfo is still valid).
  FrameInfo render_next(std::uint8_t* dst, std::ptrdiff_t stride, PixelFormat fmt);

  // Stateless render at the given values (clamped like a command), current
  // illumination, noise from noise_seed, flicker phase from timestamp_us.
  void render(const ExposureGain& value, std::uint64_t noise_seed, std::uint8_t* dst,
              std::ptrdiff_t stride, PixelFormat fmt, double timestamp_us = 0.0) const;
  // The same chain with the expected electron count instead of Poisson + read noise
  // (ADC and 8-bit quantisation kept): the noiseless frame at these settings.
  void render_noiseless(const ExposureGain& value, std::uint8_t* dst, std::ptrdiff_t stride,
                        PixelFormat fmt, double timestamp_us = 0.0) const;

 private:
  struct Pending {
    std::uint64_t effective_index;
    AppliedControls controls;
  };
  Scene scene_;
  SimParams params_;
  std::string error_;
  double illumination_ = 1.0;
  std::uint64_t index_ = 0;
  AppliedControls current_;
  std::deque<Pending> pending_;
  std::uint64_t last_command_id_ = 0;
  mutable std::vector<float> blur_scratch_;
  void render_impl(const ExposureGain& value, std::uint64_t noise_seed, bool noiseless,
                   std::uint8_t* dst, std::ptrdiff_t stride, PixelFormat fmt,
                   double timestamp_us) const;
};

}  // namespace nae::sim
