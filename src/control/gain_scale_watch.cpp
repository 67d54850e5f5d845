#include "control/gain_scale_watch.hpp"

#include <algorithm>
#include <cmath>

#include "control/median.hpp"

namespace nae {

bool GainScaleWatchParams::valid() const {
  return std::isfinite(min_mean) && std::isfinite(max_mean) && min_mean > 0.0 &&
         min_mean < max_mean && std::isfinite(max_clip_fraction) && max_clip_fraction >= 0.0 &&
         std::isfinite(steady_fraction) && steady_fraction > 0.0 && min_frames >= 1 &&
         std::isfinite(max_bracket_stops) && max_bracket_stops > 0.0 &&
         std::isfinite(min_bracket_log2) && min_bracket_log2 > 0.0 &&
         std::isfinite(min_step_db) && min_step_db > 0.0 && estimates_needed >= 1 &&
         std::isfinite(agreement) && agreement > 0.0 && history >= 3;
}

GainScaleWatch::GainScaleWatch(const GainScaleWatchParams& params)
    : p_(params.valid() ? params : GainScaleWatchParams{}) {}

void GainScaleWatch::reset() {
  settings_.clear();
  estimates_.clear();
  scale_ = 1.0;
  known_ = false;
}

bool GainScaleWatch::usable(const GainScaleSample& s) const {
  return std::isfinite(s.mean) && s.mean >= p_.min_mean && s.mean <= p_.max_mean &&
         s.low_clip_fraction <= p_.max_clip_fraction &&
         s.high_clip_fraction <= p_.max_clip_fraction && std::isfinite(s.applied.exposure_us) &&
         s.applied.exposure_us > 0.0 && std::isfinite(s.applied.gain_db);
}

bool GainScaleWatch::add(const GainScaleSample& s) {
  if (known_ || !usable(s)) return false;
  // Consecutive frames of one setting are one entry; a revisit is a new one (the
  // scene may have moved in between).
  if (settings_.empty() || !same_setting(settings_.back().at, s.applied)) {
    if (settings_.size() >= p_.history) settings_.erase(settings_.begin());
    settings_.push_back(Setting{s.applied, 0.0, s.mean, s.mean, 0});
  }
  Setting& last = settings_.back();
  last.mean_sum += s.mean;
  last.mean_min = std::min(last.mean_min, s.mean);
  last.mean_max = std::max(last.mean_max, s.mean);
  ++last.frames;
  if (last.mean_max > (1.0 + p_.steady_fraction) * last.mean_min) {
    last.frames = 0;  // unsteady: never joins (and a later frame cannot make it steady)
    last.mean_min = -1.0;
    return false;
  }
  // Each setting joins once, when it has its frames.
  if (last.frames != p_.min_frames) return false;
  recompute();
  return known_;
}

double GainScaleWatch::estimate_for(const Setting& b) const {
  const double mb = std::log2(b.mean());
  double best_width = p_.max_bracket_stops, estimate = 0.0;
  for (const Setting& lo : settings_) {
    if (lo.frames < p_.min_frames || &lo == &b) continue;
    const double assumed_db = b.at.gain_db - lo.at.gain_db;
    if (std::fabs(assumed_db) < 1e-6) continue;
    for (const Setting& hi : settings_) {
      if (hi.frames < p_.min_frames || std::fabs(hi.at.gain_db - lo.at.gain_db) > 1e-6 ||
          hi.at.exposure_us <= lo.at.exposure_us)
        continue;
      const double width = std::log2(hi.at.exposure_us / lo.at.exposure_us);
      const double m_lo = std::log2(lo.mean()), m_hi = std::log2(hi.mean());
      if (width > best_width || m_hi - m_lo < p_.min_bracket_log2 || mb < m_lo || mb > m_hi)
        continue;
      // log2 of the exposure at the bracket's gain that gives b's mean.
      const double x = std::log2(lo.at.exposure_us) + width * (mb - m_lo) / (m_hi - m_lo);
      const double known_db = 20.0 * std::log10(2.0) * (x - std::log2(b.at.exposure_us));
      if (std::fabs(known_db) < p_.min_step_db) continue;
      const double ratio = known_db / assumed_db;
      if (!std::isfinite(ratio) || ratio <= 0.0) continue;
      best_width = width;
      estimate = ratio;
    }
  }
  return estimate;
}

void GainScaleWatch::recompute() {
  estimates_.clear();
  for (const Setting& b : settings_) {
    if (b.frames < p_.min_frames) continue;
    const double e = estimate_for(b);
    if (e > 0.0) estimates_.push_back(e);
  }
  if (estimates_.size() < p_.estimates_needed) return;
  std::vector<double> sorted = estimates_;
  const double median = median_in_place(sorted.data(), sorted.size());
  const auto close = std::count_if(sorted.begin(), sorted.end(), [&](double v) {
    return std::fabs(v - median) <= 0.5 * p_.agreement * median;
  });
  if (static_cast<unsigned>(close) < p_.estimates_needed) return;
  scale_ = median;
  known_ = true;
}

}  // namespace nae
