# frontend/: navigation EKF, grids, scan matchers, loop-closure constraints,
# map registration error. Depends on filters/ (and so datasets/).
add_library(auvslam_frontend INTERFACE)
target_link_libraries(auvslam_frontend INTERFACE auvslam_filters)
