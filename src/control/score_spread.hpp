// Online estimate of the metric score's frame-to-frame spread (standard deviation at one
// fixed setting): pooled over every setting measured more than once, with a prior worth
// a few degrees of freedom so the first ties are judged before any repeat exists.  The
// spread depends on resolution and content (about 0.02 at 160x120 on our procedural
// scenes, 0.05 at 320x240 on HDR desk scenes: issue 15), so it is measured, not fixed.
#pragma once

namespace nae {

class ScoreSpread {
 public:
  // prior_sd: spread assumed before any repeat; prior_dof: its weight in degrees of freedom.
  explicit ScoreSpread(double prior_sd = 0.03, double prior_dof = 2.0);

  // One group of repeated measurements at one setting, given by its sample count, mean
  // and sum of squared deviations from that mean (n < 2 adds nothing).
  void add_group(unsigned n, double sum_sq_dev);
  // Standard deviation of one frame's score.
  double sd() const;
  // Standard error of the difference of two averages of n1 and n2 frames.
  double difference_sd(unsigned n1, unsigned n2) const;
  double dof() const { return dof_; }  // measured degrees of freedom
  void reset();

 private:
  double prior_sd_;
  double prior_dof_;
  double sum_sq_ = 0.0;
  double dof_ = 0.0;
};

}  // namespace nae
