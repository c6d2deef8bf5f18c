// Times Pinocchio's kernels on one URDF file for bench/pinocchio/compare.py.
//
// Usage: probe URDF STATES BATCHES CALLS [KERNEL[:VARIANT]]   (KERNEL: time that one only;
// VARIANT: of a kernel with two conventions, 0 = LOCAL or 1 = WORLD alone)
// STATES: one state per line, 5 nv numbers: q, qdot, v, a, tau (the file of kernel_times).
// Prints one line per kernel: the kernel name, then the time of each batch in ns per call.
// Kernels (Pinocchio 4.1 API): crba (the faster of the LOCAL and WORLD conventions, per
// batch), computeCoriolisMatrix, rnea (with qdot as the velocity), computeGeneralizedGravity,
// computeJointTorqueRegressor, aba (the faster convention, per batch), and slotine_li_2rnea:
// the Slotine-Li torque M(q) a + C(q, qdot) v + g(q) with the Christoffel C, which Pinocchio
// has no kernel for, in the fewest Pinocchio calls we know: C(q, qdot) v = G(qdot, v) with G
// the symmetric bilinear form of the Christoffel symbols and G(x, x) = C(q, x) x, so by
// polarisation, G(qdot, v) = (G(qdot + v, qdot + v) - G(qdot - v, qdot - v)) / 4, and
//   tau = 2 rnea(q, (qdot + v) / (2 sqrt 2), a) - rnea(q, (qdot - v) / 2, a).
// Before timing, the probe checks that composition against crba, computeCoriolisMatrix and
// computeGeneralizedGravity on the first state (relative 1e-10) and exits with 3 if it fails.
//
// Built with -DPROBE_WITH_IORAC and linked with iorac's static library (libiorac_ffi.a), the
// probe also takes IORAC_KERNEL (a kernel name of kernel_times: crba, coriolis_christoffel,
// coriolis_body_jacobian, rnea, slotine_li, gravity, regressor, forward_dynamics) after
// KERNEL and times the two in one process, batch by batch in turn (iorac first in even
// batches, Pinocchio first in odd ones), through iorac's C interface on the same URDF file
// and states: a drift of the host's speed then falls on both sides of each pair of batches.
// It prints the Pinocchio line and then "iorac:IORAC_KERNEL t1 t2 ...".
#include <chrono>
#include <cmath>
#include <functional>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/regressor.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/multibody.hpp"
#include "pinocchio/parsers/urdf.hpp"

#ifdef PROBE_WITH_IORAC
#include "iorac.h"
#endif

namespace pin = pinocchio;
using Vector = Eigen::VectorXd;

struct State {
  Vector q, qdot, v, a, tau;
};

static std::vector<State> read_states(const std::string &path, int nv) {
  std::ifstream in(path);
  std::vector<State> states;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::vector<double> x;
    double value;
    while (s >> value) x.push_back(value);
    if (x.empty()) continue;
    if (static_cast<int>(x.size()) != 5 * nv) {
      std::cerr << "a state line has " << x.size() << " numbers, expected " << 5 * nv << "\n";
      std::exit(2);
    }
    State st;
    st.q = Eigen::Map<Vector>(x.data(), nv);
    st.qdot = Eigen::Map<Vector>(x.data() + nv, nv);
    st.v = Eigen::Map<Vector>(x.data() + 2 * nv, nv);
    st.a = Eigen::Map<Vector>(x.data() + 3 * nv, nv);
    st.tau = Eigen::Map<Vector>(x.data() + 4 * nv, nv);
    states.push_back(st);
  }
  return states;
}

template <typename F>
static double batch(int calls, const std::vector<State> &states, F &&kernel) {
  auto start = std::chrono::steady_clock::now();
  double sink = 0.0;
  for (int k = 0; k < calls; ++k) sink += kernel(states[k % states.size()]);
  auto stop = std::chrono::steady_clock::now();
  volatile double keep = sink;
  (void)keep;
  return std::chrono::duration<double, std::nano>(stop - start).count() / calls;
}

#ifdef PROBE_WITH_IORAC
static int iorac_failures = 0;

