# Cross-module and command-line tests. Unit tests sit beside the code.
auvslam_test(cli_test auvslam_tools)
add_dependencies(cli_test auvslam)
auvslam_test(importers_test auvslam_datasets)
auvslam_test(run_test auvslam_tools)
add_dependencies(run_test auvslam)
auvslam_test(pipeline_test auvslam_tools)
auvslam_test(posegraph_cli_test auvslam_tools)
add_dependencies(posegraph_cli_test auvslam)
