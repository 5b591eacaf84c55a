# Fuzz targets of every reader (tests/fuzz/README.md). With AUVSLAM_FUZZ
# (clang) each is a libFuzzer binary; otherwise it is linked to
# replay_main.cc. Either way ctest replays its corpus (corpus/NAME: seeds
# cut from the real excerpts, and every input a fuzzer once found), so the
# regression cases run in every build.

# Coverage feedback comes from the readers' own sources: only they are
# built with -fsanitize=fuzzer-no-link, so that the numerical code the rest
# of the test suite runs in the same build is not slowed by it.
if(AUVSLAM_FUZZ)
  set(reader_sources
    datasets/dataset.cc datasets/esri_grid.cc datasets/manifest.cc
    datasets/number_format.cc datasets/stream_io.cc datasets/tum.cc
    datasets/yaml_config.cc datasets/sim/simulator.cc
    datasets/importers/carmen.cc datasets/importers/goats.cc
    datasets/importers/importers.cc datasets/importers/mat5.cc
    datasets/importers/plaza.cc datasets/importers/stpere.cc
    datasets/importers/victoria.cc
    frontend/constraints_io.cc backend/posegraph/pose_graph.cc
    tools/run_config.cc tools/sweep.cc)
  list(TRANSFORM reader_sources PREPEND ${PROJECT_SOURCE_DIR}/)
  set_source_files_properties(${reader_sources}
    TARGET_DIRECTORY auvslam_datasets auvslam_frontend auvslam_backend
                     auvslam_tools
    PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endif()

# auvslam_fuzz(NAME SOURCE LIBS...): target fuzz_NAME and its replay test.
function(auvslam_fuzz name source)
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_compile_definitions(fuzz_${name} PRIVATE
    AUVSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(AUVSLAM_FUZZ)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set(replay_args -runs=0)
  else()
    target_sources(fuzz_${name} PRIVATE replay_main.cc)
    set(replay_args "")
  endif()
  set_target_properties(fuzz_${name} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  add_test(NAME fuzz_replay.${name}
           COMMAND fuzz_${name} ${replay_args}
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz_replay.${name} PROPERTIES TIMEOUT 300)
endfunction()

auvslam_fuzz(manifest manifest_fuzz.cc auvslam_datasets)
auvslam_fuzz(stream stream_fuzz.cc auvslam_datasets)
auvslam_fuzz(tum tum_fuzz.cc auvslam_datasets)
auvslam_fuzz(esri_grid esri_grid_fuzz.cc auvslam_datasets)
auvslam_fuzz(mat5 mat5_fuzz.cc auvslam_datasets)
auvslam_fuzz(scenario scenario_fuzz.cc auvslam_datasets)
auvslam_fuzz(constraints constraints_fuzz.cc auvslam_frontend)
auvslam_fuzz(posegraph posegraph_fuzz.cc auvslam_backend)
auvslam_fuzz(run_config run_config_fuzz.cc auvslam_tools)
auvslam_fuzz(sweep sweep_fuzz.cc auvslam_tools)
foreach(format goats victoria carmen carmen-gzip plaza stpere)
  string(REPLACE "-" "_" name "import_${format}")
  auvslam_fuzz(${name} import_fuzz.cc auvslam_datasets)
  target_compile_definitions(fuzz_${name} PRIVATE
    AUVSLAM_FUZZ_FORMAT="${format}")
endforeach()
