# auvslam_test(NAME LIBS...): one GoogleTest executable from NAME.cc in the
# current folder, linked to LIBS, registered with ctest (one ctest entry per
# TEST so the summary line counts individual tests).
find_package(GTest REQUIRED)
include(GoogleTest)

function(auvslam_test name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    AUVSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AUVSLAM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 600)
endfunction()

# auvslam_unity(TARGET): with AUVSLAM_UNITY_BUILD, TARGET compiles as unity
# translation units of up to AUVSLAM_UNITY_BATCH sources each (CMake
# UNITY_BUILD): what a library's files share (Eigen's kernels, the standard
# containers, Ceres) is parsed, instantiated and optimised once per batch
# rather than once per file. A source that cannot share a translation unit
# (a name of its anonymous namespace clashes with another file's) is marked
# SKIP_UNITY_BUILD_INCLUSION beside its library.
function(auvslam_unity target)
  if(AUVSLAM_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES
      UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${AUVSLAM_UNITY_BATCH})
  endif()
endfunction()
