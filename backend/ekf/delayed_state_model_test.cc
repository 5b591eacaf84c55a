#include "backend/ekf/delayed_state_model.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "datasets/random.h"
#include "datasets/se2.h"

namespace auvslam {
namespace {

constexpr double kDeg = M_PI / 180;

NavigationErrorOptions AllErrors() {
  NavigationErrorOptions o;
  o.heading_bias_std_deg = 0.5;
  o.compass_deviation_std_deg = 0.3;
  o.dvl_scale_std = 0.01;
  o.heading_gm_std_deg = 0.2;
  o.heading_gm_tau_s = 300;
  return o;
}

Eigen::MatrixXd RandomCovariance(Rng* rng, int n, double scale) {
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n * n; ++i) A(i / n, i % n) = rng->Gaussian(0, scale);
  return A * A.transpose() / n +
         1e-3 * scale * scale * Eigen::MatrixXd::Identity(n, n);
}

// The state after one prediction (the mean map; P does not enter it).
Eigen::VectorXd Predicted(const DelayedStateLayout& l,
                          const DelayedStateStep& s, Eigen::VectorXd x) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(x.size(), x.size());
  PredictDelayedState(l, s, &x, &P);
  return x;
}

// The mean map's Jacobian by central differences (yaw differences wrapped).
Eigen::MatrixXd NumericJacobian(const DelayedStateLayout& l,
                                const DelayedStateStep& s,
                                const Eigen::VectorXd& x) {
  const int n = static_cast<int>(x.size());
  Eigen::MatrixXd A(n, n);
  const double eps = 1e-6;
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXd xp = x, xm = x;
    xp(j) += eps;
    xm(j) -= eps;
    Eigen::VectorXd d = Predicted(l, s, xp) - Predicted(l, s, xm);
    for (int k = l.poses + 2; k < n; k += 3) d(k) = WrapAngle(d(k));
    A.col(j) = d / (2 * eps);
  }
  return A;
}

// PredictDelayedState is affine in P: P' = A P A^T + Q with A the mean
// map's Jacobian, for every error state (constant, Gauss-Markov, the
// scale), the gyro bias and the poses, with and without a heading reading.
TEST(DelayedStateModel, CovariancePredictionUsesTheMeanMapsJacobian) {
  Rng rng(3);
  NavigationErrorOptions scale_only;
  scale_only.dvl_scale_std = 0.01;
  // The DVL velocity error with all the others, and alone.
  NavigationErrorOptions all_and_velocity = AllErrors(), velocity_only;
  all_and_velocity.dvl_gm_std_mps = velocity_only.dvl_gm_std_mps = 0.05;
  all_and_velocity.dvl_gm_tau_s = velocity_only.dvl_gm_tau_s = 200;
  // The range model's states (which the prediction leaves to their own
  // Gauss-Markov decay).
  DelayedStateRanges ranges;
  ranges.num_beacons = 2;
  ranges.scale_std = 0.02;
  ranges.bias_std_m = 2;
  ranges.beacons.beacon_position_std_m = 2;
  ranges.beacons.beacon_range_gm_std_m = 1;
  ranges.beacons.beacon_range_gm_tau_s = 100;
  struct Case {
    double gyro_std_radps;
    NavigationErrorOptions errors;
    bool heading_reading;
    DelayedStateRanges ranges = {};
  };
  const Case cases[] = {{0, AllErrors(), true},
                        {1e-4, scale_only, false},
                        {0, NavigationErrorOptions(), true},
                        {1e-4, NavigationErrorOptions(), false},
                        {0, all_and_velocity, true},
                        {1e-4, velocity_only, false},
                        {0, all_and_velocity, true, ranges}};
  for (const Case& cs : cases) {
    const DelayedStateLayout l =
        DelayedStateLayout::Make(cs.gyro_std_radps, 600, cs.errors, cs.ranges);
    const int first_range_state =
        l.range_scale >= 0 ? l.range_scale : l.poses;
    const int n = l.poses + 9;  // two keyframes and the current pose
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd x(n);
      const Eigen::VectorXd prior = l.PriorVariances();
      for (int i = 0; i < l.poses; ++i)
        x(i) = rng.Gaussian(0, 3 * std::sqrt(prior(i)));
      for (int i = l.poses; i < n; ++i)
        x(i) = (i - l.poses) % 3 == 2 ? rng.Uniform(-2.5, 2.5)
                                      : rng.Gaussian(0, 50);
      DelayedStateStep s;
      s.increment.t_from = Time::FromSeconds(10);
      s.increment.t_to = Time::FromSeconds(10 + rng.Uniform(0.5, 3));
      s.increment.delta =
          SE2(rng.Gaussian(1, 0.5), rng.Gaussian(0, 0.3), rng.Gaussian(0, 0.1));
      s.increment.covariance = RandomCovariance(&rng, 4, 0.05);
      if (cs.heading_reading) {
        s.yaw_obs_rad = rng.Uniform(-2.5, 2.5);
        s.yaw_std_rad = 0.01;
      }
      const Eigen::MatrixXd A = NumericJacobian(l, s, x);
      const Eigen::MatrixXd P = RandomCovariance(&rng, n, 0.1);
      Eigen::VectorXd x0 = x, x1 = x;
      Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(n, n), P1 = P;
      PredictDelayedState(l, s, &x0, &Q);
      PredictDelayedState(l, s, &x1, &P1);
      const Eigen::MatrixXd expected = A * P * A.transpose() + Q;
      EXPECT_LT((P1 - expected).norm(), 1e-6 * (1 + expected.norm()))
          << "case with " << l.poses << " leading states, trial " << trial;
      // Every error state moves the current pose: the heading errors its
      // yaw through the reading, the scale and the velocity error its
      // position.
      const int c = n - 3;
      for (int j = 0; j < first_range_state; ++j) {
        if (j == l.slow && !cs.heading_reading) continue;
        EXPECT_GT(A.block(c, j, 3, 1).norm(), 1e-6) << "state " << j;
      }
    }
  }
}

