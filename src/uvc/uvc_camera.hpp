// The emulated webcam's sensor (nae-uvc-cam, issue 16): the project's camera
// simulator renders each frame with the exposure and gain the driver last set,
// after the camera's control delay, as limited-range YUYV with the ground truth
// (frame number, exposure and gain used) stamped into the last rows.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/camera_simulator.hpp"
#include "uvc/uvc_controls.hpp"
#include "uvc/uvc_descriptors.hpp"
#include "uvc/uvc_stamp.hpp"

namespace nae::uvc {

struct UvcCameraParams {
  StreamFormat format;
  CameraControlConfig controls;
  double gain_db_per_code = 0.1;  // simulated gain = code * this (UVC gain has no unit)
  unsigned delay_frames = 2;      // frames until a set value is in the picture (>= 1)
  sim::SensorParams sensor;
  std::uint64_t noise_seed = 1;
  std::string validate() const;  // empty when usable
};

struct UvcFrame {
  std::vector<std::uint8_t> yuyv;  // width * height * 2 bytes
  GroundTruth truth;
  double mean_luma = 0.0;          // mean limited-range Y of the picture rows
};

class UvcCamera {
 public:
  // `scene`: width x (height - kStampRows); see scene_size().
  UvcCamera(sim::Scene scene, const UvcCameraParams& params);

  // Picture size the scene must have for a stream format (the stamp takes kStampRows).
  static void scene_size(const StreamFormat& f, int* width, int* height);

  // The controls now hold `values` (after a SET_CUR).  The exposure and gain reach
  // the picture delay_frames after the frame rendered last; in an automatic AE mode
  // the exposure stays at what it was (this camera has no AE loop of its own).
  void set_controls(const CameraControlValues& values);

  // Renders sensor frame `index`; sensor frames between the last rendered one and
  // `index` pass unrendered (frames the host did not fetch: time goes on).  An
  // index not after the last rendered one renders the next frame.
  UvcFrame render(std::uint64_t index);
  std::uint64_t next_index() const { return sim_.next_index(); }
  const sim::CameraSimulator& simulator() const { return sim_; }

 private:
  UvcCameraParams params_;
  sim::CameraSimulator sim_;
  std::uint64_t command_id_ = 0;
  std::int32_t last_exposure_ = -1, last_gain_ = -1;
  std::vector<std::uint8_t> gray_;
};

// SimParams of the emulated camera (also what a host-side sweep of the same camera uses).
sim::SimParams simulator_params(const UvcCameraParams& params);

}  // namespace nae::uvc
