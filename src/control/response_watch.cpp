#include "control/response_watch.hpp"

#include <algorithm>
#include <cmath>

namespace nae {

namespace {

constexpr std::size_t kGroupsKept = 6;  // enough to pair a probe with its neighbours

bool same(double a, double b, double tolerance) { return std::fabs(a - b) <= tolerance; }

}  // namespace

bool ResponseWatchParams::valid() const {
  return min_step_db > 0.0 && flat_fraction > 0.0 && flat_fraction < 1.0 && min_mean >= 0.0 &&
         max_mean > min_mean && max_clip_fraction >= 0.0 && max_clip_fraction < 1.0 &&
         exposure_quantum_us >= 0.0 &&
         confirmations >= 1 && min_frames >= 1;
}

ResponseWatch::ResponseWatch(const ResponseWatchParams& params)
    : p_(params.valid() ? params : ResponseWatchParams{}) {}

void ResponseWatch::reset() { *this = ResponseWatch(p_); }

bool ResponseWatch::informative(const ResponseSample& s) const {
  return std::isfinite(s.mean) && s.mean >= p_.min_mean && s.mean <= p_.max_mean &&
         s.high_clip_fraction <= p_.max_clip_fraction;
}

bool ResponseWatch::add(const ResponseSample& s) {
  if (!std::isfinite(s.applied.exposure_us) || !std::isfinite(s.applied.gain_db) ||
      s.applied.exposure_us <= 0.0)
    return false;
  const bool new_setting = groups_.empty() || !same_setting(groups_.back().at, s.applied);
  bool lowered = false;
  if (new_setting) {
    // The previous group is complete: compare it with the ones before it.
    if (groups_.size() >= 2) {
      const Group& done = groups_.back();
      for (std::size_t i = 0; i + 1 < groups_.size(); ++i)
        lowered = compare(groups_[i], done, i + 2 == groups_.size()) || lowered;
    }
    groups_.push_back(Group{s.applied});
    if (groups_.size() > kGroupsKept) groups_.erase(groups_.begin());
  }
  Group& g = groups_.back();
  g.mean_min = g.frames ? std::min(g.mean_min, s.mean) : s.mean;
  g.mean_max = g.frames ? std::max(g.mean_max, s.mean) : s.mean;
  g.mean_sum += s.mean;
  ++g.frames;
  g.informative = g.informative && informative(s);
  return lowered;
}

// `adjacent`: b came right after a.  A frame still showing a's setting but counted as
// b's (settle-frames too small) copies a's brightness, so a flat step between
// neighbours counts only when b's frames agree over at least min_frames frames.
bool ResponseWatch::compare(const Group& a, const Group& b, bool adjacent) {
  auto settled = [this](const Group& g) {
    return g.frames >= p_.min_frames && g.mean_max - g.mean_min < p_.flat_fraction * g.mean();
  };
  if (!a.informative || !b.informative || a.frames == 0 || b.frames == 0) return false;
  const bool flat = std::fabs(b.mean() / a.mean() - 1.0) < p_.flat_fraction;
  const double gain_step = b.at.gain_db - a.at.gain_db;
  const double exposure_step = 20.0 * std::log10(b.at.exposure_us / a.at.exposure_us);
  // One axis moved by a visible step, the other held.
  bool gain_axis;
  double lower, upper;
  if (same(exposure_step, 0.0, 0.05) && std::fabs(gain_step) >= p_.min_step_db) {
    gain_axis = true;
    lower = std::min(a.at.gain_db, b.at.gain_db);
    upper = std::max(a.at.gain_db, b.at.gain_db);
  } else if (same(gain_step, 0.0, 0.05) && std::fabs(exposure_step) >= p_.min_step_db &&
             std::fabs(b.at.exposure_us - a.at.exposure_us) >= p_.exposure_quantum_us) {
    gain_axis = false;
    lower = std::min(a.at.exposure_us, b.at.exposure_us);
    upper = std::max(a.at.exposure_us, b.at.exposure_us);
  } else {
    return false;
  }
  if (!flat) {
    double& from = gain_axis ? gain_responds_from_ : exposure_responds_from_;
    from = std::min(from, lower);
    return false;
  }
  if (adjacent && !settled(b)) return false;
  return flat_step(lower, upper, gain_axis);
}

// A flat step from `lower` to `upper`: the camera's maximum is at most about `lower`.
// Ceilings only come down, and only after `confirmations` flat steps below the current
// one; the highest lower end among them is taken, so one wrong step cannot cut deeper.
bool ResponseWatch::flat_step(double lower, double upper, bool gain_axis) {
  double& ceiling = gain_axis ? gain_ceiling_db_ : exposure_ceiling_us_;
  unsigned& count = gain_axis ? gain_flat_ : exposure_flat_;
  double& top = gain_axis ? gain_flat_top_ : exposure_flat_top_;
  if (lower >= ceiling) return false;  // already known: nothing above the ceiling is commanded
  if (lower <= (gain_axis ? gain_responds_from_ : exposure_responds_from_)) return false;
  top = count == 0 ? lower : std::max(top, lower);
  if (++count < p_.confirmations) return false;
  ceiling = top;
  count = 0;
  last_from_ = lower;
  last_to_ = upper;
  return true;
}

ControlLimits ResponseWatch::narrow(ControlLimits l) const {
  l.exposure_max_us = std::max(l.exposure_min_us, std::min(l.exposure_max_us, exposure_ceiling_us_));
  l.gain_max_db = std::max(l.gain_min_db, std::min(l.gain_max_db, gain_ceiling_db_));
  return l;
}

}  // namespace nae
