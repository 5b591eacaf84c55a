# Cross-module and command-line tests. Unit tests sit beside the code.
auvslam_test(cli_test auvslam_tools)
add_dependencies(cli_test auvslam)
