// Cost of the delayed-state EKF's steps (backend/ekf/delayed_state_model.h,
// `ekf-delayed`) against the number of keyframe clones in its state: one
// prediction over a DR increment, one clone (state augmentation), one
// position fix, one LBL range and one loop closure, each on a state of
// [the error states of tools/configs/errors-ahrs.yaml with four beacons,
// K keyframes, the current pose] with a random positive-definite
// covariance. Median CPU time of the process (user + system: page faults
// of a grown matrix included; robust to a loaded machine, unlike wall
// time) over the repeats, ms.
// Usage: auvslam_delayed_state_bench [K1,K2,...=300,1000,2300] [repeats=7]
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "backend/ekf/delayed_state_model.h"
#include "datasets/random.h"

using namespace auvslam;

namespace {

double MedianMs(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double CpuMs() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

template <class F>
double TimeMs(F&& f) {
  const double t0 = CpuMs();
  f();
  return CpuMs() - t0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> keyframes = {300, 1000, 2300};
  if (argc > 1) {
    keyframes.clear();
    std::stringstream ss(argv[1]);
    for (std::string s; std::getline(ss, s, ',');) keyframes.push_back(std::stoi(s));
  }
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 7;
  NavigationErrorOptions errors;  // errors-ahrs.yaml's ekf-delayed section
  errors.heading_bias_std_deg = 0.36;
  errors.compass_deviation_std_deg = 0.15;
  errors.dvl_scale_std = 0.003;
  errors.heading_gm_std_deg = 0.2;
  errors.dvl_gm_std_mps = 0.003;
  DelayedStateRanges ranges;
  ranges.num_beacons = 4;
  ranges.scale_std = 0.02;
  ranges.bias_std_m = 2;
  ranges.beacons.beacon_position_std_m = 2;
  ranges.beacons.beacon_range_gm_std_m = 1;
  const DelayedStateLayout l = DelayedStateLayout::Make(0, 3600, errors, ranges);
  std::printf("| keyframes | state | predict | clone | fix | range | loop closure |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  Rng rng(1);
  for (int k : keyframes) {
    const int n = l.poses + 3 * (k + 1);
    // A random covariance of rank ~n, cheap to make: diagonal plus a
    // low-rank part (the costs do not depend on the values).
    Eigen::MatrixXd B(n, 8);
    for (int i = 0; i < n * 8; ++i) B(i % n, i / n) = rng.Gaussian(0, 0.1);
    Eigen::MatrixXd P0 = B * B.transpose();
    P0.diagonal().array() += 0.01;
    Eigen::VectorXd x0 = Eigen::VectorXd::Zero(n);
    for (int i = l.poses; i < n; ++i) x0(i) = rng.Gaussian(0, 50);
    DelayedStateStep step;
    step.increment.t_from = Time::FromSeconds(0);
    step.increment.t_to = Time::FromSeconds(0.5);
    step.increment.delta = SE2(0.5, 0.01, 0.001);
    step.increment.covariance =
        Eigen::Vector4d(1e-4, 1e-4, 1e-6, 1e-8).asDiagonal();
    step.yaw_obs_rad = 0.1;
    step.yaw_std_rad = 0.001;
    std::vector<double> predict, clone, fix, range, closure;
    for (int r = 0; r < repeats; ++r) {
      Eigen::VectorXd x = x0;
      Eigen::MatrixXd P = P0;
      predict.push_back(TimeMs([&] { PredictDelayedState(l, step, &x, &P); }));
      fix.push_back(TimeMs([&] {
        UpdateWithPositionFix(l, x.tail<3>().head<2>() + Eigen::Vector2d(1, 1),
                              Eigen::Matrix2d::Identity(), 0, &x, &P);
      }));
      range.push_back(TimeMs([&] {
        UpdateWithRange(l, 1, Eigen::Vector3d(100, 100, 30), 10, 150, 0.5,
                        false, 0, 0, &x, &P);
      }));
      closure.push_back(TimeMs([&] {
        UpdateWithRelativePose(l, l.poses, Eigen::Vector3d(1, 1, 0.01),
                               Eigen::Matrix3d::Identity() * 0.01, 0, &x, &P);
      }));
      clone.push_back(TimeMs([&] { CloneCurrentPose(&x, &P); }));
    }
    std::printf("| %d | %d | %.3f | %.1f | %.1f | %.1f | %.1f |\n", k, n,
                MedianMs(predict), MedianMs(clone), MedianMs(fix),
                MedianMs(range), MedianMs(closure));
    std::fflush(stdout);
  }
  return 0;
}
