// Progress of a long command on stderr. On a terminal: a bar rewritten in
// place (on the first call, then at most every 0.1 s) with the time left
// (or elapsed, below 1 %). Otherwise (a log, a pipe): nothing while it
// runs, then one final line at Done() with the last fraction, step and the
// elapsed time. Quiet: nothing at all (the commands' --quiet).
#ifndef AUVSLAM_TOOLS_PROGRESS_H_
#define AUVSLAM_TOOLS_PROGRESS_H_

#include <chrono>
#include <string>

namespace auvslam {

class Progress {
 public:
  explicit Progress(std::string label, bool quiet = false);
  // fraction in [0, 1]; `what` names the current step.
  void Update(double fraction, const std::string& what);
  // Ends the bar's line (terminal) or prints the final line (otherwise);
  // nothing if Update was never called.
  void Done();

 private:
  std::string label_;
  bool quiet_;
  bool tty_;
  bool updated_ = false;  // Update was called
  bool drawn_ = false;    // the bar was drawn (terminal)
  double fraction_ = 0;
  std::string what_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_PROGRESS_H_
