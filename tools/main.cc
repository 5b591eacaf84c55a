#include "tools/cli_common.h"

int main(int argc, char** argv) { return auvslam::RunAuvslam(argc, argv); }
