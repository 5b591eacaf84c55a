// Terminal progress for long runs: a bar rewritten in place on a terminal,
// a line every 10 % otherwise (logs stay short). Writes to stderr.
#ifndef AUVSLAM_TOOLS_PROGRESS_H_
#define AUVSLAM_TOOLS_PROGRESS_H_

#include <chrono>
#include <string>

namespace auvslam {

class Progress {
 public:
  explicit Progress(std::string label);
  // fraction in [0, 1]; `what` names the current step.
  void Update(double fraction, const std::string& what);
  void Done();

 private:
  std::string label_;
  bool tty_;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_PROGRESS_H_
