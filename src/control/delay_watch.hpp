// Measures how many frames a camera takes to show a command, from the frames.
//
// Sources without per-frame reports are attributed by counting: the frames captured
// after a command, minus `settle-frames`, are taken as showing it.  A webcam whose
// sensor and pipeline take longer than that gets frames of the old setting scored as
// the new one (the uvcvideo VM test with a camera delay of 5 frames fails so; issue
// 16 asks for settle defaults from measured delays).  Measured here: after a command
// that changes exposure x gain by at least `min_step_stops`, the first frame whose
// mean has moved in the commanded direction by `moved_log2` and whose successor
// agrees with it (within `stable_log2`: the new level, not a frame exposed across
// the change) is the first frame that shows the command.  Brightness rises with
// exposure x gain whatever the tone curve (ResponseWatch relies on the same), so a
// step of a stop or more moves the mean of any frame that is neither black nor
// clipped.  Pure: no I/O.
#pragma once

namespace nae {

struct DelayWatchParams {
  // Commands that are timed: |log2(exposure x gain ratio)| at least this.
  double min_step_stops = 1.0;
  // A frame shows the command once its mean moved by this much (log2) from the mean
  // before the command, in the commanded direction: 0.2 is 15 %, far above the frame
  // mean's noise, and below what one stop gives after an sRGB curve (about 0.45).
  double moved_log2 = 0.2;
  // The frame after it agrees within this (log2): the new level is reached.
  double stable_log2 = 0.1;
  // The mean before the command must be able to move (8-bit codes): not black, and
  // not clipped for a step up.  Just above a black level (16 in limited range) a
  // one-stop step moves the mean by less than moved_log2; such a command waits
  // max_wait_frames and is given up, which costs frames, not attribution.
  double min_mean = 12.0;
  double max_mean = 240.0;
  // Frames beyond the settle count to wait for the image before giving up on a
  // command (a silent clamp shows no change at all; ResponseWatch learns those).
  unsigned max_wait_frames = 8;
  // Largest settle count this may ask for.
  unsigned max_settle_frames = 30;
  // After this many timed commands in a row never showed, commands are no longer
  // timed (each cost max_wait_frames; the camera or scene does not show steps).
  unsigned max_give_ups = 3;

  bool valid() const;
};

class DelayWatch {
 public:
  explicit DelayWatch(const DelayWatchParams& params = {});

  // A command was applied: `step_stops` = log2 of its exposure x gain over the one
  // in effect before; `mean_before` = the mean of the last frame before it (negative:
  // unknown, the command is not timed).
  void command(double step_stops, double mean_before);
  // The k-th frame captured after the command (k = 1, 2, ...).  Returns true when
  // the command is not timed or its frames have shown it.
  bool frame(unsigned k, double mean);
  // The command in flight is timed and its frames have not shown it yet.
  bool waiting() const { return timed_ && !shown_; }
  // Gives up on the command in flight (it never showed); nothing is learned.
  void give_up();
  // Frames to let pass after a command so that the first frame counted shows it:
  // the largest (first showing frame - 1) measured; 0 while nothing was measured.
  unsigned needed_settle() const { return needed_settle_; }
  unsigned measurements() const { return measurements_; }
  const DelayWatchParams& params() const { return p_; }
  // Forgets everything (new camera).
  void reset();

 private:
  bool moved(double mean) const;

  DelayWatchParams p_;
  bool timed_ = false;
  bool shown_ = false;
  double direction_ = 0.0;  // +1 brighter, -1 darker
  double mean_before_ = 0.0;
  unsigned last_k_ = 0;
  double last_mean_ = 0.0;
  bool last_moved_ = false;
  unsigned needed_settle_ = 0;
  unsigned measurements_ = 0;
  unsigned give_ups_in_a_row_ = 0;
};

}  // namespace nae