// iorac's kernel `name` on the URDF file at `path` through its C interface, as kernel_times
// calls it (the result's first entry, read in place); an empty function after printing
// the error if the model does not load or the name is unknown. The model and workspace
// live to the end of the process.
static std::function<double(const State &)> iorac_side(const char *path, const std::string &name,
                                                       int nv) {
  IoracModel *model = nullptr;
  IoracDynamicsData *data = nullptr;
  if (iorac_model_load_urdf(path, &model) != IORAC_STATUS_OK ||
      iorac_dynamics_data_create(model, &data) != IORAC_STATUS_OK) {
    std::cerr << "iorac: " << iorac_last_error_message() << "\n";
    return {};
  }
  IoracModelDimensions dims{};
  iorac_model_dimensions(model, &dims);
  if (static_cast<int>(dims.n_coordinates) != nv) {
    std::cerr << "iorac has " << dims.n_coordinates << " coordinates, Pinocchio " << nv << "\n";
    return {};
  }
  const size_t n = dims.n_coordinates;
  const uint32_t christoffel = IORAC_FACTORISATION_CHRISTOFFEL;
  const uint32_t body_jacobian = IORAC_FACTORISATION_BODY_JACOBIAN;
  auto place = [&](IoracDynamicsResult which) {
    const double *values = nullptr;
    iorac_dynamics_result(data, which, &values, nullptr, nullptr);
    return values;
  };
  const double *mass = place(IORAC_DYNAMICS_RESULT_INERTIA_MATRIX);
  const double *coriolis = place(IORAC_DYNAMICS_RESULT_CORIOLIS_MATRIX);
  const double *torque = place(IORAC_DYNAMICS_RESULT_TORQUE);
  const double *gravity = place(IORAC_DYNAMICS_RESULT_GRAVITY);
  const double *regressor = place(IORAC_DYNAMICS_RESULT_REGRESSOR);
  const double *qddot = place(IORAC_DYNAMICS_RESULT_QDDOT);
  // Each call's status is or-ed into iorac_failures (checked after the batches).
  std::vector<std::pair<std::string, std::function<double(const State &)>>> kernels = {
      {"crba", [=](const State &s) { iorac_failures |= iorac_inertia_matrix(model, data, s.q.data(), n); return mass[0]; }},
      {"coriolis_christoffel",
       [=](const State &s) {
         iorac_failures |= iorac_coriolis_matrix(model, data, s.q.data(), s.qdot.data(), n, christoffel);
         return coriolis[0];
       }},
      {"coriolis_body_jacobian",
       [=](const State &s) {
         iorac_failures |= iorac_coriolis_matrix(model, data, s.q.data(), s.qdot.data(), n, body_jacobian);
         return coriolis[0];
       }},
      {"rnea",
       [=](const State &s) {
         iorac_failures |= iorac_inverse_dynamics(model, data, s.q.data(), s.qdot.data(), s.qdot.data(), s.a.data(), n,
                                christoffel);
         return torque[0];
       }},
      {"slotine_li",
       [=](const State &s) {
         iorac_failures |= iorac_inverse_dynamics(model, data, s.q.data(), s.qdot.data(), s.v.data(), s.a.data(), n,
                                christoffel);
         return torque[0];
       }},
      {"gravity", [=](const State &s) { iorac_failures |= iorac_generalized_gravity(model, data, s.q.data(), n); return gravity[0]; }},
      {"regressor",
       [=](const State &s) {
         iorac_failures |= iorac_regressor(model, data, s.q.data(), s.qdot.data(), s.qdot.data(), s.a.data(), n,
                         christoffel);
         return regressor[0];
       }},
      {"forward_dynamics",
       [=](const State &s) {
         iorac_failures |= iorac_forward_dynamics(model, data, s.q.data(), s.qdot.data(), s.tau.data(), n);
         return qddot[0];
       }},
  };
  for (auto &[kernel_name, kernel] : kernels) {
    if (kernel_name == name) return kernel;
  }
  std::cerr << "unknown iorac kernel " << name << "\n";
  return {};
}
#endif

