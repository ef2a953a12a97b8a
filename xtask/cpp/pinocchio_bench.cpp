// Pinocchio side of `cargo xtask bench --vs pinocchio`.
//
// Usage: pinocchio_bench MODEL_FILE [--check-only] [--quick]
//
// MODEL_FILE is written by xtask from the fmc model (fmc_kinematics::Chain of
// fixtures/robots/powercube.toml): one line per revolute joint with its placement in the
// parent joint frame (fmc's fixed transform with the joint offset folded in, so the joint
// frame is fmc's link frame), its axis, and the link's mass, centre of mass and inertia
// about the centre of mass (link frame); then gravity and the test state q, qd, qdd, tau.
//
// Output: JSON lines on stdout.
//   {"check":"NAME","rows":R,"cols":C,"values":[row-major]}  results at the test state
//   {"row":"NAME","median_ns":..,"batches":..,"calls_per_batch":..,"what":".."}  timings
//
// Timing: each row is warmed up, then calibrated so one batch takes a fixed time, then
// run as B batches; the row's result is the median over batches of the mean time per call
// (the statistic criterion reports as "median" for fmc). Inputs cycle through a small set
// of perturbed states so no call can be hoisted out of the loop, and each result is fed
// to an optimisation barrier.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace pin = pinocchio;

namespace {

// Keeps `value` (and everything it points to) alive and opaque to the optimiser.
template <typename T>
inline void do_not_optimize(const T& value) {
  asm volatile("" : : "r,m"(value) : "memory");
}

inline void clobber_memory() { asm volatile("" : : : "memory"); }

struct Input {
  std::vector<pin::SE3> placements;
  std::vector<Eigen::Vector3d> axes;
  std::vector<pin::Inertia> inertias;
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
  Eigen::VectorXd q, qd, qdd, tau;
};

[[noreturn]] void fail(const std::string& msg) {
  std::fprintf(stderr, "pinocchio_bench: %s\n", msg.c_str());
  std::exit(2);
}

Eigen::VectorXd read_vector(std::istringstream& in, const std::string& key) {
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  if (v.empty()) fail("no values after `" + key + "`");
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) out[static_cast<Eigen::Index>(i)] = v[i];
  return out;
}

Input read_input(const char* path) {
  std::ifstream file(path);
  if (!file) fail(std::string("cannot open model file ") + path);
  Input in;
  std::string line;
  while (std::getline(file, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "joint") {
      // joint NAME R00 R01 R02 R10 R11 R12 R20 R21 R22 tx ty tz ax ay az
      //       mass cx cy cz I00 I01 I02 I10 I11 I12 I20 I21 I22
      std::string name;
      ls >> name;
      double v[28];
      for (double& x : v) {
        if (!(ls >> x)) fail("joint line too short: " + line);
      }
      Eigen::Matrix3d r;
      r << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
      Eigen::Vector3d t(v[9], v[10], v[11]);
      Eigen::Vector3d axis(v[12], v[13], v[14]);
      double mass = v[15];
      Eigen::Vector3d com(v[16], v[17], v[18]);
      Eigen::Matrix3d inertia;
      inertia << v[19], v[20], v[21], v[22], v[23], v[24], v[25], v[26], v[27];
      in.placements.emplace_back(r, t);
      in.axes.push_back(axis);
      in.inertias.emplace_back(mass, com, inertia);
    } else if (key == "gravity") {
      Eigen::VectorXd g = read_vector(ls, key);
      if (g.size() != 3) fail("gravity needs 3 values");
      in.gravity = g;
    } else if (key == "q") {
      in.q = read_vector(ls, key);
    } else if (key == "qd") {
      in.qd = read_vector(ls, key);
    } else if (key == "qdd") {
      in.qdd = read_vector(ls, key);
    } else if (key == "tau") {
      in.tau = read_vector(ls, key);
    } else {
      fail("unknown key `" + key + "` in model file");
    }
  }
  const auto n = static_cast<Eigen::Index>(in.placements.size());
  if (n == 0) fail("model file has no joints");
  if (in.q.size() != n || in.qd.size() != n || in.qdd.size() != n || in.tau.size() != n)
    fail("q, qd, qdd and tau must have one value per joint");
  return in;
}

pin::Model build_model(const Input& in) {
  pin::Model model;
  pin::JointIndex parent = 0;
  for (std::size_t i = 0; i < in.placements.size(); ++i) {
    const Eigen::Vector3d& a = in.axes[i];
    const std::string name = "joint" + std::to_string(i + 1);
    pin::JointIndex id;
    if (a.x() == 0.0 && a.y() == 0.0 && a.z() == 1.0) {
      id = model.addJoint(parent, pin::JointModelRZ(), in.placements[i], name);
    } else {
      id = model.addJoint(parent, pin::JointModelRevoluteUnaligned(a), in.placements[i], name);
    }
    model.appendBodyToJoint(id, in.inertias[i], pin::SE3::Identity());
    parent = id;
  }
  model.gravity.linear(in.gravity);
  return model;
}

