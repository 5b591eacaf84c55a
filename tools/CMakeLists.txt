# tools/: the `auvslam` command line (one file per subcommand), metrics,
# comparison runs and reports. The top layer.
add_library(auvslam_tools
  batch.cc
  cli_common.cc
  cmd_compare.cc
  dataset_cache.cc
  cmd_constraints.cc
  cmd_eval.cc
  cmd_import.cc
  cmd_posegraph.cc
  cmd_run.cc
  ice_metrics.cc
  metrics.cc
  run_config.cc
  runner.cc
  staged_output.cc
  cmd_simulate.cc
  cmd_sweep.cc
  sweep.cc
  cmd_validate.cc
  constraint_scoring.cc
  progress.cc
  report.cc
  stats.cc
  svg.cc)
# Backends register themselves at static-init time: link their library whole.
# (The installed package names it auvslam::backend.)
target_link_libraries(auvslam_tools PUBLIC
                      "$<BUILD_INTERFACE:$<LINK_LIBRARY:WHOLE_ARCHIVE,auvslam_backend>>"
                      "$<INSTALL_INTERFACE:$<LINK_LIBRARY:WHOLE_ARCHIVE,auvslam::backend>>"
                      CLI11::CLI11 nlohmann_json::nlohmann_json yaml-cpp)
target_compile_definitions(auvslam_tools PUBLIC AUVSLAM_VERSION="${PROJECT_VERSION}")
auvslam_unity(auvslam_tools)

add_executable(auvslam main.cc)
target_link_libraries(auvslam PRIVATE auvslam_tools)
# The contract puts the program at build/auvslam.
set_target_properties(auvslam PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Benchmarks (figures in docs/BENCHMARKS.md).
add_executable(auvslam_matcher_bench bench/matcher_bench.cc)
target_link_libraries(auvslam_matcher_bench PRIVATE auvslam_frontend)
set_target_properties(auvslam_matcher_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
add_executable(auvslam_marginals_bench bench/marginals_bench.cc)
target_link_libraries(auvslam_marginals_bench PRIVATE auvslam_backend)
set_target_properties(auvslam_marginals_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
add_executable(auvslam_delayed_state_bench bench/delayed_state_bench.cc)
target_link_libraries(auvslam_delayed_state_bench PRIVATE auvslam_backend)
set_target_properties(auvslam_delayed_state_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
add_executable(auvslam_marginals_accuracy bench/marginals_accuracy.cc)
target_link_libraries(auvslam_marginals_accuracy PRIVATE auvslam_backend)
set_target_properties(auvslam_marginals_accuracy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

if(BUILD_TESTING)
  auvslam_test(constraint_scoring_test auvslam_tools)
  auvslam_test(dataset_cache_test auvslam_tools)
  auvslam_test(report_test auvslam_tools)
  auvslam_test(stats_test auvslam_tools)
endif()