// A lawnmower (legs of 150 m east and west, 25 m apart, joined by
// semicircles; 1 m/s, one increment a second) with known navigation
// errors: the heading reads psi = yaw + b(psi), the DVL (1 + s) x the
// displacement + dt v, v a Gauss-Markov process per body axis (std
// `v_std_mps`, correlation time `v_tau_s`; 0: none).
struct Lawnmower {
  std::vector<Eigen::Vector3d> truth;  // [x, y, yaw] at each step's end
  std::vector<DelayedStateStep> steps;
  double start_psi = 0;
};

double SensorHeading(const NavigationErrorDraw& e, double yaw) {
  double psi = yaw;  // psi = yaw + b(psi), by fixed-point iteration
  for (int it = 0; it < 5; ++it)
    psi = yaw + e.HeadingError(NavigationErrorDraw::Basis(psi));
  return psi;
}

Lawnmower MakeLawnmower(const NavigationErrorDraw& e, int legs, Rng* rng,
                        double v_std_mps = 0, double v_tau_s = 300) {
  std::vector<double> yaw_rates;
  for (int leg = 0; leg < legs; ++leg) {
    yaw_rates.insert(yaw_rates.end(), 150, 0.0);
    if (leg + 1 < legs)
      yaw_rates.insert(yaw_rates.end(), 39, (leg % 2 ? -M_PI : M_PI) / 39);
  }
  const double sd = 0.02, syaw = 0.001, sread = 0.02 * kDeg;
  Lawnmower m;
  Eigen::Vector3d p(0, 0, 0);
  m.start_psi = SensorHeading(e, 0) + rng->Gaussian(0, sread);
  double psi = SensorHeading(e, 0);
  Eigen::Vector2d v = Eigen::Vector2d::Zero();
  if (v_std_mps > 0)
    v << rng->Gaussian(0, v_std_mps), rng->Gaussian(0, v_std_mps);
  const double phi_v = std::exp(-1 / v_tau_s);
  for (size_t k = 0; k < yaw_rates.size(); ++k) {
    const double w = yaw_rates[k], speed = w == 0 ? 1.0 : 12.5 * std::abs(w);
    Eigen::Vector3d q = p;
    q.head<2>() +=
        speed * Eigen::Vector2d(std::cos(p(2) + w / 2), std::sin(p(2) + w / 2));
    q(2) = WrapAngle(p(2) + w);
    DelayedStateStep s;
    s.increment.t_from = Time::FromSeconds(static_cast<double>(k));
    s.increment.t_to = Time::FromSeconds(static_cast<double>(k + 1));
    const Eigen::Vector2d body =
        Eigen::Rotation2Dd(-p(2)) * (q - p).head<2>() * (1 + e.scale) + v;
    if (v_std_mps > 0)
      for (int i = 0; i < 2; ++i)
        v(i) = phi_v * v(i) +
               rng->Gaussian(0, v_std_mps * std::sqrt(1 - phi_v * phi_v));
    const double psi_next = SensorHeading(e, q(2));
    s.increment.delta =
        SE2(body.x() + rng->Gaussian(0, sd), body.y() + rng->Gaussian(0, sd),
            WrapAngle(psi_next - psi) + rng->Gaussian(0, syaw));
    s.increment.covariance =
        Eigen::Vector4d(sd * sd, sd * sd, 1e-6, syaw * syaw).asDiagonal();
    s.yaw_obs_rad = psi_next + rng->Gaussian(0, sread);
    s.yaw_std_rad = sread;
    m.truth.push_back(q);
    m.steps.push_back(s);
    p = q;
    psi = psi_next;
  }
  return m;
}

