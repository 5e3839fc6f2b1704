// CasADi code-generation peer for elgen's benchmarks: Pinocchio's algorithms traced with
// scalar casadi::SX and emitted as C by casadi::CodeGenerator.
//
// Usage: gen MODEL_TXT KEY OUT_DIR
//   MODEL_TXT: the Pinocchio model as plain text, written by run.sh with Pinocchio's own
//     URDF parser (pinocchio.buildModelFromUrdf(urdf, mimic=False), the call export_model.cpp
//     makes), format in readModel below. Every number is printed with repr() (shortest
//     round-trip decimal), so the model rebuilt here is bit-identical.
//   KEY: prefix of the generated functions and file names (ur5, panda9).
//   OUT_DIR gets KEY.c and KEY.h (functions KEY_M, KEY_tau, KEY_C, KEY_G) and KEY_ops.tsv.
//
// Why a text model rather than export_model's binary file: the PyPI casadi wheel's
// libcasadi.so is built with the old libstdc++ string ABI (_GLIBCXX_USE_CXX11_ABI=0, see
// run.sh, which checks it with nm), while the cmeel wheels' libboost_serialization.so (which
// Model::loadFromBinary needs) and libpinocchio_parsers.so use the new one. One program
// cannot link both, so this program links only libcasadi and rebuilds the model from the
// parser's numbers with Pinocchio's header-only ModelTpl::addJoint.
//
// Generated functions (inputs and outputs are dense column vectors / column-major matrices):
//   KEY_M(q) -> M        crba, then the upper triangle mirrored into the lower (in the graph)
//   KEY_tau(q, v, a) -> tau   rnea
//   KEY_C(q, v) -> C     computeCoriolisMatrix
//   KEY_G(q) -> G        computeGeneralizedGravity
// Function options are CasADi's defaults (in particular no "cse"); the C is what
// CodeGenerator emits with {"with_header": true}.
//
// KEY_ops.tsv, one line per function: key fn n_instructions add sub mul div neg sin cos
// other — counted over the SXFunction's algorithm, casadi::Function::instruction_id(k) for
// k < n_instructions(); "other" lists every other op code as name:count (input, output and
// constant loads included), so nothing is silently dropped. A last column cse_ops repeats the
// add+sub+mul+div+neg count for the same expressions built with the option cse=true (not
// timed; for reference).

#include <pinocchio/autodiff/casadi.hpp>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <casadi/casadi.hpp>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

using Model = pinocchio::Model;
using SX = casadi::SX;
using ADModel = pinocchio::ModelTpl<SX>;
using ADData = pinocchio::DataTpl<SX>;

namespace {

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "gen: FAILED: " << msg << std::endl;
  std::exit(1);
}

