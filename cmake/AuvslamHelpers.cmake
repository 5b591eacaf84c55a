# auvslam_test(NAME LIBS...): one GoogleTest executable from NAME.cc in the
# current folder, linked to LIBS, registered with ctest (one ctest entry per
# TEST so the summary line counts individual tests).
find_package(GTest REQUIRED)
include(GoogleTest)

function(auvslam_test name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    AUVSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AUVSLAM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 600)
endfunction()