struct ToyRun {
  Eigen::VectorXd x;
  Eigen::MatrixXd P;
  double position_rms_m = 0;
  int closures_used = 0;
};

// The filter over the lawnmower: a keyframe every 5 s; every 10 s from
// the second leg on, a loop closure (the true relative pose plus noise) to
// the nearest keyframe at least 100 s older within 30 m.
ToyRun RunToy(const Lawnmower& m, const NavigationErrorOptions& errors,
              Rng* rng) {
  const DelayedStateLayout l = DelayedStateLayout::Make(0, 3600, errors);
  ToyRun r;
  r.x = Eigen::VectorXd::Zero(l.poses + 3);
  r.x(l.poses + 2) = m.start_psi;
  r.P = Eigen::MatrixXd::Zero(l.poses + 3, l.poses + 3);
  r.P.topLeftCorner(l.poses, l.poses) = l.PriorVariances().asDiagonal();
  if (l.has_heading_errors())
    ObserveAbsoluteHeading(l, l.poses, m.start_psi, 0.0, &r.x, &r.P);
  std::vector<int> kf_step = {-1};  // the step each keyframe was cloned at
  CloneCurrentPose(&r.x, &r.P);
  const Eigen::Vector3d start(0, 0, 0);
  const double sz = 0.05, syaw = 0.1 * kDeg;
  const Eigen::Matrix3d R =
      Eigen::Vector3d(sz * sz, sz * sz, syaw * syaw).asDiagonal();
  double sum = 0;
  for (size_t k = 0; k < m.steps.size(); ++k) {
    PredictDelayedState(l, m.steps[k], &r.x, &r.P);
    const Eigen::Vector3d& t = m.truth[k];
    if (k % 10 == 9 && k > 200) {
      int best = -1;
      double bd = 30;
      for (size_t j = 0; j < kf_step.size(); ++j) {
        const Eigen::Vector3d& a = kf_step[j] < 0 ? start : m.truth[kf_step[j]];
        const double d = (a - t).head<2>().norm();
        if (static_cast<int>(k) - kf_step[j] >= 100 && d < bd) bd = d, best = j;
      }
      if (best >= 0) {
        const Eigen::Vector3d& a =
            kf_step[best] < 0 ? start : m.truth[kf_step[best]];
        const SE2 rel = SE2(a(0), a(1), a(2)).inverse() * SE2(t(0), t(1), t(2));
        const Eigen::Vector3d z(rel.x() + rng->Gaussian(0, sz),
                                rel.y() + rng->Gaussian(0, sz),
                                rel.yaw() + rng->Gaussian(0, syaw));
        const KalmanUpdateResult u =
            UpdateWithRelativePose(l, l.poses + 3 * best, z, R,
                                   ChiSquareQuantile(3, 0.999), &r.x, &r.P);
        r.closures_used += u.applied;
      }
    }
    const int c = static_cast<int>(r.x.size()) - 3;
    sum += (r.x.segment<2>(c) - t.head<2>()).squaredNorm();
    if (k % 5 == 4) {
      CloneCurrentPose(&r.x, &r.P);
      kf_step.push_back(static_cast<int>(k));
    }
  }
  r.position_rms_m = std::sqrt(sum / m.steps.size());
  return r;
}

