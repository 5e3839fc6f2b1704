// Pinocchio side of the corpus benchmark (issue 16, item 2): every 6–7-joint arm of
// tests/fixtures/corpus/ that bench/corpus (elgen's side) selected, at the states elgen's
// side drew, so the two sides time the same robots at the same inputs in the same run.
//
// Usage: corpus MODELS_DIR STATES_DIR RESULTS_TSV
//   STATES_DIR/list.txt: one line per robot, "KEY URDF" (written by elgen-corpus-bench
//   --states); MODELS_DIR/KEY.bin: the URDF as parsed by pinocchio::urdf::buildModel (fixed
//   base, mimic = false), written by export_model (see export_model.cpp for why the parse
//   happens in another program). STATES_DIR/KEY.txt (whitespace separated):
//     N COUNT TOL
//     N coordinate names (elgen's order; they are the URDF joint names)
//     L, then L pairs "JOINT VALUE": joints elgen locked, with their values
//     per state: q, qd, qdd (N each), then elgen's M (N*N, row-major), C (N*N, row-major),
//     G, tau = rnea(q, qd, qdd), nle = C qd + G (N each)
//   Environment: PIN_BENCH_BATCHES (default 21), PIN_BENCH_BATCH_MS (default 30).
//   RESULTS_TSV: one line per (robot, algorithm), the columns of harness.cpp's file:
//     key nv algorithm median_cpu min_cpu max_cpu median_wall min_wall calls_per_batch batches
//
// Per robot: the locked joints are removed with pinocchio::buildReducedModel (their values
// in the reference configuration, the other joints at neutral), the reduced model's joints
// are matched to elgen's coordinates by name (continuous joints are Pinocchio's
// JointModelRUBZ etc., nq 2: q = (cos θ, sin θ)), and, before any timing, M (crba, mirrored),
// computeCoriolisMatrix, computeGeneralizedGravity, rnea and nonLinearEffects must agree with
// elgen's values at every state within TOL (relative: max-abs error over max-abs value;
// TOL is elgen's angle-snapping bound, see bench/corpus/src/main.rs), and tau = M qdd +
// C qd + G, nle = C qd + G, aba(rnea(qdd)) = qdd must hold (1e-10, 1e-10, 1e-8).
//
// Timing: harness.cpp's method, shared through timing.hpp (calibrated batches of
// ~PIN_BENCH_BATCH_MS, one warm-up batch, PIN_BENCH_BATCHES batches, each cycling over the
// states; median thread CPU time per call; an asm memory barrier on Data and one element of
// each result in a volatile checksum against dead-code elimination).
//
// Build: bench/pinocchio/run.sh --corpus (g++ -O3 -march=native -DNDEBUG, header-only
// Pinocchio algorithms, like harness.cpp).

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <time.h>
#include <vector>

#include "timing.hpp"  // escape, g_sink, Timing, timeIt

using Model = pinocchio::Model;
using Data = pinocchio::Data;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

namespace {

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "corpus: FAILED: " << msg << std::endl;
  std::exit(1);
}

// One state in Pinocchio's coordinates (q of size nq, velocities of size nv, in the
// reduced model's order) and elgen's values permuted into that order.
struct State {
  Vec q, qd, qdd, tau;  // tau: Pinocchio's rnea at (q, qd, qdd), aba's input
  Mat M, C;
  Vec G, tau_ref, nle;
};

struct Bench {
  std::string key;
  Model model;
  std::vector<State> states;
  double tol = 1e-9;
  std::vector<std::string> names;
};

double relErr(const Eigen::Ref<const Mat>& a, const Eigen::Ref<const Mat>& ref) {
  double scale = std::max(ref.cwiseAbs().maxCoeff(), 1e-6);  // elgen's side's floor
  return (a - ref).cwiseAbs().maxCoeff() / scale;
}

