# A backend in its own repository, built against an installed auvslam:
#   cmake --install build --prefix ~/opt/auvslam
#   cmake -S examples/out_of_tree_backend -B out/example -DCMAKE_PREFIX_PATH=~/opt/auvslam
#   cmake --build out/example
#   out/example/auvslam_example run --dataset DIR --backend fix-reset --out OUT
cmake_minimum_required(VERSION 3.24)
project(auvslam_out_of_tree_backend LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(auvslam 0.1 REQUIRED)
# The program is auvslam's own command line with one more backend: the
# backend's AUVSLAM_REGISTER_BACKEND line registers it at static-init time,
# and auvslam::tools brings every built-in backend (linked whole).
add_executable(auvslam_example main.cc fix_reset_backend.cc)
target_link_libraries(auvslam_example PRIVATE auvslam::tools)
