# Fuzz targets of every reader (tests/fuzz/README.md). With AUVSLAM_FUZZ
# (clang) each is a libFuzzer binary; otherwise it is linked to
# replay_main.cc. Either way ctest replays its corpus (corpus/NAME: seeds
# cut from the real excerpts, and every input a fuzzer once found), so the
# regression cases run in every build.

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