// Loop closures (true relative poses) observe the DVL scale factor and, on
// east and west legs, the deviation term C (b = A + C + E heading east,
// A - C + E west); the bias A shifts every heading reading alike, the
// start's included, so relative poses cannot see it and it keeps its
// prior. The estimates fall within 3 sigma, the covariance stays
// symmetric positive semi-definite, and the position error is lower than
// without the states.
TEST(DelayedStateModel, LoopClosuresEstimateTheScaleAndDeviation) {
  NavigationErrorDraw truth;
  truth.heading = {0.6 * kDeg, 0, 0.4 * kDeg, 0, 0};
  truth.scale = 0.012;
  Rng rng(11);
  const Lawnmower m = MakeLawnmower(truth, 6, &rng);
  NavigationErrorOptions errors = AllErrors();
  errors.heading_gm_std_deg = 0;
  Rng r1(5), r2(5);
  const ToyRun with = RunToy(m, errors, &r1);
  const ToyRun without = RunToy(m, NavigationErrorOptions(), &r2);
  const DelayedStateLayout l = DelayedStateLayout::Make(0, 3600, errors);
  ASSERT_EQ(l.heading_terms.size(), 5u);
  const int a = l.heading, cdev = l.heading + 2, s = l.scale;
  auto sigma = [&](int i) { return std::sqrt(with.P(i, i)); };
  EXPECT_LT(std::abs(with.x(s) - truth.scale), 3 * sigma(s));
  EXPECT_LT(sigma(s), 0.3 * errors.dvl_scale_std);
  EXPECT_LT(std::abs(with.x(cdev) - truth.heading[2]), 3 * sigma(cdev));
  EXPECT_LT(sigma(cdev), 0.5 * errors.compass_deviation_std_deg * kDeg);
  EXPECT_LT(std::abs(with.x(a) - truth.heading[0]), 3 * sigma(a));
  EXPECT_GT(with.closures_used, 40);
  EXPECT_LT(with.position_rms_m, 0.7 * without.position_rms_m)
      << with.position_rms_m << " vs " << without.position_rms_m;
  EXPECT_LT((with.P - with.P.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::VectorXd ev =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(with.P).eigenvalues();
  EXPECT_GT(ev.minCoeff(), -1e-9 * ev.maxCoeff());
}

// Position fixes (std `fix_std_m`, every `every` steps; 0: none) on the
// lawnmower, no loop closures: the position RMS error and the mean NEES
// of the current [x, y] per dof over the run.
struct FixRun {
  double position_rms_m = 0, nees_per_dof = 0;
  int fixes_used = 0;
};
FixRun RunWithFixes(const Lawnmower& m, const NavigationErrorOptions& errors,
                    double fix_std_m, int every, Rng* rng) {
  const DelayedStateLayout l = DelayedStateLayout::Make(0, 3600, errors);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(l.poses + 3);
  x(l.poses + 2) = m.start_psi;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(l.poses + 3, l.poses + 3);
  P.topLeftCorner(l.poses, l.poses) = l.PriorVariances().asDiagonal();
  CloneCurrentPose(&x, &P);
  const Eigen::Matrix2d R =
      Eigen::Matrix2d::Identity() * fix_std_m * fix_std_m;
  FixRun r;
  double sum = 0, nees = 0;
  for (size_t k = 0; k < m.steps.size(); ++k) {
    PredictDelayedState(l, m.steps[k], &x, &P);
    if (k % 5 == 4) CloneCurrentPose(&x, &P);
    const Eigen::Vector2d t = m.truth[k].head<2>();
    if (fix_std_m > 0 && static_cast<int>(k % every) == every - 1) {
      const Eigen::Vector2d z(t.x() + rng->Gaussian(0, fix_std_m),
                              t.y() + rng->Gaussian(0, fix_std_m));
      r.fixes_used += UpdateWithPositionFix(l, z, R,
                                            ChiSquareQuantile(2, 0.999), &x, &P)
                          .applied;
    }
    const int c = static_cast<int>(x.size()) - 3;
    const Eigen::Vector2d e = x.segment<2>(c) - t;
    sum += e.squaredNorm();
    nees += e.dot(P.block<2, 2>(c, c).inverse() * e) / 2;
  }
  r.position_rms_m = std::sqrt(sum / m.steps.size());
  r.nees_per_dof = nees / m.steps.size();
  return r;
}

// A DVL whose slowly varying velocity error (3 cm/s, 300 s) and scale
// error make dead reckoning drift by metres: with the velocity-error
// states, position fixes (1 m, every 30 s) pull the track back (position
// error under half of dead reckoning's on every realisation), every fix
// passes the gate, and the covariance covers the error (the NEES per dof,
// averaged over realisations, within the 95 % band of its mean), where
// the filter without the states, fed the same fixes, is overconfident.
TEST(DelayedStateModel, PositionFixesCorrectTheDvlVelocityError) {
  const double sv = 0.03, tau = 300;
  NavigationErrorOptions errors;
  errors.dvl_scale_std = 0.005;
  errors.dvl_gm_std_mps = sv;
  errors.dvl_gm_tau_s = tau;
  NavigationErrorOptions scale_only;
  scale_only.dvl_scale_std = 0.005;
  const int seeds = 8;
  double nees = 0, nees_without = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    Rng rng(100 + seed);
    NavigationErrorDraw truth;
    truth.scale = rng.Gaussian(0, errors.dvl_scale_std);
    const Lawnmower m = MakeLawnmower(truth, 6, &rng, sv, tau);
    Rng r1(seed), r2(seed), r3(seed);
    const FixRun fixed = RunWithFixes(m, errors, 1.0, 30, &r1);
    const FixRun dr = RunWithFixes(m, errors, 0.0, 30, &r2);
    const FixRun without = RunWithFixes(m, scale_only, 1.0, 30, &r3);
    EXPECT_LT(fixed.position_rms_m, 0.5 * dr.position_rms_m)
        << "seed " << seed << ": " << fixed.position_rms_m << " vs "
        << dr.position_rms_m;
    EXPECT_EQ(fixed.fixes_used, static_cast<int>(m.steps.size()) / 30);
    nees += fixed.nees_per_dof / seeds;
    nees_without += without.nees_per_dof / seeds;
  }
  EXPECT_GT(nees, 0.6);
  EXPECT_LT(nees, 1.5);
  EXPECT_GT(nees_without, 2 * nees);
}

// LBL ranges (std 0.5 m, one every 10 s, to three beacons in turn) on the
// lawnmower with the velocity error above, the beacons off their surveyed
// positions by `survey_error` and their ranges off by a slowly varying
// error (1 m, 600 s) and a scale of 1.003 with an offset of 0.4 m:
// the position RMS error and the NEES of [x, y] per dof, averaged.
FixRun RunWithRanges(const Lawnmower& m, const NavigationErrorOptions& errors,
                     const DelayedStateRanges& ranges, bool use_ranges,
                     const std::array<Eigen::Vector2d, 3>& survey_error,
                     Rng* rng) {
  const DelayedStateLayout l =
      DelayedStateLayout::Make(0, 3600, errors, ranges);
  const std::array<Eigen::Vector3d, 3> beacons = {
      Eigen::Vector3d(-50, -30, 20), Eigen::Vector3d(200, -30, 20),
      Eigen::Vector3d(75, 180, 20)};
  Eigen::VectorXd x = Eigen::VectorXd::Zero(l.poses + 3);
  x(l.poses + 2) = m.start_psi;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(l.poses + 3, l.poses + 3);
  P.topLeftCorner(l.poses, l.poses) = l.PriorVariances().asDiagonal();
  CloneCurrentPose(&x, &P);
  const double sr = 0.5, sg = 1.0, phi = std::exp(-1 / 600.0);
  std::array<double, 3> e;
  for (double& v : e) v = rng->Gaussian(0, sg);
  FixRun r;
  double sum = 0, nees = 0;
  for (size_t k = 0; k < m.steps.size(); ++k) {
    PredictDelayedState(l, m.steps[k], &x, &P);
    if (k % 5 == 4) CloneCurrentPose(&x, &P);
    for (double& v : e)
      v = phi * v + rng->Gaussian(0, sg * std::sqrt(1 - phi * phi));
    const Eigen::Vector2d t = m.truth[k].head<2>();
    if (use_ranges && k % 10 == 9) {
      const int b = static_cast<int>(k / 10) % 3;
      Eigen::Vector3d d(t.x(), t.y(), 0);
      d -= beacons[b];
      d.head<2>() -= survey_error[b];
      const double z = 1.003 * d.norm() + 0.4 + e[b] + rng->Gaussian(0, sr);
      r.fixes_used += UpdateWithRange(l, b, beacons[b], 0.0, z, sr, false,
                                      ChiSquareQuantile(1, 0.999),
                                      ChiSquareQuantile(1, 0.95), &x, &P)
                          .applied;
    }
    const int c = static_cast<int>(x.size()) - 3;
    const Eigen::Vector2d err = x.segment<2>(c) - t;
    sum += err.squaredNorm();
    nees += err.dot(P.block<2, 2>(c, c).inverse() * err) / 2;
  }
  r.position_rms_m = std::sqrt(sum / m.steps.size());
  r.nees_per_dof = nees / m.steps.size();
  return r;
}

// With the beacons' survey and range errors as states, the ranges pull
// the drifting track back (below dead reckoning's position error on every
// realisation, under half of it on average; the survey errors bound what
// ranges can do) and the covariance covers the error (NEES per
// dof, averaged over realisations, in band); without the beacon states
// (the range scale and offset only) the same ranges leave the filter
// overconfident.
TEST(DelayedStateModel, LblRangesWithBeaconErrorStates) {
  const double sv = 0.03, tau = 300;
  NavigationErrorOptions errors;
  errors.dvl_gm_std_mps = sv;
  errors.dvl_gm_tau_s = tau;
  DelayedStateRanges ranges;
  ranges.num_beacons = 3;
  ranges.scale_std = 0.02;
  ranges.bias_std_m = 2;
  DelayedStateRanges with_beacons = ranges;
  with_beacons.beacons.beacon_position_std_m = 2;
  with_beacons.beacons.beacon_range_gm_std_m = 1;
  with_beacons.beacons.beacon_range_gm_tau_s = 600;
  const int seeds = 6;
  double nees = 0, nees_without = 0, rms = 0, rms_dr = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    Rng rng(200 + seed);
    const Lawnmower m = MakeLawnmower(NavigationErrorDraw(), 6, &rng, sv, tau);
    std::array<Eigen::Vector2d, 3> survey;
    for (auto& d : survey) d << rng.Gaussian(0, 2), rng.Gaussian(0, 2);
    Rng r1(seed), r2(seed), r3(seed);
    const FixRun with = RunWithRanges(m, errors, with_beacons, true, survey, &r1);
    const FixRun dr = RunWithRanges(m, errors, with_beacons, false, survey, &r2);
    const FixRun without = RunWithRanges(m, errors, ranges, true, survey, &r3);
    EXPECT_LT(with.position_rms_m, dr.position_rms_m) << "seed " << seed;
    EXPECT_GT(with.fixes_used, 100);  // of 109 ranges
    rms += with.position_rms_m / seeds;
    rms_dr += dr.position_rms_m / seeds;
    nees += with.nees_per_dof / seeds;
    nees_without += without.nees_per_dof / seeds;
  }
  EXPECT_LT(rms, 0.5 * rms_dr) << rms << " vs " << rms_dr;
  EXPECT_GT(nees, 0.6);
  EXPECT_LT(nees, 1.5);
  EXPECT_GT(nees_without, 2 * nees);
}

}  // namespace
}  // namespace auvslam
