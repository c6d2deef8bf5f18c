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

int main(int argc, char **argv) {
  if (argc != 5 && argc != 6) {
    std::cerr << "usage: probe URDF STATES BATCHES CALLS [KERNEL]\n";
    return 2;
  }
  std::string only = argc == 6 ? argv[5] : "";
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
    for (auto &kernel : variants) batch(calls, states, kernel);  // warm-up
    std::cout << name;
    for (int b = 0; b < batches; ++b) {
      double best = 1e300;
      for (auto &kernel : variants) best = std::min(best, batch(calls, states, kernel));
      std::cout << ' ' << best;
    }
    std::cout << '\n';
  }
  return 0;
}
