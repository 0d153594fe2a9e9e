#include "graspvision/cli/progress.h"

#include <unistd.h>

#include <cstdio>
#include <iostream>

namespace graspvision::cli {

ProgressBar::ProgressBar(std::string title, bool quiet)
    : title_(std::move(title)), quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0), start_(std::chrono::steady_clock::now()) {}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Update(int done, int total, const std::string& label) {
  if (quiet_ || total <= 0) return;
  const double frac = static_cast<double>(done) / total;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double eta = done > 0 ? elapsed / done * (total - done) : 0.0;
  char tail[160];
  std::snprintf(tail, sizeof tail, " %4d/%-4d %5.1fs, ~%.0fs left  %s", done, total, elapsed, eta, label.c_str());
  if (tty_) {
    const int width = 30;
    const int filled = static_cast<int>(frac * width + 0.5);
    std::cerr << "\r" << title_ << " [" << std::string(filled, '#') << std::string(width - filled, '.') << "]" << tail
              << "\033[K" << std::flush;
  } else {
    const int decile = static_cast<int>(frac * 10);
    if (decile != last_decile_) {
      last_decile_ = decile;
      std::cerr << title_ << ":" << tail << std::endl;
    }
  }
}

void ProgressBar::Finish() {
  if (finished_ || quiet_) return;
  finished_ = true;
  if (tty_) std::cerr << std::endl;
}

}  // namespace graspvision::cli
