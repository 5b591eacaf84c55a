#include "tools/batch.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <map>

#include "tools/dataset_cache.h"
#include "tools/progress.h"
#include "tools/staged_output.h"

namespace auvslam {

int ExecuteRun(const PlannedRun& run) {
  RunOutcome outcome;
  const Status s = RunToDirectory(run.request, run.out_dir, &outcome);
  if (!s.ok()) {
    std::fprintf(stderr, "auvslam run %s: %s\n", run.label.c_str(),
                 s.message().c_str());
    return s.ExitCode();
  }
  return 0;
}

std::vector<int> ExecuteRuns(const std::vector<PlannedRun>& runs, int jobs,
                             const std::string& label) {
  std::vector<int> codes(runs.size(), 1);
  std::map<pid_t, size_t> running;
  Progress progress(label);
  size_t next = 0, done = 0;
  auto status_text = [&]() {
    std::string what =
        std::to_string(done) + "/" + std::to_string(runs.size()) + " done";
    if (!running.empty())
      what += ", running " + runs[running.begin()->second].label;
    return what;
  };
  progress.Update(0, status_text());
  while (done < runs.size()) {
    while (next < runs.size() &&
           static_cast<int>(running.size()) < std::max(1, jobs)) {
      std::fflush(nullptr);
      const pid_t pid = fork();
      if (pid == 0) {
        const int fd = ::open(runs[next].log_path.c_str(),
                              O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
          ::dup2(fd, STDERR_FILENO);
          ::dup2(fd, STDOUT_FILENO);
          ::close(fd);
        }
        std::fflush(nullptr);
        _exit(ExecuteRun(runs[next]));
      }
      if (pid < 0) {
        codes[next] = 1;
        ++done;
      } else {
        running[pid] = next;
      }
      ++next;
    }
    int wstatus = 0;
    const pid_t pid = waitpid(-1, &wstatus, 0);
    if (pid < 0) break;
    auto it = running.find(pid);
    if (it == running.end()) continue;
    codes[it->second] = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 1;
    running.erase(it);
    ++done;
    progress.Update(static_cast<double>(done) / runs.size(), status_text());
  }
  progress.Done();
  return codes;
}

namespace fs = std::filesystem;

bool ResumeStaging(const fs::path& staging, const std::string& id) {
  std::error_code ec;
  std::string old;
  const fs::path id_file = staging / "request.id";
  if (!ReadFileBytes(id_file.string(), &old).ok() || old != id) {
    for (const auto& e : fs::directory_iterator(staging, ec))
      fs::remove_all(e.path(), ec);
    WriteFileAtomically(id_file.string(), id);
    return false;
  }
  std::vector<fs::path> stale;
  for (auto it = fs::recursive_directory_iterator(staging, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec))
    if (IsStagingName(it->path().filename().string()) ||
        IsPartialOutputDir(it->path()))
      stale.push_back(it->path()), it.disable_recursion_pending();
  for (const fs::path& p : stale) fs::remove_all(p, ec);
  return true;
}

std::vector<int> ExecuteUnfinishedRuns(const std::vector<PlannedRun>& runs,
                                       int jobs, const std::string& label,
                                       const std::string& resumed_out) {
  std::vector<PlannedRun> todo;
  std::vector<size_t> index;
  std::error_code ec;
  for (size_t k = 0; k < runs.size(); ++k)
    if (!fs::exists(fs::path(runs[k].out_dir) / "metrics.json", ec))
      todo.push_back(runs[k]), index.push_back(k);
  if (!resumed_out.empty())
    std::fprintf(stderr, "%s: resuming %s: %zu of %zu runs already complete\n",
                 label.c_str(), resumed_out.c_str(), runs.size() - todo.size(),
                 runs.size());
  std::vector<int> codes(runs.size(), 0);
  const std::vector<int> ran = ExecuteRuns(todo, jobs, label);
  for (size_t k = 0; k < todo.size(); ++k) codes[index[k]] = ran[k];
  return codes;
}

void FinishResumableStaging(const fs::path& staging) {
  std::error_code ec;
  fs::remove(staging / "request.id", ec);
}

}  // namespace auvslam
