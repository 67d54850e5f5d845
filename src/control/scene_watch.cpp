#include "control/scene_watch.hpp"

#include <algorithm>
#include <cmath>

#include "control/median.hpp"

namespace nae {

std::string SceneWatchParams::validate() const {
  if (!std::isfinite(change_mean) || change_mean <= 0.0) return "scene change mean must be > 0";
  if (!std::isfinite(change_score) || change_score <= 0.0) return "scene change score must be > 0";
  if (change_frames < 1 || change_frames > 64) return "scene change frames must be in 1..64";
  if (reference_frames < 2 || reference_frames > 64) return "reference frames must be in 2..64";
  return {};
}

SceneWatch::SceneWatch(const SceneWatchParams& params) {
  if (params.validate().empty()) params_ = params;
}

void SceneWatch::set_params(const SceneWatchParams& params) {
  if (params.validate().empty()) params_ = params;
}

void SceneWatch::start() {
  ref_count_ = 0;
  ref_score_sum_ = ref_mean_sum_ = ref_score_sq_ = 0.0;
  ref_score_ = ref_mean_ = ref_sd_ = 0.0;
  change_windows_ = 0;
  window_.clear();
}

double SceneWatch::reference_sum_sq_dev() const {
  const double n = ref_count_;
  return n > 1 ? std::max(0.0, ref_score_sq_ - n * ref_score_ * ref_score_) : 0.0;
}

bool SceneWatch::add(double score, double mean) {
  if (!std::isfinite(score) || !std::isfinite(mean)) return false;
  if (ref_count_ < params_.reference_frames) {
    ref_score_sum_ += score;
    ref_mean_sum_ += mean;
    ref_score_sq_ += score * score;
    ++ref_count_;
    const double n = ref_count_;
    ref_score_ = ref_score_sum_ / n;
    ref_mean_ = ref_mean_sum_ / n;
    ref_sd_ = n > 1 ? std::sqrt(reference_sum_sq_dev() / (n - 1)) : 0.0;
    return false;
  }
  window_.push_back({score, mean});
  while (window_.size() > params_.change_frames) window_.pop_front();
  const bool full = window_.size() == params_.change_frames;
  const bool mean_moved = std::fabs(window_mean() - ref_mean_) > params_.change_mean;
  // The metric can be noisy frame to frame: never call its noise a scene change.
  const double score_error =
      4.0 * ref_sd_ * std::sqrt(1.0 / ref_count_ + 1.0 / static_cast<double>(window_.size()));
  const double threshold = std::max(params_.change_score * std::max(1.0, std::fabs(ref_score_)), score_error);
  // The window's median score: one odd frame (the metric's validity flipping on a
  // dim frame, a frame scored on a lucky or unlucky noise estimate) stays in
  // change_frames consecutive windows, and with their mean it alone would restart
  // the search on a static scene.
  const bool score_moved = std::fabs(window_score_median() - ref_score_) > threshold;
  change_windows_ = (full && (mean_moved || score_moved)) ? change_windows_ + 1 : 0;
  return change_windows_ >= params_.change_frames;
}

double SceneWatch::window_score() const {
  double s = 0.0;
  for (const auto& w : window_) s += w.first;
  return window_.empty() ? 0.0 : s / static_cast<double>(window_.size());
}

double SceneWatch::window_score_median() const {
  double v[64];  // change_frames <= 64
  std::size_t n = 0;
  for (const auto& w : window_) v[n++] = w.first;
  return median_in_place(v, n);
}

double SceneWatch::window_mean() const {
  double s = 0.0;
  for (const auto& w : window_) s += w.second;
  return window_.empty() ? 0.0 : s / static_cast<double>(window_.size());
}

}  // namespace nae
