// The `auvslam` command line, with the backends linked into this program
// (fix_reset_backend.cc) registered beside the built-in ones.
#include "tools/cli_common.h"

int main(int argc, char** argv) { return auvslam::RunAuvslam(argc, argv); }
