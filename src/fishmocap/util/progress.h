// Progress of long work, shown on stderr: a bar with rate and time remaining
// on a terminal, plain periodic lines otherwise, nothing when quiet.
#pragma once

#include <cstdint>
#include <string>

#include "fishmocap/util/timer.h"

namespace fishmocap {

class Progress {
 public:
  // total: number of work items (> 0); label: what is counted ("frames").
  Progress(std::string label, int64_t total, bool quiet = false);
  ~Progress();
  // Marks `count` more items done; redraws at most 10 times a second.
  void Advance(int64_t count = 1);
  // Draws the final state and ends the line. Called by the destructor too.
  void Finish();

 private:
  void Draw(bool final_draw);

  std::string label_;
  int64_t total_;
  int64_t done_ = 0;
  bool quiet_;
  bool terminal_;
  bool finished_ = false;
  double last_draw_seconds_ = -1.0;
  Timer timer_;
};

}  // namespace fishmocap
