#include "control/delay_watch.hpp"

#include <algorithm>
#include <cmath>

namespace nae {

bool DelayWatchParams::valid() const {
  return std::isfinite(min_step_stops) && min_step_stops > 0.0 && std::isfinite(moved_log2) &&
         moved_log2 > 0.0 && std::isfinite(stable_log2) && stable_log2 > 0.0 &&
         stable_log2 < moved_log2 && std::isfinite(min_mean) && std::isfinite(max_mean) &&
         min_mean > 0.0 && min_mean < max_mean && max_settle_frames >= 1 && max_give_ups >= 1;
}

DelayWatch::DelayWatch(const DelayWatchParams& params) : p_(params) {}

void DelayWatch::command(double step_stops, double mean_before) {
  timed_ = false;
  shown_ = false;
  last_k_ = 0;
  last_moved_ = false;
  if (give_ups_in_a_row_ >= p_.max_give_ups) return;
  if (!std::isfinite(step_stops) || std::fabs(step_stops) < p_.min_step_stops) return;
  if (!std::isfinite(mean_before) || mean_before < 0.0) return;
  // Near black neither step moves the mean enough; a clipped frame cannot get
  // brighter (it does get darker: a bright start's first step down is timed).
  if (mean_before < p_.min_mean) return;
  if (step_stops > 0.0 && mean_before > p_.max_mean) return;
  direction_ = step_stops > 0.0 ? 1.0 : -1.0;
  mean_before_ = std::max(mean_before, 0.5);
  timed_ = true;
}

bool DelayWatch::moved(double mean) const {
  if (!std::isfinite(mean)) return false;
  return direction_ * std::log2(std::max(mean, 0.5) / mean_before_) >= p_.moved_log2;
}

bool DelayWatch::frame(unsigned k, double mean) {
  if (!timed_ || shown_) return true;
  const bool now_moved = moved(mean);
  // Only consecutive frames can agree; a skipped index starts over.
  if (now_moved && last_moved_ && k == last_k_ + 1 &&
      std::fabs(std::log2(std::max(mean, 0.5) / std::max(last_mean_, 0.5))) <= p_.stable_log2) {
    shown_ = true;
    // Frame k - 1 is the first at the new level: k - 2 frames must be let pass.
    const unsigned need = k >= 2 ? std::min(k - 2, p_.max_settle_frames) : 0;
    needed_settle_ = std::max(needed_settle_, need);
    ++measurements_;
    give_ups_in_a_row_ = 0;
    return true;
  }
  last_k_ = k;
  last_mean_ = mean;
  last_moved_ = now_moved;
  return false;
}

void DelayWatch::give_up() {
  if (!waiting()) return;
  timed_ = false;
  ++give_ups_in_a_row_;
}

void DelayWatch::reset() { *this = DelayWatch(p_); }

}  // namespace nae
