// Pinocchio side of elgen's benchmark (issue 6, item 5).
//
// Takes the bundled URDFs as parsed by pinocchio::urdf::buildModel (fixed base) in
// export_model.cpp and handed over as Pinocchio binary model files (that file says why),
// checks the dynamics against the Pinocchio oracle fixtures (and, for the models without
// fixtures, against analytic identities), then times crba, rnea, computeCoriolisMatrix,
// computeGeneralizedGravity, nonLinearEffects, aba and computeJointTorqueRegressor, cycling
// over 20 states per model.
//
// Build: see run.sh (g++ -O3 -march=native -DNDEBUG, header-only Pinocchio algorithms, so
// the timed code is compiled by this compiler with these flags).
//
// Usage: harness MODELS_DIR STATES_DIR RESULTS_TSV
//   MODELS_DIR holds two_link.bin, ur5.bin and panda.bin written by export_model.
//   STATES_DIR holds ur5.txt and panda.txt written by run.sh from
//   tests/fixtures/pinocchio/{ur5,panda}.json (format below, see readFixture).
//   Environment: PIN_BENCH_BATCHES (default 21), PIN_BENCH_BATCH_MS (default 30).
//   RESULTS_TSV gets one line per (model, algorithm), times in ns per call:
//     model nq algorithm median_cpu min_cpu max_cpu median_wall min_wall calls_per_batch batches
//
// Timer: each batch is timed with the thread's CPU clock (CLOCK_THREAD_CPUTIME_ID) and with
// the wall clock. The CPU clock does not count the time the thread is descheduled, which on
// a 2-core machine shared with compilers is most of the noise; the median over batches of
// the CPU time per call is the reported figure. The wall-clock figures are kept beside it.

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <time.h>
#include <stdexcept>
#include <string>
#include <vector>

#include "timing.hpp"  // escape, g_sink, Timing, timeIt

using Model = pinocchio::Model;
using Data = pinocchio::Data;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

namespace {

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "harness: FAILED: " << msg << std::endl;
  std::exit(1);
}

struct State {
  Vec q, qd, qdd, tau;  // tau = inverse dynamics at (q, qd, qdd); aba's input
  // Reference values (fixture states only).
  bool has_ref = false;
  Mat M, C;
  Vec G, tau_ref;
};

struct Bench {
  std::string key;  // ur5, two_link, panda9, panda7
  std::string label;
  Model model;
  std::vector<State> states;
  std::string state_source;
};

