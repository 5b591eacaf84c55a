# datasets/: core types (time, SE(2)/SE(3), sensor records), dataset format
# v1 (manifest, stream files, merged reader, atomic writer, validation) and
# strict YAML config. The bottom layer: depends on third-party libraries only.
add_library(auvslam_datasets
  dataset.cc
  esri_grid.cc
  lie.cc
  manifest.cc
  number_format.cc
  raster.cc
  stream_io.cc
  tum.cc
  yaml_config.cc
  sim/heightfield.cc
  sim/path.cc
  sim/simulator.cc
  sim/world2d.cc
  importers/binary_record.cc
  importers/carmen.cc
  importers/goats.cc
  importers/gsf.cc
  importers/importers.cc
  importers/mat5.cc
  importers/plaza.cc
  importers/stpere.cc
  importers/survey.cc
  importers/utm.cc
  importers/victoria.cc
  importers/xtf.cc)
target_include_directories(auvslam_datasets PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include>)
find_package(ZLIB REQUIRED)
# GeographicLib (Debian libgeographiclib-dev ships no CMake package config):
# the library and its headers, as an imported target.
find_library(GEOGRAPHICLIB_LIBRARY GeographicLib REQUIRED)
find_path(GEOGRAPHICLIB_INCLUDE_DIR GeographicLib/UTMUPS.hpp REQUIRED)
target_include_directories(auvslam_datasets SYSTEM PRIVATE
  ${GEOGRAPHICLIB_INCLUDE_DIR})
target_link_libraries(auvslam_datasets PUBLIC Eigen3::Eigen yaml-cpp ZLIB::ZLIB
  PRIVATE ${GEOGRAPHICLIB_LIBRARY}
  # GDAL: rasters in (raster.h), GeoTIFF maps out. Private, but the static
  # library carries it to its users (auvslamConfig.cmake finds it again).
  GDAL::GDAL)
target_compile_definitions(auvslam_datasets PRIVATE
  AUVSLAM_TERRAIN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/terrains")
auvslam_unity(auvslam_datasets)
# EndsWith (manifest.cc) and kDeg (sim/simulator.cc) are defined again here.
set_source_files_properties(sim/heightfield.cc importers/stpere.cc
  PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

if(BUILD_TESTING)
  auvslam_test(lie_test auvslam_datasets)
  auvslam_test(dataset_test auvslam_datasets)
  auvslam_test(tum_test auvslam_datasets)
  auvslam_test(esri_grid_test auvslam_datasets)
  auvslam_test(raster_test auvslam_datasets GDAL::GDAL)
  auvslam_test(yaml_config_test auvslam_datasets)
  auvslam_test(parallel_test auvslam_datasets)
  auvslam_test(planar_pose_test auvslam_datasets)
  add_subdirectory(sim)
endif()

# The generator of the bundled sample dataset (datasets/samples/mini-survey).
add_executable(auvslam_make_sample samples/make_sample.cc)
target_link_libraries(auvslam_make_sample PRIVATE auvslam_datasets)
set_target_properties(auvslam_make_sample PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