int main(int argc, char **argv) {
#ifdef PROBE_WITH_IORAC
  const int max_args = 7;
#else
  const int max_args = 6;
#endif
  if (argc < 5 || argc > max_args) {
    std::cerr << "usage: probe URDF STATES BATCHES CALLS [KERNEL"
              << (max_args == 7 ? " [IORAC_KERNEL]" : "") << "]\n";
    return 2;
  }
  std::string only = argc >= 6 ? argv[5] : "";
  const std::string iorac_kernel = argc == 7 ? argv[6] : "";
  int variant = -1;
  if (const auto colon = only.find(':'); colon != std::string::npos) {
    variant = std::stoi(only.substr(colon + 1));
    only = only.substr(0, colon);
  }
  pin::Model model;
  pin::urdf::buildModel(argv[1], model);
  pin::Data data(model);
  const int nv = model.nv;
  const auto states = read_states(argv[2], nv);
  const int batches = std::stoi(argv[3]);
  const int calls = std::stoi(argv[4]);
  if (states.empty()) {
    std::cerr << "no states\n";
    return 2;
  }
  // The Slotine-Li torque from two rnea calls (polarisation; see the head of this file), in
  // buffers allocated once.
  Vector sum_velocity(nv), difference_velocity(nv), slotine_li_tau(nv);
  const double sum_scale = 1.0 / (2.0 * std::sqrt(2.0));
  auto slotine_li_2rnea = [&](const State &s) -> const Vector & {
    sum_velocity.noalias() = sum_scale * (s.qdot + s.v);
    difference_velocity.noalias() = 0.5 * (s.qdot - s.v);
    slotine_li_tau.noalias() = 2.0 * pin::rnea(model, data, s.q, sum_velocity, s.a);
    slotine_li_tau -= pin::rnea(model, data, s.q, difference_velocity, s.a);
    return slotine_li_tau;
  };
  {
    const State &s = states[0];
    const Vector tau = slotine_li_2rnea(s);
    Eigen::MatrixXd mass = pin::crba(model, data, s.q);
    mass.triangularView<Eigen::StrictlyLower>() = mass.transpose();
    data.C.setZero();
    const Eigen::MatrixXd coriolis = pin::computeCoriolisMatrix(model, data, s.q, s.qdot);
    const Vector gravity = pin::computeGeneralizedGravity(model, data, s.q);
    const Vector expected = mass * s.a + coriolis * s.v + gravity;
    const double error = (tau - expected).cwiseAbs().maxCoeff();
    const double scale = std::max(expected.cwiseAbs().maxCoeff(), 1.0);
    if (!(error <= 1e-10 * scale)) {
      std::cerr << "slotine_li_2rnea differs from M a + C v + g by " << error << "\n";
      return 3;
    }
  }
  using Kernel = std::function<double(const State &)>;
  std::vector<std::pair<std::string, std::vector<Kernel>>> kernels = {
      {"crba",
       {[&](const State &s) { return pin::crba(model, data, s.q, pin::Convention::LOCAL)(0, 0); },
        [&](const State &s) { return pin::crba(model, data, s.q, pin::Convention::WORLD)(0, 0); }}},
      {"coriolis",
       {[&](const State &s) { return pin::computeCoriolisMatrix(model, data, s.q, s.qdot)(0, 0); }}},
      {"rnea", {[&](const State &s) { return pin::rnea(model, data, s.q, s.qdot, s.a)[0]; }}},
      {"slotine_li_2rnea", {[&](const State &s) { return slotine_li_2rnea(s)[0]; }}},
      {"gravity",
       {[&](const State &s) { return pin::computeGeneralizedGravity(model, data, s.q)[0]; }}},
      {"regressor",
       {[&](const State &s) {
         return pin::computeJointTorqueRegressor(model, data, s.q, s.qdot, s.a)(0, 0);
       }}},
      {"forward_dynamics",
       {[&](const State &s) { return pin::aba(model, data, s.q, s.qdot, s.tau, pin::Convention::LOCAL)[0]; },
        [&](const State &s) { return pin::aba(model, data, s.q, s.qdot, s.tau, pin::Convention::WORLD)[0]; }}},
  };
  for (auto &[name, variants] : kernels) {
    if (!only.empty() && only != name) continue;
    if (variant >= 0) {
      if (variant >= static_cast<int>(variants.size())) {
        std::cerr << name << " has " << variants.size() << " variant(s)\n";
        return 2;
      }
      variants = {variants[variant]};
    }
    Kernel ours;
#ifdef PROBE_WITH_IORAC
    if (!iorac_kernel.empty()) {
      ours = iorac_side(argv[1], iorac_kernel, nv);
      if (!ours) return 2;
      batch(calls, states, ours);  // warm-up
    }
#endif
    for (auto &kernel : variants) batch(calls, states, kernel);  // warm-up
    std::vector<double> times, our_times;
    for (int b = 0; b < batches; ++b) {
      if (ours && b % 2 == 0) our_times.push_back(batch(calls, states, ours));
      double best = 1e300;
      for (auto &kernel : variants) best = std::min(best, batch(calls, states, kernel));
      times.push_back(best);
      if (ours && b % 2 == 1) our_times.push_back(batch(calls, states, ours));
    }
    std::cout << name;
    for (double t : times) std::cout << ' ' << t;
    std::cout << '\n';
    if (ours) {
#ifdef PROBE_WITH_IORAC
      if (iorac_failures != 0) {
        std::cerr << "an iorac kernel call failed: " << iorac_last_error_message() << "\n";
        return 3;
      }
#endif
      std::cout << "iorac:" << iorac_kernel;
      for (double t : our_times) std::cout << ' ' << t;
      std::cout << '\n';
    }
  }
  return 0;
}