void print_check(const char* name, const Eigen::MatrixXd& m) {
  std::printf("{\"check\":\"%s\",\"rows\":%ld,\"cols\":%ld,\"values\":[", name,
              static_cast<long>(m.rows()), static_cast<long>(m.cols()));
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      std::printf("%s%.17g", (r == 0 && c == 0) ? "" : ",", m(r, c));
    }
  }
  std::printf("]}\n");
}

// The last joint's Jacobian in LOCAL_WORLD_ALIGNED components from its LOCAL Jacobian
// and its placement oMi: both the linear and the angular rows are rotated to the world.
void local_to_world_aligned(const pin::SE3& oMi, const pin::Data::Matrix6x& local,
                            pin::Data::Matrix6x& out) {
  out.topRows<3>().noalias() = oMi.rotation() * local.topRows<3>();
  out.bottomRows<3>().noalias() = oMi.rotation() * local.bottomRows<3>();
}

using Clock = std::chrono::steady_clock;

struct Timing {
  double median_ns;
  int batches;
  long calls_per_batch;
};

template <typename F>
double time_calls(F& f, long calls) {
  const auto t0 = Clock::now();
  for (long i = 0; i < calls; ++i) f(i);
  const auto t1 = Clock::now();
  return std::chrono::duration<double, std::nano>(t1 - t0).count();
}

template <typename F>
Timing time_row(F f, bool quick) {
  const int batches = quick ? 50 : 200;
  const double batch_ns = quick ? 4e6 : 5e6;  // 0.2 s or 1 s of measurement per row
  // Warm-up (caches, branch predictors, CPU frequency) and calibration.
  long calls = 16;
  double elapsed = time_calls(f, calls);
  while (elapsed < 2e7) {  // at least 20 ms of warm-up
    calls *= 2;
    elapsed = time_calls(f, calls);
  }
  const double per_call = elapsed / static_cast<double>(calls);
  const long per_batch = std::max(1L, static_cast<long>(batch_ns / per_call));
  std::vector<double> means;
  means.reserve(static_cast<std::size_t>(batches));
  for (int b = 0; b < batches; ++b) {
    means.push_back(time_calls(f, per_batch) / static_cast<double>(per_batch));
  }
  std::sort(means.begin(), means.end());
  const std::size_t m = means.size();
  const double median = (m % 2 == 1) ? means[m / 2] : 0.5 * (means[m / 2 - 1] + means[m / 2]);
  return Timing{median, batches, per_batch};
}

