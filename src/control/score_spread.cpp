#include "control/score_spread.hpp"

#include <algorithm>
#include <cmath>

namespace nae {

ScoreSpread::ScoreSpread(double prior_sd, double prior_dof)
    : prior_sd_(std::isfinite(prior_sd) && prior_sd > 0.0 ? prior_sd : 0.03),
      prior_dof_(std::isfinite(prior_dof) && prior_dof > 0.0 ? prior_dof : 2.0) {}

void ScoreSpread::add_group(unsigned n, double sum_sq_dev) {
  if (n < 2 || !std::isfinite(sum_sq_dev) || sum_sq_dev < 0.0) return;
  sum_sq_ += sum_sq_dev;
  dof_ += static_cast<double>(n - 1);
}

double ScoreSpread::sd() const {
  // Pooled variance, the prior counting as prior_dof_ degrees of freedom.
  const double var = (sum_sq_ + prior_dof_ * prior_sd_ * prior_sd_) / (dof_ + prior_dof_);
  return std::sqrt(std::max(0.0, var));
}

double ScoreSpread::difference_sd(unsigned n1, unsigned n2) const {
  const double a = 1.0 / std::max(1u, n1), b = 1.0 / std::max(1u, n2);
  return sd() * std::sqrt(a + b);
}

void ScoreSpread::reset() {
  sum_sq_ = 0.0;
  dof_ = 0.0;
}

}  // namespace nae
