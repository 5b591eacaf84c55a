# backend/: the one SLAM backend interface, a registry, and one folder per
# family (ekf/, rbpf/, posegraph/). Depends on frontend/.
add_library(auvslam_backend INTERFACE)
target_link_libraries(auvslam_backend INTERFACE auvslam_frontend)