void print_row(const char* name, const char* what, const Timing& t) {
  std::printf(
      "{\"row\":\"%s\",\"median_ns\":%.4f,\"batches\":%d,\"calls_per_batch\":%ld,"
      "\"what\":\"%s\"}\n",
      name, t.median_ns, t.batches, t.calls_per_batch, what);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) fail("usage: pinocchio_bench MODEL_FILE [--check-only] [--quick]");
  bool check_only = false;
  bool quick = false;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--check-only") == 0) {
      check_only = true;
    } else if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else {
      fail(std::string("unknown option ") + argv[i]);
    }
  }
  const Input in = read_input(argv[1]);
  const pin::Model model = build_model(in);
  pin::Data data(model);
  const pin::JointIndex tip = static_cast<pin::JointIndex>(model.njoints - 1);
  const Eigen::Index nv = model.nv;

  // ---- Correctness at the test state ----
  pin::forwardKinematics(model, data, in.q);
  {
    const pin::SE3& m = data.oMi[tip];
    Eigen::MatrixXd pose(3, 4);
    pose.leftCols<3>() = m.rotation();
    pose.col(3) = m.translation();
    print_check("pose", pose);
  }
  pin::Data::Matrix6x j_all = pin::Data::Matrix6x::Zero(6, nv);
  pin::computeJointJacobians(model, data, in.q);
  pin::getJointJacobian(model, data, tip, pin::LOCAL_WORLD_ALIGNED, j_all);
  print_check("jacobian", j_all);
  {
    pin::Data::Matrix6x j_local = pin::Data::Matrix6x::Zero(6, nv);
    pin::Data::Matrix6x j_single = pin::Data::Matrix6x::Zero(6, nv);
    pin::forwardKinematics(model, data, in.q);
    pin::computeJointJacobian(model, data, in.q, tip, j_local);
    local_to_world_aligned(data.oMi[tip], j_local, j_single);
    print_check("jacobian_single", j_single);
  }
  print_check("rnea", pin::rnea(model, data, in.q, in.qd, in.qdd));
  {
    pin::crba(model, data, in.q);
    Eigen::MatrixXd mass = data.M;
    mass.triangularView<Eigen::StrictlyLower>() = mass.transpose().triangularView<Eigen::StrictlyLower>();
    print_check("crba", mass);
  }
  print_check("aba", pin::aba(model, data, in.q, in.qd, in.tau));
  {
    pin::crba(model, data, in.q);
    pin::nonLinearEffects(model, data, in.q, in.qd);
    pin::cholesky::decompose(model, data);
    Eigen::VectorXd qdd = in.tau - data.nle;
    pin::cholesky::solve(model, data, qdd);
    print_check("crba_cholesky", qdd);
  }
  // Joint-torque regressor: nv x 10 nbodies, link parameters [m, m c, I about the joint
  // frame origin] in each joint frame (Inertia::toDynamicParameters order).
  print_check("regressor", pin::computeJointTorqueRegressor(model, data, in.q, in.qd, in.qdd));
  std::fflush(stdout);
  if (check_only) return 0;

  // ---- Timing ----
  // Eight states perturbed by up to ~1e-6 rad (rad/s, N m) around the test state, cycled
  // through so that every call sees different inputs.
  constexpr int kStates = 8;
  std::vector<Eigen::VectorXd> qs, qds, qdds, taus;
  for (int k = 0; k < kStates; ++k) {
    const double e = 1e-7 * k;
    qs.push_back(in.q.array() + e);
    qds.push_back(in.qd.array() - e);
    qdds.push_back(in.qdd.array() + e);
    taus.push_back(in.tau.array() + e);
  }
  pin::Data::Matrix6x j_out = pin::Data::Matrix6x::Zero(6, nv);
  pin::Data::Matrix6x j_local = pin::Data::Matrix6x::Zero(6, nv);
  Eigen::VectorXd qdd_out(nv);

  print_row("fk", "forwardKinematics(q)", time_row([&](long i) {
              pin::forwardKinematics(model, data, qs[i & (kStates - 1)]);
              do_not_optimize(data.oMi[tip].translation()[0]);
              clobber_memory();
            }, quick));
  print_row("jacobians_all", "computeJointJacobians(q) (FK + every joint's Jacobian)",
            time_row([&](long i) {
              const auto& j = pin::computeJointJacobians(model, data, qs[i & (kStates - 1)]);
              do_not_optimize(j(0, 0));
              clobber_memory();
            }, quick));
  print_row("jacobians_all_get",
            "computeJointJacobians(q) + getJointJacobian(tip, LOCAL_WORLD_ALIGNED)",
            time_row([&](long i) {
              pin::computeJointJacobians(model, data, qs[i & (kStates - 1)]);
              pin::getJointJacobian(model, data, tip, pin::LOCAL_WORLD_ALIGNED, j_out);
              do_not_optimize(j_out(0, 0));
              clobber_memory();
            }, quick));
  print_row("fk_joint_jacobian",
            "forwardKinematics(q) + computeJointJacobian(q, tip) (LOCAL) + rotation to "
            "LOCAL_WORLD_ALIGNED",
            time_row([&](long i) {
              const Eigen::VectorXd& q = qs[i & (kStates - 1)];
              pin::forwardKinematics(model, data, q);
              pin::computeJointJacobian(model, data, q, tip, j_local);
              local_to_world_aligned(data.oMi[tip], j_local, j_out);
              do_not_optimize(j_out(0, 0));
              clobber_memory();
            }, quick));
  print_row("rnea", "rnea(q, v, a)", time_row([&](long i) {
              const int k = static_cast<int>(i & (kStates - 1));
              const auto& tau = pin::rnea(model, data, qs[k], qds[k], qdds[k]);
              do_not_optimize(tau[0]);
              clobber_memory();
            }, quick));
  print_row("crba", "crba(q) (upper triangle of M)", time_row([&](long i) {
              const auto& m = pin::crba(model, data, qs[i & (kStates - 1)]);
              do_not_optimize(m(0, 0));
              clobber_memory();
            }, quick));
  print_row("aba", "aba(q, v, tau)", time_row([&](long i) {
              const int k = static_cast<int>(i & (kStates - 1));
              const auto& a = pin::aba(model, data, qs[k], qds[k], taus[k]);
              do_not_optimize(a[0]);
              clobber_memory();
            }, quick));
  print_row("crba_cholesky",
            "crba(q) + nonLinearEffects(q, v) + cholesky::decompose + cholesky::solve",
            time_row([&](long i) {
              const int k = static_cast<int>(i & (kStates - 1));
              pin::crba(model, data, qs[k]);
              pin::nonLinearEffects(model, data, qs[k], qds[k]);
              pin::cholesky::decompose(model, data);
              qdd_out = taus[k] - data.nle;
              pin::cholesky::solve(model, data, qdd_out);
              do_not_optimize(qdd_out[0]);
              clobber_memory();
            }, quick));
  print_row("regressor", "computeJointTorqueRegressor(q, v, a)", time_row([&](long i) {
              const int k = static_cast<int>(i & (kStates - 1));
              const auto& y = pin::computeJointTorqueRegressor(model, data, qs[k], qds[k], qdds[k]);
              do_not_optimize(y(0, 0));
              clobber_memory();
            }, quick));
  return 0;
}
