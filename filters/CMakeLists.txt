# filters/: reusable estimation pieces (EKF/EIF/UKF steps, particle sets and
# resampling, GP regression). Depends on datasets/ only.
add_library(auvslam_filters ancestry_tree.cc data_association.cc gp.cc kalman.cc particles.cc unscented.cc)
target_link_libraries(auvslam_filters PUBLIC auvslam_datasets ${CHOLMOD_LIBRARY})
target_include_directories(auvslam_filters PUBLIC ${CHOLMOD_INCLUDE_DIR})
auvslam_unity(auvslam_filters)

if(BUILD_TESTING)
  auvslam_test(kalman_test auvslam_filters)
  auvslam_test(data_association_test auvslam_filters)
  auvslam_test(particles_test auvslam_filters)
  auvslam_test(unscented_test auvslam_filters)
  auvslam_test(gp_test auvslam_filters)
endif()