Bench load(const std::string& models_dir, const std::string& states_dir, const std::string& key) {
  Bench b;
  b.key = key;
  Model full;
  full.loadFromBinary(models_dir + "/" + key + ".bin");
  const std::string path = states_dir + "/" + key + ".txt";
  std::ifstream in(path);
  if (!in) fail("cannot open " + path);
  int n = 0, count = 0;
  in >> n >> count >> b.tol;
  b.names.resize(n);
  for (auto& s : b.names) in >> s;
  int nlock = 0;
  in >> nlock;
  Vec qref = pinocchio::neutral(full);
  std::vector<pinocchio::JointIndex> lock;
  for (int k = 0; k < nlock; ++k) {
    std::string name;
    double value;
    in >> name >> value;
    if (!full.existJointName(name)) fail(key + ": locked joint " + name + " not in the model");
    const auto j = full.getJointId(name);
    if (full.nqs[j] != 1) fail(key + ": locked joint " + name + " has nq != 1");
    qref[full.idx_qs[j]] = value;
    lock.push_back(j);
  }
  b.model = lock.empty() ? full : pinocchio::buildReducedModel(full, lock, qref);
  const Model& m = b.model;
  if (m.nv != n) fail(key + ": Pinocchio's model has nv " + std::to_string(m.nv) + ", elgen's " + std::to_string(n));
  // elgen coordinate i -> Pinocchio joint
  std::vector<int> iq(n), iv(n), nq(n);
  for (int i = 0; i < n; ++i) {
    if (!m.existJointName(b.names[i])) fail(key + ": coordinate " + b.names[i] + " is not a joint of Pinocchio's model");
    const auto j = m.getJointId(b.names[i]);
    if (m.nvs[j] != 1 || (m.nqs[j] != 1 && m.nqs[j] != 2)) fail(key + ": joint " + b.names[i] + " is not 1-dof");
    iq[i] = m.idx_qs[j];
    iv[i] = m.idx_vs[j];
    nq[i] = m.nqs[j];
  }
  auto readVec = [&](int len) {
    Vec v(len);
    for (int i = 0; i < len; ++i)
      if (!(in >> v[i])) fail(path + ": truncated");
    return v;
  };
  auto toV = [&](const Vec& e) {  // elgen order -> Pinocchio velocity order
    Vec v(n);
    for (int i = 0; i < n; ++i) v[iv[i]] = e[i];
    return v;
  };
  auto toM = [&](const Vec& rowMajor) {
    Mat a(n, n);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < n; ++k) a(iv[i], iv[k]) = rowMajor[i * n + k];
    return a;
  };
  for (int s = 0; s < count; ++s) {
    State st;
    const Vec q = readVec(n);
    st.q.resize(m.nq);
    for (int i = 0; i < n; ++i) {
      if (nq[i] == 1) {
        st.q[iq[i]] = q[i];
      } else {  // continuous joint: (cos, sin)
        st.q[iq[i]] = std::cos(q[i]);
        st.q[iq[i] + 1] = std::sin(q[i]);
      }
    }
    st.qd = toV(readVec(n));
    st.qdd = toV(readVec(n));
    st.M = toM(readVec(n * n));
    st.C = toM(readVec(n * n));
    st.G = toV(readVec(n));
    st.tau_ref = toV(readVec(n));
    st.nle = toV(readVec(n));
    b.states.push_back(std::move(st));
  }
  return b;
}

Mat fullM(const Model& model, Data& data, const Vec& q) {
  pinocchio::crba(model, data, q);
  Mat M = data.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  return M;
}

