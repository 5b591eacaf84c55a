# filters/: reusable estimation pieces (EKF/EIF/UKF steps, particle sets and
# resampling, GP regression). Depends on datasets/ only.
add_library(auvslam_filters INTERFACE)
target_link_libraries(auvslam_filters INTERFACE auvslam_datasets)