// --- fixture states --------------------------------------------------------------------
// Text written by run.sh: "n count", then per state the rows q, qd, qdd (n values each),
// M (n*n, row-major), C (n*n, row-major), G (n), tau (n); whitespace separated.
std::vector<State> readFixture(const std::string& path, int nv) {
  std::ifstream in(path);
  if (!in) fail("cannot open " + path + " (run.sh writes it from the JSON fixtures)");
  int n = 0, count = 0;
  in >> n >> count;
  if (n != nv) fail(path + ": fixture has " + std::to_string(n) + " coordinates, model has " + std::to_string(nv));
  auto readVec = [&](int len) {
    Vec v(len);
    for (int i = 0; i < len; ++i)
      if (!(in >> v[i])) fail(path + ": truncated");
    return v;
  };
  auto readMat = [&]() {
    Mat m(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (!(in >> m(i, j))) fail(path + ": truncated");
    return m;
  };
  std::vector<State> states;
  for (int s = 0; s < count; ++s) {
    State st;
    st.q = readVec(n);
    st.qd = readVec(n);
    st.qdd = readVec(n);
    st.M = readMat();
    st.C = readMat();
    st.G = readVec(n);
    st.tau_ref = readVec(n);
    st.has_ref = true;
    states.push_back(std::move(st));
  }
  return states;
}

// --- seeded random states ----------------------------------------------------------------
// splitmix64: portable and fully specified, so the states are the same on every machine.
struct SplitMix64 {
  uint64_t s;
  uint64_t next() {
    uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) {  // [lo, hi)
    return lo + (hi - lo) * (double)(next() >> 11) * 0x1.0p-53;
  }
};

// q uniform within the joint limits (each bound clipped to [-pi, pi]); qd, qdd uniform in
// [-2, 2] (the fixtures' range).
std::vector<State> randomStates(const Model& model, uint64_t seed, int count) {
  SplitMix64 rng{seed};
  std::vector<State> states;
  for (int s = 0; s < count; ++s) {
    State st;
    st.q.resize(model.nq);
    st.qd.resize(model.nv);
    st.qdd.resize(model.nv);
    for (int i = 0; i < model.nq; ++i) {
      double lo = std::max(model.lowerPositionLimit[i], -M_PI);
      double hi = std::min(model.upperPositionLimit[i], M_PI);
      st.q[i] = rng.uniform(lo, hi);
    }
    for (int i = 0; i < model.nv; ++i) st.qd[i] = rng.uniform(-2.0, 2.0);
    for (int i = 0; i < model.nv; ++i) st.qdd[i] = rng.uniform(-2.0, 2.0);
    states.push_back(std::move(st));
  }
  return states;
}

// --- checks ------------------------------------------------------------------------------
double relErr(const Eigen::Ref<const Mat>& a, const Eigen::Ref<const Mat>& ref) {
  double scale = std::max(ref.cwiseAbs().maxCoeff(), 1e-300);
  return (a - ref).cwiseAbs().maxCoeff() / scale;
}

Mat fullM(const Model& model, Data& data, const Vec& q) {
  pinocchio::crba(model, data, q);
  Mat M = data.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  return M;
}

// Checks every state; fills st.tau (aba's input). Returns the worst relative error found
// against the fixture (or 0 when the model has none).
double check(Bench& b, double tol) {
  const Model& model = b.model;
  Data data(model);
  double worst_ref = 0.0, worst_self = 0.0;
  auto need = [&](double err, double limit, const std::string& what, size_t s) {
    if (!(err <= limit)) {
      std::ostringstream os;
      os << b.key << " state " << s << ": " << what << " relative error " << err << " > " << limit;
      fail(os.str());
    }
  };
  for (size_t s = 0; s < b.states.size(); ++s) {
    State& st = b.states[s];
    const Mat M = fullM(model, data, st.q);
    const Mat C = pinocchio::computeCoriolisMatrix(model, data, st.q, st.qd);
    const Vec G = pinocchio::computeGeneralizedGravity(model, data, st.q);
    const Vec nle = pinocchio::nonLinearEffects(model, data, st.q, st.qd);
    st.tau = pinocchio::rnea(model, data, st.q, st.qd, st.qdd);
    const Vec qdd = pinocchio::aba(model, data, st.q, st.qd, st.tau);
    if (st.has_ref) {
      double e[4] = {relErr(M, st.M), relErr(C, st.C), relErr(G, st.G), relErr(st.tau, st.tau_ref)};
      const char* names[4] = {"M (crba)", "C (computeCoriolisMatrix)", "G (computeGeneralizedGravity)", "tau (rnea)"};
      for (int k = 0; k < 4; ++k) {
        need(e[k], tol, std::string(names[k]) + " vs fixture", s);
        worst_ref = std::max(worst_ref, e[k]);
      }
    }
    // Self-consistency, every model: tau = M qdd + C qd + G, nle = C qd + G, aba inverts rnea.
    double e1 = relErr(M * st.qdd + C * st.qd + G, st.tau);
    double e2 = relErr(C * st.qd + G, nle);
    double e3 = relErr(qdd, st.qdd);
    need(e1, 1e-10, "tau vs M qdd + C qd + G", s);
    need(e2, 1e-10, "nle vs C qd + G", s);
    need(e3, 1e-8, "aba(rnea(qdd)) vs qdd", s);
    // The regressor: Y pi + armature qdd = tau, pi the bodies' dynamic parameters.
    Vec pi(10 * (model.njoints - 1));
    for (int j = 1; j < model.njoints; ++j) pi.segment<10>(10 * (j - 1)) = model.inertias[j].toDynamicParameters();
    const Mat Y = pinocchio::computeJointTorqueRegressor(model, data, st.q, st.qd, st.qdd);
    double e4 = relErr(Y * pi + model.armature.cwiseProduct(st.qdd), st.tau);
    need(e4, 1e-10, "computeJointTorqueRegressor: Y pi + armature qdd vs tau", s);
    worst_self = std::max({worst_self, e1, e2, e3, e4});
    if (b.key == "two_link") {
      // The paper's closed form (see robots/two_link.urdf): point masses m1 = 0.5, m2 = 1.5
      // at r1 = 1, r2 = 0.8, armature J = 5 on both joints, g = 9.81.
      const double m1 = 0.5, m2 = 1.5, r1 = 1.0, r2 = 0.8, J = 5.0, g = 9.81;
      const double q1 = st.q[0], q2 = st.q[1];
      Mat Ma(2, 2);
      Ma(0, 0) = (m1 + m2) * r1 * r1 + m2 * r2 * r2 + 2 * m2 * r1 * r2 * std::cos(q2) + J;
      Ma(0, 1) = Ma(1, 0) = m2 * r2 * r2 + m2 * r1 * r2 * std::cos(q2);
      Ma(1, 1) = m2 * r2 * r2 + J;
      Vec Ga(2);
      Ga[0] = (m1 + m2) * g * r1 * std::cos(q1) + m2 * g * r2 * std::cos(q1 + q2);
      Ga[1] = m2 * g * r2 * std::cos(q1 + q2);
      need(relErr(M, Ma), 1e-12, "M vs the paper's closed form (armature 5 included)", s);
      need(relErr(G, Ga), 1e-12, "G vs the paper's closed form", s);
    }
  }
  std::cout << "  check " << b.label << ": " << b.states.size() << " states ok";
  if (b.states.front().has_ref) std::cout << ", worst relative error vs fixture " << worst_ref;
  std::cout << ", self-consistency " << worst_self << "\n";
  return worst_ref;
}

int envInt(const char* name, int dflt) {
  const char* v = std::getenv(name);
  return (v && *v) ? std::atoi(v) : dflt;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: " << argv[0] << " MODELS_DIR STATES_DIR RESULTS_TSV\n";
    return 2;
  }
  const std::string models = argv[1], states_dir = argv[2], out_path = argv[3];
  const int batches = std::max(1, envInt("PIN_BENCH_BATCHES", 21));
  const double batch_ms = std::max(1, envInt("PIN_BENCH_BATCH_MS", 30));
  const uint64_t kSeed = 20261214;  // random states of two_link and panda7
  const int kStates = 20;

  std::cout << "Pinocchio " << PINOCCHIO_VERSION << ", Eigen " << EIGEN_WORLD_VERSION << "."
            << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION << "\n";

  std::vector<Bench> benches;
  try {
    {  // 1. two_link, armature 5 on both joints (robots/two_link.elgen.toml)
      Bench b;
      b.key = "two_link";
      b.label = "two_link (armature 5)";
      b.model.loadFromBinary(models + "/two_link.bin");
      if (b.model.nv != 2) fail("two_link: expected nv = 2");
      b.model.armature = Vec::Constant(b.model.nv, 5.0);
      b.states = randomStates(b.model, kSeed, kStates);
      benches.push_back(std::move(b));
    }
    {  // 2. UR5
      Bench b;
      b.key = "ur5";
      b.label = "UR5";
      b.model.loadFromBinary(models + "/ur5.bin");
      b.states = readFixture(states_dir + "/ur5.txt", b.model.nv);
      benches.push_back(std::move(b));
    }
    Model panda;
    // 3. Panda, 9 coordinates: Pinocchio's default (mimic = false), so panda_finger_joint2
    // is an independent prismatic joint.
    panda.loadFromBinary(models + "/panda.bin");  // buildModel(..., mimic = false)
    {
      Bench b;
      b.key = "panda9";
      b.label = "Panda (9, mimic independent)";
      b.model = panda;
      if (b.model.nv != 9) fail("panda: expected nv = 9");
      b.states = readFixture(states_dir + "/panda.txt", b.model.nv);
      benches.push_back(std::move(b));
    }
    {  // 4. Panda arm, both finger joints locked at 0
      Bench b;
      b.key = "panda7";
      b.label = "Panda (7, fingers locked at 0)";
      std::vector<pinocchio::JointIndex> lock = {panda.getJointId("panda_finger_joint1"),
                                                 panda.getJointId("panda_finger_joint2")};
      for (auto j : lock)
        if (j >= (pinocchio::JointIndex)panda.njoints) fail("panda: finger joint not found");
      b.model = pinocchio::buildReducedModel(panda, lock, Vec::Zero(panda.nq));
      if (b.model.nv != 7) fail("panda7: expected nv = 7");
      b.states = randomStates(b.model, kSeed + 1, kStates);
      benches.push_back(std::move(b));
    }
  } catch (const std::exception& e) {
    fail(std::string("loading models: ") + e.what());
  }

  std::cout << "Checks (fixture tolerance 1e-9 relative):\n";
  for (auto& b : benches) check(b, 1e-9);

  std::ofstream out(out_path);
  if (!out) fail("cannot write " + out_path);
  out.precision(10);
  std::cout << "Timing: " << batches << " batches of ~" << batch_ms << " ms (thread CPU time) per algorithm, "
            << kStates << " states cycled; median ns per call [wall-clock median]\n";
  for (auto& b : benches) {
    const Model& model = b.model;
    Data data(model);
    // Each lambda returns one element of the result, summed into the sink.
    const int last = model.nv - 1;
    Timing t[7];
    const char* names[7] = {"crba", "rnea", "coriolis", "gravity", "nle", "aba", "regressor"};
    t[0] = timeIt(b, data, [&](const State& s) { return pinocchio::crba(model, data, s.q)(0, last); }, batches, batch_ms);
    t[1] = timeIt(b, data, [&](const State& s) { return pinocchio::rnea(model, data, s.q, s.qd, s.qdd)[last]; }, batches, batch_ms);
    t[2] = timeIt(b, data, [&](const State& s) { return pinocchio::computeCoriolisMatrix(model, data, s.q, s.qd)(last, 0); }, batches, batch_ms);
    t[3] = timeIt(b, data, [&](const State& s) { return pinocchio::computeGeneralizedGravity(model, data, s.q)[last]; }, batches, batch_ms);
    t[4] = timeIt(b, data, [&](const State& s) { return pinocchio::nonLinearEffects(model, data, s.q, s.qd)[last]; }, batches, batch_ms);
    t[5] = timeIt(b, data, [&](const State& s) { return pinocchio::aba(model, data, s.q, s.qd, s.tau)[last]; }, batches, batch_ms);
    t[6] = timeIt(b, data, [&](const State& s) { return pinocchio::computeJointTorqueRegressor(model, data, s.q, s.qd, s.qdd)(0, 10 * (model.njoints - 1) - 1); }, batches, batch_ms);
    std::cout << "  " << b.label << " (nq " << model.nq << "):";
    for (int k = 0; k < 7; ++k) {
      std::cout << " " << names[k] << " " << (long)std::lround(t[k].median) << " ["
                << (long)std::lround(t[k].median_wall) << "]";
      out << b.key << '\t' << model.nq << '\t' << names[k] << '\t' << t[k].median << '\t' << t[k].min
          << '\t' << t[k].max << '\t' << t[k].median_wall << '\t' << t[k].min_wall << '\t' << t[k].calls
          << '\t' << t[k].batches << '\n';
    }
    std::cout << std::endl;
  }
  std::cout << "(checksum " << g_sink << ")\n";
  return 0;
}