void check(Bench& b) {
  const Model& model = b.model;
  Data data(model);
  double worst[5] = {0, 0, 0, 0, 0}, worst_self = 0.0;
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
    const double e[5] = {relErr(M, st.M), relErr(C, st.C), relErr(G, st.G), relErr(st.tau, st.tau_ref),
                         relErr(nle, st.nle)};
    const char* names[5] = {"M (crba)", "C (computeCoriolisMatrix)", "G (computeGeneralizedGravity)",
                            "tau (rnea)", "nle (nonLinearEffects)"};
    for (int k = 0; k < 5; ++k) {
      need(e[k], b.tol, std::string(names[k]) + " vs elgen", s);
      worst[k] = std::max(worst[k], e[k]);
    }
    const double e1 = relErr(M * st.qdd + C * st.qd + G, st.tau);
    const double e2 = relErr(C * st.qd + G, nle);
    const double e3 = relErr(qdd, st.qdd);
    need(e1, 1e-10, "tau vs M qdd + C qd + G", s);
    need(e2, 1e-10, "nle vs C qd + G", s);
    need(e3, 1e-8, "aba(rnea(qdd)) vs qdd", s);
    worst_self = std::max({worst_self, e1, e2, e3});
  }
  std::cout << "  check " << b.key << " (nq " << model.nq << ", nv " << model.nv << "): " << b.states.size()
            << " states, vs elgen worst M " << worst[0] << " C " << worst[1] << " G " << worst[2] << " tau "
            << worst[3] << " nle " << worst[4] << " (bound " << b.tol << "), self-consistency " << worst_self
            << "\n";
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
  std::cout << "Pinocchio " << PINOCCHIO_VERSION << ", Eigen " << EIGEN_WORLD_VERSION << "."
            << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION << "\n";

  std::vector<Bench> benches;
  {
    std::ifstream list(states_dir + "/list.txt");
    if (!list) fail("cannot open " + states_dir + "/list.txt (elgen-corpus-bench --states writes it)");
    std::string key, urdf;
    try {
      while (list >> key >> urdf) benches.push_back(load(models, states_dir, key));
    } catch (const std::exception& e) {
      fail("loading " + key + ": " + e.what());
    }
  }
  if (benches.empty()) fail("no robots in " + states_dir + "/list.txt");

  std::cout << "Checks against elgen's values at the benchmark states:\n";
  for (auto& b : benches) check(b);

  std::ofstream out(out_path);
  if (!out) fail("cannot write " + out_path);
  out.precision(10);
  std::cout << "Timing: " << batches << " batches of ~" << batch_ms
            << " ms (thread CPU time) per algorithm; median ns per call [wall-clock median]\n";
  const char* names[6] = {"crba", "rnea", "coriolis", "gravity", "nle", "aba"};
  for (auto& b : benches) {
    const Model& model = b.model;
    Data data(model);
    const int last = model.nv - 1;
    Timing t[6];
    t[0] = timeIt(b, data, [&](const State& s) { return pinocchio::crba(model, data, s.q)(0, last); }, batches, batch_ms);
    t[1] = timeIt(b, data, [&](const State& s) { return pinocchio::rnea(model, data, s.q, s.qd, s.qdd)[last]; }, batches, batch_ms);
    t[2] = timeIt(b, data, [&](const State& s) { return pinocchio::computeCoriolisMatrix(model, data, s.q, s.qd)(last, 0); }, batches, batch_ms);
    t[3] = timeIt(b, data, [&](const State& s) { return pinocchio::computeGeneralizedGravity(model, data, s.q)[last]; }, batches, batch_ms);
    t[4] = timeIt(b, data, [&](const State& s) { return pinocchio::nonLinearEffects(model, data, s.q, s.qd)[last]; }, batches, batch_ms);
    t[5] = timeIt(b, data, [&](const State& s) { return pinocchio::aba(model, data, s.q, s.qd, s.tau)[last]; }, batches, batch_ms);
    std::cout << "  " << b.key << " (nv " << model.nv << "):";
    for (int k = 0; k < 6; ++k) {
      std::cout << " " << names[k] << " " << (long)std::lround(t[k].median) << " ["
                << (long)std::lround(t[k].median_wall) << "]";
      out << b.key << '\t' << model.nv << '\t' << names[k] << '\t' << t[k].median << '\t' << t[k].min << '\t'
          << t[k].max << '\t' << t[k].median_wall << '\t' << t[k].min_wall << '\t' << t[k].calls << '\t'
          << t[k].batches << '\n';
    }
    std::cout << std::endl;
  }
  std::cout << "(checksum " << g_sink << ")\n";
  return 0;
}
