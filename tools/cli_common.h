// The subcommand registry of the `auvslam` program. Each subcommand lives in
// its own cmd_*.cc and registers itself with one line in main.cc. A
// subcommand's run function returns the process exit code (CONTRACTS.md: 0
// ok, 1 the run failed, 2 bad usage or bad input).
#ifndef AUVSLAM_TOOLS_CLI_COMMON_H_
#define AUVSLAM_TOOLS_CLI_COMMON_H_

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>

#include "datasets/status.h"

namespace auvslam {

using RunFunction = std::function<int()>;

// Adds the subcommand's options to `sub` and returns what runs it.
RunFunction AddValidateCommand(CLI::App* sub);
RunFunction AddSimulateCommand(CLI::App* sub);
RunFunction AddRunCommand(CLI::App* sub);
RunFunction AddCompareCommand(CLI::App* sub);
RunFunction AddSweepCommand(CLI::App* sub);
RunFunction AddConstraintsCommand(CLI::App* sub);
RunFunction AddPoseGraphCommand(CLI::App* sub);
RunFunction AddImportCommand(CLI::App* sub);
RunFunction AddEvalCommand(CLI::App* sub);

// Prints "auvslam <command>: <message>" to stderr and returns the exit code.
int ReportStatus(const std::string& command, const Status& status);

// Adds `--quiet` (no progress on stderr) to `sub`; the flag's value is
// read when the command runs.
std::shared_ptr<bool> AddQuietFlag(CLI::App* sub);

// Runs the program (used by main and by tests). Returns the exit code.
int RunAuvslam(int argc, const char* const* argv);

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_CLI_COMMON_H_
