# backend/: the one SLAM backend interface, the registry, and one folder per
# family. Depends on frontend/. Backends register themselves (one line in
# their .cc), so the library is linked whole (see tools/CMakeLists.txt).
add_library(auvslam_backend STATIC
  backend.cc
  dr/dr_backend.cc
  ekf/delayed_state_backend.cc
  ekf/delayed_state_model.cc
  ekf/ekf_slam_backend.cc
  ekf/landmark_ekf_backend.cc
  posegraph/costs.cc
  posegraph/incremental.cc
  posegraph/initialization.cc
  posegraph/marginalization.cc
  posegraph/marginals.cc
  posegraph/certificate.cc
  posegraph/chordal_newton.cc
  posegraph/posegraph_backend.cc
  posegraph/pose_graph.cc
  posegraph/pose_graph_solver.cc
  rbpf/dp_grid_map.cc
  rbpf/dp_occupancy_map.cc
  rbpf/ice_motion.cc
  rbpf/iceberg_backend.cc
  rbpf/lineage_filter.cc
  rbpf/particle_history.cc
  rbpf/rbpf_filter.cc
  rbpf/rbpf_grid_backend.cc
  rbpf/rbpf_occ_backend.cc
  rbpf/rbpf_traj_backend.cc
  rbpf/scan_match_proposal.cc
  rbpf/trajectory_map.cc)
target_link_libraries(auvslam_backend PUBLIC auvslam_frontend Ceres::ceres)
auvslam_unity(auvslam_backend)

if(BUILD_TESTING)
  add_subdirectory(ekf)
  add_subdirectory(posegraph)
  add_subdirectory(rbpf)
endif()
