// Progress for long work, on stderr. On a terminal: one bar redrawn in place
// ("[#######.....]  45/150  illumination 3"); in a log (not a TTY): a plain line at every 10 %,
// so CI logs stay short. Library code reports progress through a callback; this is the CLI side.
#pragma once

#include <chrono>
#include <string>

namespace graspvision::cli {

class ProgressBar {
 public:
  explicit ProgressBar(std::string title, bool quiet = false);
  ~ProgressBar();
  // done of total items finished; label says what is running now.
  void Update(int done, int total, const std::string& label);
  void Finish();

 private:
  std::string title_;
  bool quiet_;
  bool tty_;
  bool finished_ = false;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace graspvision::cli
