// The auvslam program of this build, run from a test: `auvslam ARGS` through
// the shell, with stderr folded into stdout. AUVSLAM_BINARY_DIR is the build
// directory (set for every test program by auvslam_test).
#ifndef AUVSLAM_TESTS_CLI_RUNNER_H_
#define AUVSLAM_TESTS_CLI_RUNNER_H_

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace auvslam {

struct CliRun {
  int code = -1;    // exit code; -1 when it did not exit normally
  std::string out;  // stdout and stderr together
};

inline CliRun RunAuvslam(const std::string& args) {
  const std::string cmd =
      std::string(AUVSLAM_BINARY_DIR) + "/auvslam " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (const size_t n = fread(buf, 1, sizeof(buf), p)) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace auvslam

#endif  // AUVSLAM_TESTS_CLI_RUNNER_H_
