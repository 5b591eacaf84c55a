# `cmake --install BUILD [--prefix DIR]`: the layer libraries, their headers
# (include/datasets, include/filters, ...), the `auvslam` program and the
# package files, so that another project's
#   find_package(auvslam REQUIRED)
#   target_link_libraries(app PRIVATE auvslam::backend)   # or ::tools, ...
# builds against it (examples/out_of_tree_backend). The same auvslam::NAME
# targets exist in-tree (aliases), for a project that adds this one as a
# subdirectory.
include(CMakePackageConfigHelpers)
include(GNUInstallDirs)

set(_auvslam_layers datasets filters frontend backend tools)
foreach(layer IN LISTS _auvslam_layers)
  set_target_properties(auvslam_${layer} PROPERTIES EXPORT_NAME ${layer})
  add_library(auvslam::${layer} ALIAS auvslam_${layer})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${layer}/
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${layer}
          FILES_MATCHING PATTERN "*.h"
          PATTERN "testing" EXCLUDE PATTERN "bench" EXCLUDE)
endforeach()
install(TARGETS auvslam_datasets auvslam_filters auvslam_frontend
                auvslam_backend auvslam_tools
        EXPORT auvslamTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS auvslam RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

set(_auvslam_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/auvslam)
install(EXPORT auvslamTargets NAMESPACE auvslam::
        DESTINATION ${_auvslam_cmake_dir})
configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/auvslamConfig.cmake.in
  ${PROJECT_BINARY_DIR}/auvslamConfig.cmake
  INSTALL_DESTINATION ${_auvslam_cmake_dir})
write_basic_package_version_file(
  ${PROJECT_BINARY_DIR}/auvslamConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/auvslamConfig.cmake
              ${PROJECT_BINARY_DIR}/auvslamConfigVersion.cmake
        DESTINATION ${_auvslam_cmake_dir})