// Model text (whitespace separated):
//   nq nv njoints
//   gravity: linear(3) angular(3)
//   armature: nv values
//   then for each joint i = 1 .. njoints-1:
//     name type parent axis(3)            (axis used by the *Unaligned types only)
//     rotation(9, row-major) translation(3)   (jointPlacements[i])
//     mass lever(3) inertia(9, row-major)     (inertias[i])
Model readModel(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("cannot open " + path);
  auto num = [&]() {
    double x;
    if (!(in >> x)) fail(path + ": truncated or malformed");
    return x;
  };
  int nq = 0, nv = 0, njoints = 0;
  in >> nq >> nv >> njoints;
  if (!in || njoints < 2) fail(path + ": bad header");
  Model model;
  Eigen::Vector3d lin, ang;
  for (int k = 0; k < 3; ++k) lin[k] = num();
  for (int k = 0; k < 3; ++k) ang[k] = num();
  model.gravity = pinocchio::Motion(lin, ang);
  Eigen::VectorXd armature(nv);
  for (int k = 0; k < nv; ++k) armature[k] = num();
  for (int i = 1; i < njoints; ++i) {
    std::string name, type;
    int parent = -1;
    in >> name >> type >> parent;
    if (!in || parent < 0 || parent >= i) fail(path + ": bad joint line " + std::to_string(i));
    Eigen::Vector3d axis;
    for (int k = 0; k < 3; ++k) axis[k] = num();
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = num();
    for (int k = 0; k < 3; ++k) p[k] = num();
    const double mass = num();
    Eigen::Vector3d lever;
    for (int k = 0; k < 3; ++k) lever[k] = num();
    Eigen::Matrix3d I;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) I(r, c) = num();
    const pinocchio::SE3 placement(R, p);
    pinocchio::JointIndex id;
    if (type == "JointModelRX") id = model.addJoint(parent, pinocchio::JointModelRX(), placement, name);
    else if (type == "JointModelRY") id = model.addJoint(parent, pinocchio::JointModelRY(), placement, name);
    else if (type == "JointModelRZ") id = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name);
    else if (type == "JointModelPX") id = model.addJoint(parent, pinocchio::JointModelPX(), placement, name);
    else if (type == "JointModelPY") id = model.addJoint(parent, pinocchio::JointModelPY(), placement, name);
    else if (type == "JointModelPZ") id = model.addJoint(parent, pinocchio::JointModelPZ(), placement, name);
    else if (type == "JointModelRevoluteUnaligned")
      id = model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), placement, name);
    else if (type == "JointModelPrismaticUnaligned")
      id = model.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), placement, name);
    else fail(path + ": joint type " + type + " not supported by this generator");
    if ((int)id != i) fail(path + ": joint index mismatch");
    // The parser's inertia of the joint's body (fixed children already merged in). Symmetric3
    // keeps the lower triangle of I, which the parser's matrix is symmetric in.
    model.inertias[id] = pinocchio::Inertia(mass, lever, pinocchio::Symmetric3(I));
  }
  if (model.nq != nq || model.nv != nv) fail(path + ": rebuilt model has other dimensions");
  model.armature = armature;
  return model;
}

struct OpCount {
  long n_instr = 0, add = 0, sub = 0, mul = 0, div = 0, neg = 0, sin = 0, cos = 0;
  std::map<std::string, long> other;
  long arith() const { return add + sub + mul + div + neg; }
};

std::string opName(casadi_int op) {
  switch (op) {
    case casadi::OP_ASSIGN: return "assign";
    case casadi::OP_SQ: return "sq";
    case casadi::OP_TWICE: return "twice";
    case casadi::OP_INV: return "inv";
    case casadi::OP_SQRT: return "sqrt";
    case casadi::OP_TAN: return "tan";
    case casadi::OP_FABS: return "fabs";
    case casadi::OP_CONST: return "const";
    case casadi::OP_INPUT: return "input";
    case casadi::OP_OUTPUT: return "output";
    case casadi::OP_PARAMETER: return "parameter";
    case casadi::OP_CALL: return "call";
    default: return "op" + std::to_string((long long)op);
  }
}

OpCount countOps(const casadi::Function& f) {
  OpCount c;
  c.n_instr = f.n_instructions();
  for (casadi_int k = 0; k < f.n_instructions(); ++k) {
    const casadi_int op = f.instruction_id(k);
    switch (op) {
      case casadi::OP_ADD: ++c.add; break;
      case casadi::OP_SUB: ++c.sub; break;
      case casadi::OP_MUL: ++c.mul; break;
      case casadi::OP_DIV: ++c.div; break;
      case casadi::OP_NEG: ++c.neg; break;
      case casadi::OP_SIN: ++c.sin; break;
      case casadi::OP_COS: ++c.cos; break;
      default: ++c.other[opName(op)];
    }
  }
  return c;
}

// Dense SX matrix (column-major nonzeros) from an Eigen matrix of SX scalars.
template <class Mat>
SX toSX(const Mat& m, bool mirror_upper = false) {
  const casadi_int rows = m.rows(), cols = m.cols();
  SX out = SX::zeros(rows, cols);
  for (casadi_int i = 0; i < rows; ++i)
    for (casadi_int j = 0; j < cols; ++j) {
      const SX& x = (mirror_upper && i > j) ? m(j, i) : m(i, j);
      if (x.size1() != 1 || x.size2() != 1) fail("non-scalar entry in a Pinocchio result");
      out(i, j) = x;
    }
  out = SX::densify(out);
  if (!out.is_dense()) fail("output is not dense");
  return out;
}

