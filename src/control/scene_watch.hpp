// Scene-change watch for a controller holding a converged setting (docs/algorithm.md
// "2.7 Scene changes"; both the Nelder-Mead and the ladder search hold through it).
// The first reference_frames frames at the held setting give the reference mean,
// score and score spread; then the last change_frames frames are compared with it:
// their average mean moved by more than change_mean (8-bit code values), or their
// median score moved by more than max(change_score x max(1, |reference|), 4 standard
// errors of the difference), in change_frames consecutive windows is a scene change.
#pragma once

#include <deque>
#include <string>
#include <utility>

namespace nae {

struct SceneWatchParams {
  double change_mean = 12.0;
  double change_score = 0.25;
  unsigned change_frames = 3;     // 1..64
  unsigned reference_frames = 8;  // 2..64

  std::string validate() const;  // empty when valid
};

class SceneWatch {
 public:
  explicit SceneWatch(const SceneWatchParams& params = {});

  // Start a new reference (the controller has just begun to hold a setting).
  void start();
  // Feed one frame taken at the held setting; true when the scene changed.
  bool add(double score, double mean);

  bool has_reference() const { return ref_count_ >= params_.reference_frames; }
  double reference_mean() const { return ref_mean_; }
  double reference_score() const { return ref_score_; }
  double reference_sd() const { return ref_sd_; }
  unsigned reference_count() const { return ref_count_; }
  // Sum of squared deviations of the reference scores from their mean.
  double reference_sum_sq_dev() const;
  // Averages over the current window (the frames after the change, once it fired).
  double window_score() const;
  double window_score_median() const;  // what the score test compares
  double window_mean() const;
  unsigned window_size() const { return static_cast<unsigned>(window_.size()); }
  const SceneWatchParams& params() const { return params_; }
  void set_params(const SceneWatchParams& params);  // invalid params are ignored

 private:
  SceneWatchParams params_;
  unsigned ref_count_ = 0;
  double ref_score_sum_ = 0.0, ref_mean_sum_ = 0.0, ref_score_sq_ = 0.0;
  double ref_score_ = 0.0, ref_mean_ = 0.0, ref_sd_ = 0.0;
  unsigned change_windows_ = 0;
  std::deque<std::pair<double, double>> window_;  // (score, mean)
};

}  // namespace nae