SX toSXvec(const Eigen::Matrix<SX, Eigen::Dynamic, 1>& v) {
  SX out = SX::zeros(v.size(), 1);
  for (Eigen::Index i = 0; i < v.size(); ++i) out(i) = v[i];
  out = SX::densify(out);
  if (!out.is_dense()) fail("output is not dense");
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: " << argv[0] << " MODEL_TXT KEY OUT_DIR\n";
    return 2;
  }
  const std::string model_path = argv[1], key = argv[2], out_dir = argv[3];
  try {
    const Model model = readModel(model_path);
    const ADModel ad = model.cast<SX>();
    const int nq = model.nq, nv = model.nv;

    SX q_sx = SX::sym("q", nq), v_sx = SX::sym("v", nv), a_sx = SX::sym("a", nv);
    ADModel::ConfigVectorType q(nq);
    ADModel::TangentVectorType v(nv), a(nv);
    for (int i = 0; i < nq; ++i) q[i] = q_sx(i);
    for (int i = 0; i < nv; ++i) v[i] = v_sx(i);
    for (int i = 0; i < nv; ++i) a[i] = a_sx(i);

    // One fresh Data per algorithm, so no output depends on what another left behind.
    SX M, tau, C, G;
    {
      ADData data(ad);
      pinocchio::crba(ad, data, q);   // fills the upper triangle of data.M
      M = toSX(data.M, /*mirror_upper=*/true);
    }
    {
      ADData data(ad);
      tau = toSXvec(pinocchio::rnea(ad, data, q, v, a));
    }
    {
      ADData data(ad);
      C = toSX(pinocchio::computeCoriolisMatrix(ad, data, q, v));
    }
    {
      ADData data(ad);
      G = toSXvec(pinocchio::computeGeneralizedGravity(ad, data, q));
    }

    struct Out {
      std::string fn;
      std::vector<SX> in;
      std::vector<std::string> in_names;
      SX out;
    };
    const std::vector<Out> outs = {
        {"M", {q_sx}, {"q"}, M},
        {"tau", {q_sx, v_sx, a_sx}, {"q", "v", "a"}, tau},
        {"C", {q_sx, v_sx}, {"q", "v"}, C},
        {"G", {q_sx}, {"q"}, G},
    };

    casadi::CodeGenerator cg(key, casadi::Dict{{"with_header", true}});
    std::ofstream ops(out_dir + "/" + key + "_ops.tsv");
    if (!ops) fail("cannot write " + out_dir + "/" + key + "_ops.tsv");
    for (const auto& o : outs) {
      const casadi::Function f(key + "_" + o.fn, o.in, {o.out}, o.in_names, {o.fn});
      const casadi::Function f_cse(key + "_" + o.fn + "_cse", o.in, {o.out}, o.in_names, {o.fn},
                                   casadi::Dict{{"cse", true}});
      cg.add(f);
      const OpCount c = countOps(f), c_cse = countOps(f_cse);
      std::ostringstream other;
      for (const auto& kv : c.other) other << (other.tellp() ? "," : "") << kv.first << ":" << kv.second;
      ops << key << '\t' << o.fn << '\t' << c.n_instr << '\t' << c.add << '\t' << c.sub << '\t' << c.mul
          << '\t' << c.div << '\t' << c.neg << '\t' << c.sin << '\t' << c.cos << '\t' << other.str() << '\t'
          << c_cse.arith() << '\n';
      std::cerr << "gen: " << key << "_" << o.fn << ": " << c.n_instr << " instructions, " << c.arith()
                << " add/sub/mul/div/neg (" << c.add << "/" << c.sub << "/" << c.mul << "/" << c.div << "/"
                << c.neg << "), sin " << c.sin << ", cos " << c.cos << ", other {" << other.str()
                << "}, sz_w " << f.sz_w() << "; with cse=true: " << c_cse.arith() << "\n";
    }
    cg.generate(out_dir + "/");
    std::cerr << "gen: wrote " << out_dir << "/" << key << ".c (casadi " << casadi::CasadiMeta::version()
              << ", pinocchio " << PINOCCHIO_VERSION << ", nq " << nq << ")\n";
  } catch (const std::exception& e) {
    fail(std::string("exception: ") + e.what());
  }
  return 0;
}
